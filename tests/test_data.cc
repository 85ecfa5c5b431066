#include "tests/test_data.h"

#include <unistd.h>

namespace pb::testing {

std::filesystem::path RepoPath(const std::string& relative) {
  return std::filesystem::path(PICKBENCH_SOURCE_DIR) / relative;
}

std::filesystem::path ScratchDir(const std::string& name) {
  // One directory per process so that parallel ctest jobs never share scratch space.
  auto dir = std::filesystem::temp_directory_path() /
             ("pickbench_test_" + std::to_string(::getpid())) / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace pb::testing
