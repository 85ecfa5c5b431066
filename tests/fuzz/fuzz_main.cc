// The libFuzzer entry of the clang fuzz build (tools/fuzz): one executable for every target of
// fuzz_targets.h, the target named by the environment variable PICKBENCH_FUZZ_TARGET. A
// Finding (an outcome outside the contract) aborts, which libFuzzer reports as a crash and
// saves; at the end the outcome counts go to stderr, for the README's figures.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "tests/fuzz/fuzz_targets.h"

namespace {

const char* g_name = "";
pb::fuzz::Target g_target = nullptr;
long g_counts[3] = {0, 0, 0};

void PrintCounts() {
  std::fprintf(stderr,
               "pickbench fuzz %s: %ld cases: %ld accepted (exit 0), %ld bad input (exit 2), %ld run-time "
               "errors (exit 1), no signal or hang\n",
               g_name, g_counts[0] + g_counts[1] + g_counts[2], g_counts[0], g_counts[2], g_counts[1]);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* name = std::getenv("PICKBENCH_FUZZ_TARGET");
  g_target = name ? pb::fuzz::FindTarget(name) : nullptr;
  if (!g_target) {
    std::string names;
    for (const auto& t : pb::fuzz::Targets()) names += std::string(names.empty() ? "" : ", ") + t.name;
    std::fprintf(stderr, "set PICKBENCH_FUZZ_TARGET to one of: %s\n", names.c_str());
    std::exit(2);
  }
  g_name = name;
  std::atexit(PrintCounts);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, unsigned long size) {
  try {
    ++g_counts[static_cast<int>(g_target(data, size))];
  } catch (const pb::fuzz::Finding& f) {
    std::fprintf(stderr, "pickbench fuzz %s: FINDING: %s\n", g_name, f.what.c_str());
    std::abort();
  }
  return 0;
}
