#include "tests/drivers/process_util.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "tests/test_data.h"

namespace pb::testing {

SpawnedChild SpawnWithOutput(const std::vector<std::string>& argv, const std::vector<std::string>& env) {
  SpawnedChild c;
  int out[2];
  if (::pipe2(out, O_CLOEXEC) != 0) {
    c.error = std::string("pipe: ") + std::strerror(errno);
    return c;
  }
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  // The child's environment, built before fork (only exec may follow fork in a threaded test).
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry(*e);
    const std::string name = entry.substr(0, entry.find('='));
    bool replaced = false;
    for (const auto& x : env) replaced = replaced || x.substr(0, x.find('=')) == name;
    if (!replaced) env_strings.push_back(entry);
  }
  env_strings.insert(env_strings.end(), env.begin(), env.end());
  std::vector<char*> envp;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    c.error = std::string("fork: ") + std::strerror(errno);
    ::close(out[0]);
    ::close(out[1]);
    return c;
  }
  if (pid == 0) {
    ::dup2(out[1], STDOUT_FILENO);
    ::dup2(out[1], STDERR_FILENO);
    ::execvpe(args[0], args.data(), envp.data());
    const char msg[] = "exec failed\n";
    [[maybe_unused]] ssize_t n = ::write(STDERR_FILENO, msg, sizeof(msg) - 1);
    ::_exit(127);
  }
  ::close(out[1]);
  c.pid = pid;
  c.out = out[0];
  return c;
}

ProcessResult RunProcess(const std::vector<std::string>& argv, double timeout_s,
                         const std::vector<std::string>& env) {
  ProcessResult r;
  const SpawnedChild child = SpawnWithOutput(argv, env);
  if (child.pid <= 0) {
    r.output = child.error;
    return r;
  }
  const pid_t pid = child.pid;
  const int fd = child.out;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  char buf[4096];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) {
      ::kill(pid, SIGKILL);  // stopped by its pid
      r.timed_out = true;
      break;
    }
    pollfd p{fd, POLLIN, 0};
    const int n = ::poll(&p, 1, static_cast<int>(std::min<long long>(left, 100)));
    if (n > 0) {
      const ssize_t got = ::read(fd, buf, sizeof(buf));
      if (got <= 0) break;  // the child closed its output
      r.output.append(buf, static_cast<std::size_t>(got));
    }
  }
  ::close(fd);
  int status = 0;
  // The output is closed; wait for the exit, still bounded by the timeout.
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      r.timed_out = true;
      ::waitpid(pid, &status, 0);
      break;
    }
    ::usleep(2000);
  }
  if (!r.timed_out && WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  return r;
}

bool OnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return false;
  std::string p(path);
  std::size_t start = 0;
  while (start <= p.size()) {
    const std::size_t colon = p.find(':', start);
    const std::string dir = p.substr(start, colon == std::string::npos ? std::string::npos : colon - start);
    if (!dir.empty() && ::access((std::filesystem::path(dir) / name).c_str(), X_OK) == 0) return true;
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  return false;
}


ScopedScratchDir::ScopedScratchDir(const std::string& name) : path_(ScratchDir(name)) {}

ScopedScratchDir::~ScopedScratchDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
  const auto parent = path_.parent_path();
  if (std::filesystem::is_empty(parent, ec)) std::filesystem::remove(parent, ec);
}

}  // namespace pb::testing
