// A program started in the background by a test (fork + exec, stdout and stderr into a pipe
// read by a thread), waited for by a line of its output, and stopped by its pid (SIGTERM,
// then SIGKILL after a grace period) when the test is done with it or goes out of scope.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace pb::testing {

class BackgroundProcess {
 public:
  // argv[0] is looked up on PATH; `env` entries ("NAME=value") are added to the environment.
  BackgroundProcess(const std::vector<std::string>& argv, const std::vector<std::string>& env = {});
  ~BackgroundProcess();
  BackgroundProcess(const BackgroundProcess&) = delete;
  BackgroundProcess& operator=(const BackgroundProcess&) = delete;

  // Waits until the output contains `text`; false on timeout or when the process ended first.
  bool WaitFor(const std::string& text, double timeout_s);
  std::string output() const;
  // SIGTERM, then SIGKILL after grace_s; returns the exit code (-1 when killed by a signal).
  int Stop(double grace_s = 10.0);
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  std::thread reader_;
  mutable std::mutex mutex_;
  std::string output_;
  std::atomic<bool> eof_{false};
  int exit_code_ = -1;
  bool stopped_ = false;
};

}  // namespace pb::testing
