#include "tests/test_data.h"

#include <unistd.h>

namespace pb::testing {

std::filesystem::path RepoPath(const std::string& relative) {
  return std::filesystem::path(PICKBENCH_SOURCE_DIR) / relative;
}

namespace {

// The process's scratch root, removed with everything in it when the test process exits (a
// forked child that _exit()s leaves it to its parent).
struct ScratchRoot {
  pid_t owner = ::getpid();
  std::filesystem::path dir = std::filesystem::temp_directory_path() /
                              ("pickbench_test_" + std::to_string(::getpid()));
  ~ScratchRoot() {
    if (::getpid() != owner) return;
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

}  // namespace

std::filesystem::path ScratchDir(const std::string& name) {
  // One directory per process so that parallel ctest jobs never share scratch space.
  static ScratchRoot root;
  auto dir = root.dir / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace pb::testing
