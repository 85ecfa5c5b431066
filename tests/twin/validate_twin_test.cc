// `pickbench validate CELL SUITE` runs the suite in process and through the loopback twin's
// network path as a user reaches it (`pickbench twin` on free ports, the real backend with
// --execute against the cell file the twin writes): the report has a twin row per planner that
// can run without the truth, with the trial's seed shared with the in-process run, the twin's
// own verdict, and a note for the oracle that cannot go through it. The twin child is stopped.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "pipeline/core/file_io.h"
#include "tests/drivers/process_util.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using testing::RepoPath;
using testing::RunProcess;
using testing::ScopedScratchDir;

std::vector<nlohmann::json> Lines(const std::filesystem::path& file) {
  std::vector<nlohmann::json> out;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(nlohmann::json::parse(line));
  return out;
}

TEST(TwinValidate, TheSuiteRunsThroughTheTwinsNetworkPath) {
  ScopedScratchDir dir("validate_twin");
  // The default cell with a coarse map and no simulated picks (those are not what this tests).
  std::string cell = ReadInputFile(RepoPath("models/cells/default.yaml"), "cell");
  cell = cell.substr(0, cell.find("\nvalidation:")) +
         "\nvalidation:\n  grid_step: 0.15\n  headings: 1\n  sim_stride: 0\n"
         "  objects:\n    - {name: box, shape: box, size: [0.06, 0.06, 0.10], poses: [standing]}\n";
  WriteFile(dir / "cell.yaml", cell);
  WriteFile(dir / "suite.yaml", "name: validate_twin\nseed: 3\ntrials: 1\nplanners: [gmm_handles, oracle]\n"
                                "min_success: 0.0\nscenarios:\n  - file: " +
                                    RepoPath("scenarios/single_cylinder.yaml").string() + "\n");
  const auto r = RunProcess({PICKBENCH_BINARY, "validate", (dir / "cell.yaml").string(), (dir / "suite.yaml").string(),
                             "--jobs", "1", "--out", (dir / "out").string()},
                            500, {"LP_NUM_THREADS=1"});
  ASSERT_FALSE(r.timed_out) << r.output;
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.output;
  const nlohmann::json j = nlohmann::json::parse(ReadInputFile(dir / "out" / "report.json", "report"));
  EXPECT_EQ(j.at("twin").at("status"), "ran") << j.at("twin").dump();
  EXPECT_NE(j.at("twin").at("note").get<std::string>().find("oracle not through the twin"), std::string::npos)
      << j.at("twin").dump();
  int twin_rows = 0, sim_rows = 0;
  for (const auto& row : j.at("suite")) {
    if (row.at("backend") == "sim") ++sim_rows;
    if (row.at("backend") != "twin") continue;
    ++twin_rows;
    EXPECT_EQ(row.at("planner"), "gmm_handles");
    EXPECT_EQ(row.at("scenario"), "single_cylinder");
    EXPECT_EQ(row.at("trials"), 1);
    EXPECT_NE(row.at("note").get<std::string>().find("of 1 seeds"), std::string::npos) << row.dump();
  }
  EXPECT_EQ(sim_rows, 2);  // gmm_handles and oracle in process
  EXPECT_EQ(twin_rows, 1) << r.output;
  // The trial went through the real backend, moving the twin's arm, and the twin scored it.
  const auto records = Lines(dir / "out" / "suite_twin" / "single_cylinder" / "run" / "trials.jsonl");
  ASSERT_EQ(records.size(), 1u) << r.output;
  EXPECT_EQ(records[0].at("backend"), "real");
  EXPECT_EQ(records[0].at("real_mode"), "execute");
  EXPECT_EQ(records[0].at("seed"), Lines(dir / "out" / "suite_sim" / "trials.jsonl").at(0).at("seed"));
  const auto verdicts = Lines(dir / "out" / "suite_twin" / "single_cylinder" / "twin" / "verdicts.jsonl");
  ASSERT_EQ(verdicts.size(), 1u);
  EXPECT_EQ(verdicts[0].at("outcome"), records[0].at("outcome"));
  // The twin child was stopped: its log ends with its stopping line.
  const std::string log = ReadInputFile(dir / "out" / "suite_twin" / "single_cylinder" / "twin.log", "twin log");
  EXPECT_NE(log.find("pickbench twin: stopping after"), std::string::npos) << log;
  EXPECT_NE(log.find(", 1 pick(s), 1 verdict(s)"), std::string::npos) << log;
  // The go/no-go table names the twin's row.
  bool table_row = false;
  for (const auto& row : j.at("table"))
    table_row = table_row || row.at("check").get<std::string>().rfind("suite twin: gmm_handles / single_cylinder", 0) == 0;
  EXPECT_TRUE(table_row) << j.at("table").dump(1);
}

}  // namespace
}  // namespace pb
