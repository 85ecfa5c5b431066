// `pickbench slurm` without a cluster: bad input exits 2 naming what; the array and merge
// scripts it writes, run by hand as Slurm would run them (SLURM_ARRAY_TASK_ID), give the records
// of the unsplit run; written again, they run only the shards that are not complete. The same
// with a real Slurm: tests/slurm/slurm_test.cc (label slurm).
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tests/drivers/process_util.h"
#include "tests/test_data.h"

namespace pb {
namespace {

constexpr const char* kFastBox = R"(name: fast_box
placement: {mode: packed, margin: 0.06}
pick: {hold_time: 0.3}
objects:
  - {name: red_box, shape: box, size: [0.07, 0.055, 0.13], mass: 0.3, color: [0.8, 0.15, 0.12]}
target: red_box
)";

std::string ReadText(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

testing::ProcessResult Pickbench(std::vector<std::string> args, const std::vector<std::string>& env = {}) {
  args.insert(args.begin(), PICKBENCH_BINARY);
  return testing::RunProcess(args, 300, env);
}

TEST(SlurmCli, BadInputExitsTwoNamingWhat) {
  const testing::ScopedScratchDir dir("slurm_cli_bad");
  std::ofstream(dir / "box.yaml") << kFastBox;
  const std::string box = (dir / "box.yaml").string(), out = (dir / "out").string();
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"slurm", (dir / "nope.yaml").string(), "--tasks", "2", "--out", out}, "nope.yaml: no such suite or scenario file"},
      {{"slurm", box, "--tasks", "0", "--out", out}, "--tasks 0: must be >= 1"},
      {{"slurm", box, "--trials", "3", "--tasks", "4", "--out", out}, "--tasks 4: the campaign has 3 trials"},
      {{"slurm", box, "--tasks", "2", "--out", out, "--partition", "a b"}, "--partition a b: only letters"},
      {{"slurm", box, "--tasks", "2", "--out", out, "--planner", "nosuch"}, "nosuch"},
      {{"slurm-status", out}, "job.json: no such file"},
      // A planner without a trained model for the target: named now, not in every task.
      {{"slurm", box, "--tasks", "2", "--out", out, "--planner", "gmm_handles"}, "red_box"},
  };
  for (const Case& c : cases) {
    const auto r = Pickbench(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args[1] << "\n" << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << r.output;
  }
  // --submit where sbatch is not on PATH.
  std::filesystem::create_directories(dir / "empty_bin");
  const auto r = Pickbench({"slurm", box, "--tasks", "2", "--out", out, "--submit"},
                           {"PATH=" + (dir / "empty_bin").string()});
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--submit: sbatch is not on PATH"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "out" / "slurm")) << "bad input left scripts behind";
}

TEST(SlurmCli, ScriptsRunByHandMatchTheUnsplitRunAndRewrittenRunOnlyIncompleteShards) {
  const testing::ScopedScratchDir dir("slurm_cli_scripts");
  std::ofstream(dir / "box.yaml") << kFastBox;
  const std::string box = (dir / "box.yaml").string();
  const auto out = dir / "campaign";
  const std::vector<std::string> campaign = {box, "--trials", "4", "--seed", "3", "--planner", "oracle"};
  std::vector<std::string> args = {"slurm"};
  args.insert(args.end(), campaign.begin(), campaign.end());
  for (const char* a : {"--tasks", "2", "--out"}) args.push_back(a);
  args.push_back(out.string());
  const auto wrote = Pickbench(args);
  ASSERT_EQ(wrote.exit_code, 0) << wrote.output;
  const std::string array = ReadText(out / "slurm" / "array.sbatch");
  EXPECT_NE(array.find("#SBATCH --array=1-2\n"), std::string::npos) << array;
  EXPECT_NE(array.find("PICKBENCH='" + std::string(PICKBENCH_BINARY) + "'"), std::string::npos) << array;
  EXPECT_NE(array.find("'" + box + "'"), std::string::npos) << "the scenario not by its absolute path:\n" << array;
  EXPECT_NE(ReadText(out / "slurm" / "merge.sbatch").find("#SBATCH --kill-on-invalid-dep=yes"), std::string::npos);

  // Each task as Slurm starts it, from another folder.
  for (const char* i : {"1", "2"}) {
    const auto task = testing::RunProcess({"sh", "-c", "cd / && exec bash " + (out / "slurm" / "array.sbatch").string()},
                                          300, {std::string("SLURM_ARRAY_TASK_ID=") + i});
    EXPECT_EQ(task.exit_code, 0) << task.output;
  }
  EXPECT_EQ(Pickbench({"slurm-status", out.string()}).exit_code, 0);
  const auto merged = testing::RunProcess({"bash", (out / "slurm" / "merge.sbatch").string()}, 120);
  ASSERT_EQ(merged.exit_code, 0) << merged.output;

  std::vector<std::string> run = {"run"};
  run.insert(run.end(), campaign.begin(), campaign.end());
  for (const char* a : {"--jobs", "2", "--out"}) run.push_back(a);
  run.push_back((dir / "unsplit").string());
  const auto unsplit = Pickbench(run);
  ASSERT_EQ(unsplit.exit_code, 0) << unsplit.output;
  const auto cmp = Pickbench({"compare", (dir / "unsplit").string(), (out / "merged").string()});
  EXPECT_EQ(cmp.exit_code, 0) << cmp.output;
  EXPECT_NE(cmp.output.find("4 records agree"), std::string::npos) << cmp.output;

  // Shard 2 lost: written again, the array holds shard 2 only.
  std::filesystem::remove_all(out / "shards" / "2");
  const auto status = Pickbench({"slurm-status", out.string()});
  EXPECT_EQ(status.exit_code, 1) << status.output;
  EXPECT_NE(status.output.find("shard 1/2: 2 of 2 tasks complete"), std::string::npos) << status.output;
  EXPECT_NE(status.output.find("shard 2/2: not started"), std::string::npos) << status.output;
  const auto again = Pickbench(args);
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_NE(ReadText(out / "slurm" / "array.sbatch").find("#SBATCH --array=2\n"), std::string::npos);
  EXPECT_EQ(nlohmann::json::parse(ReadText(out / "slurm" / "job.json")).value("array", ""), "2");

  // Another campaign into the same folder: refused.
  std::vector<std::string> other = args;
  other[3] = "5";  // --trials
  const auto refused = Pickbench(other);
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  EXPECT_NE(refused.output.find("holds another Slurm campaign"), std::string::npos) << refused.output;
}

}  // namespace
}  // namespace pb
