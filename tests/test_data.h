// Test data by helper, never by absolute path: files under the source tree and scratch dirs.
#pragma once

#include <filesystem>
#include <string>

namespace pb::testing {

// A path inside the repository, e.g. RepoPath("scenarios/default.yaml").
std::filesystem::path RepoPath(const std::string& relative);

// A fresh, empty scratch directory for one test, removed at the next call with that name and,
// with every other scratch directory of the process, when the test process exits.
std::filesystem::path ScratchDir(const std::string& name);

}  // namespace pb::testing
