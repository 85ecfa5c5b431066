#include "tests/twin/background_process.h"

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>

#include "tests/drivers/process_util.h"

namespace pb::testing {

BackgroundProcess::BackgroundProcess(const std::vector<std::string>& argv, const std::vector<std::string>& env) {
  const SpawnedChild child = SpawnWithOutput(argv, env);
  if (child.pid <= 0) {
    output_ = child.error;
    eof_ = true;
    return;
  }
  pid_ = child.pid;
  out_ = child.out;
  reader_ = std::thread([this] {
    char buf[4096];
    for (;;) {
      const ssize_t n = ::read(out_, buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      std::lock_guard<std::mutex> lock(mutex_);
      output_.append(buf, static_cast<std::size_t>(n));
    }
    eof_ = true;
  });
}

BackgroundProcess::~BackgroundProcess() {
  Stop(5.0);
  if (reader_.joinable()) reader_.join();
  if (out_ >= 0) ::close(out_);
}

bool BackgroundProcess::WaitFor(const std::string& text, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (output_.find(text) != std::string::npos) return true;
    }
    if (eof_) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

std::string BackgroundProcess::output() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return output_;
}

int BackgroundProcess::Stop(double grace_s) {
  if (stopped_ || pid_ <= 0) return exit_code_;
  stopped_ = true;
  ::kill(pid_, SIGTERM);  // by its pid
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(grace_s);
  int status = 0;
  pid_t r = 0;
  while ((r = ::waitpid(pid_, &status, WNOHANG)) == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (r == 0) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status, 0);
  }
  exit_code_ = r > 0 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (reader_.joinable()) reader_.join();
  return exit_code_;
}

}  // namespace pb::testing
