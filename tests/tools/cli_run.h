// Runs the pickbench binary of this build with a command line, for the CLI tests: its exit
// code and its stdout and stderr together.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace pb {

struct CliRun {
  int code;
  std::string output;
};

inline CliRun Pickbench(const std::string& args) {
  const std::string cmd = std::string(PICKBENCH_BINARY) + " " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  std::string out;
  char buf[512];
  while (fgets(buf, sizeof buf, pipe)) out += buf;
  const int status = pclose(pipe);
  return {WEXITSTATUS(status), out};
}

}  // namespace pb
