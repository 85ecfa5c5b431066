// Test helpers for the driver tests: running an external program (fork + exec, stdout and
// stderr captured through a pipe, stopped by its pid with SIGKILL if it outlives the timeout;
// the start alone for tests/twin/background_process.h) and scratch folders that are removed
// when the test ends.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace pb::testing {

struct ProcessResult {
  int exit_code = -1;      // -1 when killed or not started
  bool timed_out = false;  // killed by pid after the timeout
  std::string output;      // stdout and stderr
};

// A child started with fork + exec, its stdout and stderr into the pipe whose read end is
// `out` (argv[0] looked up on PATH, `env` entries "NAME=value" added to the environment). When
// it could not start, pid is -1, `error` says why and no pipe is left open.
struct SpawnedChild {
  pid_t pid = -1;
  int out = -1;
  std::string error;
};
SpawnedChild SpawnWithOutput(const std::vector<std::string>& argv, const std::vector<std::string>& env = {});

// argv[0] is looked up on PATH. `env` entries ("NAME=value") are added to the environment.
ProcessResult RunProcess(const std::vector<std::string>& argv, double timeout_s,
                         const std::vector<std::string>& env = {});

// Whether an executable is on PATH.
bool OnPath(const std::string& name);

// pb::testing::ScratchDir(name), removed again (with the per-process parent if it is then
// empty) when this goes out of scope.
class ScopedScratchDir {
 public:
  explicit ScopedScratchDir(const std::string& name);
  ~ScopedScratchDir();
  ScopedScratchDir(const ScopedScratchDir&) = delete;
  ScopedScratchDir& operator=(const ScopedScratchDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& child) const { return path_ / child; }

 private:
  std::filesystem::path path_;
};

}  // namespace pb::testing
