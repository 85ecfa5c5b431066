// The seed planners' commands of the pickbench binary: train-antipodal writes a model that
// eval-perception --planner antipodal_segments --svm reads; unknown planners exit 2 naming them.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/test_data.h"
#include "tests/tools/cli_run.h"

namespace pb {
namespace {

TEST(PlannerCli, TrainAntipodalThenEvaluate) {
  const auto dir = testing::ScratchDir("planner_cli");
  const std::string suite = testing::RepoPath("tests/data/perception_tiny.yaml").string();
  const std::string svm = (dir / "svm.yaml").string();
  const CliRun t = Pickbench("train-antipodal " + suite + " --frames 2 --validation-every 0 --out " + svm);
  ASSERT_EQ(t.code, 0) << t.output;
  EXPECT_TRUE(std::filesystem::exists(svm));
  EXPECT_NE(t.output.find("\"graspable\""), std::string::npos) << t.output;
  const CliRun e = Pickbench("eval-perception " + suite + " --planner antipodal_segments --planner quadric_handles --svm " +
                             svm + " --images 0 --out " + (dir / "eval").string());
  ASSERT_EQ(e.code, 0) << e.output;
  EXPECT_NE(e.output.find("## Variant `antipodal_segments`"), std::string::npos) << e.output;
  EXPECT_NE(e.output.find("## Variant `quadric_handles`"), std::string::npos) << e.output;
}

TEST(PlannerCli, UnknownPlannersAndMissingModelsExitTwo) {
  const auto dir = testing::ScratchDir("planner_cli_bad");
  const std::string suite = testing::RepoPath("tests/data/perception_tiny.yaml").string();
  const CliRun bad = Pickbench("eval-perception " + suite + " --planner psychic --out " + (dir / "a").string());
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("unknown planner 'psychic'"), std::string::npos) << bad.output;
  const CliRun no_svm = Pickbench("eval-perception " + suite + " --planner antipodal_segments --svm " +
                                  (dir / "none.yaml").string() + " --out " + (dir / "b").string());
  EXPECT_EQ(no_svm.code, 2) << no_svm.output;
  EXPECT_NE(no_svm.output.find("train-antipodal"), std::string::npos) << no_svm.output;
  const CliRun pick = Pickbench("pick " + testing::RepoPath("scenarios/single_box.yaml").string() +
                                " --planner oracle+refine --out " + (dir / "c").string());
  EXPECT_EQ(pick.code, 2) << pick.output;
}

TEST(PlannerCli, ExecPlannerCrashIsThePicksOutcomeNotTheCommands) {
  const auto dir = testing::ScratchDir("planner_cli_exec");
  const std::string planner = "'exec:/usr/bin/python3 " +
                              testing::RepoPath("tests/data/exec_planners/misbehaving_planner.py").string() + " crash'";
  const CliRun r = Pickbench("pick " + testing::RepoPath("scenarios/single_box.yaml").string() + " --planner " + planner +
                             " --out " + (dir / "pick").string());
  EXPECT_EQ(r.code, 1) << r.output;  // a failed pick, not bad input or a crash of pickbench
  std::ifstream in(dir / "pick" / "trial.json");
  ASSERT_TRUE(in) << r.output;
  const nlohmann::json trial = nlohmann::json::parse(in);
  EXPECT_EQ(trial["outcome"], "planner_error") << trial.dump();
  EXPECT_NE(trial["message"].get<std::string>().find("killed by signal"), std::string::npos) << trial.dump();
  const CliRun empty = Pickbench("pick " + testing::RepoPath("scenarios/single_box.yaml").string() +
                                 " --planner exec: --out " + (dir / "empty").string());
  EXPECT_EQ(empty.code, 2) << empty.output;
  EXPECT_NE(empty.output.find("no command after 'exec:'"), std::string::npos) << empty.output;
}

}  // namespace
}  // namespace pb
