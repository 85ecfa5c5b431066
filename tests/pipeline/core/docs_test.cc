// The README documents what the code defines (tools/outcome_table.py writes the table): every
// outcome of the one list has its row in the README's outcome table, with the code's meaning.
#include <gtest/gtest.h>

#include <string>

#include "pipeline/core/file_io.h"
#include "pipeline/core/outcome.h"
#include "tests/test_data.h"

namespace pb {
namespace {

TEST(Docs, ReadmeOutcomeTableIsTheOutcomeList) {
  const std::string readme = ReadInputFile(testing::RepoPath("README.md"), "README");
  for (const auto& o : kOutcomeInfo) {
    const std::string row = std::string("| `") + o.name + "` | " + o.meaning + " |";
    EXPECT_NE(readme.find(row), std::string::npos) << "README.md lacks the outcome row: " << row;
  }
}

}  // namespace
}  // namespace pb
