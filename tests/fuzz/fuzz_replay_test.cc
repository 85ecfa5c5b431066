// The kept fuzz cases (tests/data/fuzz/<target>/: the seeds and every input a fuzzer found that
// crashed, hung or threw outside the contract before it was fixed) replayed through the same
// targets as the libFuzzer build: each must end as accepted, bad input or a run-time error, and
// a case named refuse_* (a defect of issue 13 that was accepted or crashed before its fix) as
// bad input.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "tests/fuzz/fuzz_targets.h"
#include "tests/test_data.h"

namespace pb::fuzz {
namespace {

class FuzzReplay : public ::testing::TestWithParam<std::string> {};

TEST_P(FuzzReplay, KeptCasesEndAsAcceptedOrRefused) {
  const std::filesystem::path dir = testing::RepoPath("tests/data/fuzz/" + GetParam());
  ASSERT_TRUE(std::filesystem::is_directory(dir)) << dir << ": every target keeps its cases";
  const Target target = FindTarget(GetParam());
  ASSERT_NE(target, nullptr);
  int counts[3] = {0, 0, 0}, cases = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (!entry.is_regular_file() || entry.path().filename() == "README.md") continue;
    std::ifstream in(entry.path(), std::ios::binary);
    std::stringstream bytes;
    bytes << in.rdbuf();
    const std::string data = bytes.str();
    ++cases;
    try {
      const Outcome o = target(reinterpret_cast<const std::uint8_t*>(data.data()), data.size());
      ++counts[static_cast<int>(o)];
      if (entry.path().filename().string().rfind("refuse_", 0) == 0) {
        EXPECT_EQ(o, Outcome::kBadInput) << entry.path() << " must be refused as bad input";
      }
    } catch (const Finding& f) {
      ADD_FAILURE() << entry.path() << ": " << f.what;
    }
  }
  EXPECT_GT(cases, 0) << dir;
  RecordProperty("accepted", counts[0]);
  RecordProperty("bad_input", counts[2]);
  RecordProperty("run_time_error", counts[1]);
}

std::vector<std::string> TargetNames() {
  std::vector<std::string> names;
  for (const auto& t : Targets()) names.push_back(t.name);
  return names;
}

INSTANTIATE_TEST_SUITE_P(Targets, FuzzReplay, ::testing::ValuesIn(TargetNames()),
                         [](const auto& info) { return info.param; });

}  // namespace
}  // namespace pb::fuzz
