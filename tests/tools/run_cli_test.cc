// `pickbench run` and `merge`: a run killed with kill -9 and resumed loses and repeats no
// trial; a missed threshold exits 1 with a failing junit.xml; bad input exits 2 naming what.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "pipeline/results/results.h"
#include "pipeline/campaign/suite.h"
#include "tests/test_data.h"
#include "tests/tools/cli_run.h"

namespace pb {
namespace {

constexpr const char* kFastBox = R"(name: fast_box
placement: {mode: packed, margin: 0.06}
pick: {hold_time: 0.3}
objects:
  - {name: red_box, shape: box, size: [0.07, 0.055, 0.13], mass: 0.3, color: [0.8, 0.15, 0.12]}
target: red_box
)";

int CountLines(const std::filesystem::path& file) {
  std::ifstream in(file);
  int n = 0;
  for (std::string line; std::getline(in, line);) n += !line.empty();
  return n;
}

TEST(RunCli, KilledRunResumesWithoutLosingOrRepeatingATrial) {
  const auto dir = testing::ScratchDir("run_cli_resume");
  std::ofstream(dir / "box.yaml") << kFastBox;
  const auto out = dir / "out";
  const std::string args = "run " + (dir / "box.yaml").string() + " --trials 4 --jobs 2 --seed 3 --out " + out.string();
  // Start it in the background and kill -9 it once the first trial is in trials.jsonl.
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string cmd = std::string(PICKBENCH_BINARY) + " " + args + " > " + (dir / "log.txt").string() + " 2>&1";
    execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto t0 = std::chrono::steady_clock::now();
  while (CountLines(out / "trials.jsonl") < 1 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run ended before it was killed";
  const int before = CountLines(out / "trials.jsonl");
  ASSERT_GE(before, 1);
  ASSERT_LT(before, 4) << "the run finished before it was killed";

  // Again without --resume: refused, nothing touched.
  const CliRun again = Pickbench(args);
  EXPECT_EQ(again.code, 2) << again.output;
  EXPECT_NE(again.output.find("--resume"), std::string::npos) << again.output;
  // Resumed: every trial exactly once, with its seed.
  const CliRun resumed = Pickbench(args + " --resume");
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  const auto records = ReadTrialsJsonl(out / "trials.jsonl", false).records;
  ASSERT_EQ(records.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(records[i]["trial"], i);
    EXPECT_EQ(records[i]["seed"], TrialSeed(3, "fast_box", i));
    EXPECT_EQ(records[i]["outcome"], "success") << records[i]["message"];
    EXPECT_TRUE(std::filesystem::exists(out / records[i]["image"].get<std::string>()));
  }
  // Output not on a terminal: plain progress lines.
  EXPECT_NE(resumed.output.find("/4] fast_box oracle trial"), std::string::npos) << resumed.output;
  EXPECT_TRUE(std::filesystem::exists(out / "report.html"));
}

TEST(RunCli, MissedThresholdExitsOneWithAFailingJunitCase) {
  const auto dir = testing::ScratchDir("run_cli_threshold");
  // A grip force too weak to lift a heavy box out of the bin.
  std::ofstream(dir / "heavy.yaml")
      << "name: heavy\npick: {grip_force: 3, hold_time: 0.3}\nobjects:\n  - {name: brick, shape: box, "
         "size: [0.09, 0.06, 0.13], mass: 5.0, friction: 0.3, pose: {xyz: [0, 0, 0.065]}}\n";
  const CliRun r = Pickbench("run " + (dir / "heavy.yaml").string() + " --trials 1 --jobs 1 --min-success 0.5 --out " +
                             (dir / "out").string());
  EXPECT_EQ(r.code, 1) << r.output;
  std::ifstream junit(dir / "out" / "junit.xml");
  std::stringstream ss;
  ss << junit.rdbuf();
  EXPECT_NE(ss.str().find("<failure"), std::string::npos) << ss.str();
  EXPECT_NE(ss.str().find("heavy"), std::string::npos) << ss.str();
}

TEST(RunCli, BadInputExitsTwo) {
  const auto dir = testing::ScratchDir("run_cli_bad");
  std::ofstream(dir / "box.yaml") << kFastBox;
  const std::string box = (dir / "box.yaml").string(), out = " --out " + (dir / "out").string();
  const CliRun planner = Pickbench("run " + box + " --planner psychic" + out);
  EXPECT_EQ(planner.code, 2);
  EXPECT_NE(planner.output.find("unknown planner 'psychic'"), std::string::npos) << planner.output;
  for (const char* shard : {"3/2", "x", "1/0", "1/2/3"}) {
    const CliRun r = Pickbench("run " + box + " --shard " + shard + out);
    EXPECT_EQ(r.code, 2) << shard << ": " << r.output;
    EXPECT_NE(r.output.find("--shard"), std::string::npos) << r.output;
  }
  std::ofstream(dir / "suite.yaml") << "scenarios: [box.yaml]\nplanner: [oracle]\n";
  const CliRun suite = Pickbench("run " + (dir / "suite.yaml").string() + out);
  EXPECT_EQ(suite.code, 2);
  EXPECT_NE(suite.output.find("suite.yaml:2: planner: unknown key"), std::string::npos) << suite.output;
  const CliRun missing = Pickbench("run " + (dir / "nope.yaml").string() + out);
  EXPECT_EQ(missing.code, 2) << missing.output;
  const CliRun merge = Pickbench("merge " + dir.string() + " --out " + (dir / "merged").string());
  EXPECT_EQ(merge.code, 2);
  EXPECT_NE(merge.output.find("run.json"), std::string::npos) << merge.output;
}

// tools/records_check: the same run as the reference agrees; a reference whose outcome differs
// exits 1; a missing reference exits 2.
TEST(RunCli, RecordsCheckComparesARunWithItsReference) {
  const auto dir = testing::ScratchDir("run_cli_records_check");
  std::ofstream(dir / "box.yaml") << kFastBox;
  const std::string run = (dir / "box.yaml").string() + " --trials 2 --jobs 1 --seed 5";
  const CliRun ref = Pickbench("run " + run + " --out " + (dir / "ref").string());
  ASSERT_LE(ref.code, 1) << ref.output;
  const std::string script = "PICKBENCH=" + std::string(PICKBENCH_BINARY) + " RECORDS_CHECK_OUT=" +
                             (dir / "new").string() + " " + testing::RepoPath("tools/records_check").string() + " ";
  auto shell = [](const std::string& cmd) {
    FILE* pipe = popen((cmd + " 2>&1").c_str(), "r");
    std::string out;
    char buf[512];
    while (fgets(buf, sizeof buf, pipe)) out += buf;
    return CliRun{WEXITSTATUS(pclose(pipe)), out};
  };
  const CliRun same = shell(script + (dir / "ref").string() + " " + run);
  EXPECT_EQ(same.code, 0) << same.output;
  EXPECT_NE(same.output.find("2 records agree on outcome,seed,target,handle, 0 differ"), std::string::npos)
      << same.output;
  // A reference whose first trial had another outcome.
  std::ifstream in(dir / "ref" / "trials.jsonl");
  std::string first, rest, line;
  std::getline(in, first);
  while (std::getline(in, line)) rest += line + "\n";
  nlohmann::json j = nlohmann::json::parse(first);
  j["outcome"] = j["outcome"] == "success" ? "slipped" : "success";
  std::filesystem::create_directories(dir / "other");
  std::ofstream(dir / "other" / "trials.jsonl") << j.dump() << "\n" << rest;
  const CliRun differ = shell(script + (dir / "other").string() + " " + run);
  EXPECT_EQ(differ.code, 1) << differ.output;
  EXPECT_NE(differ.output.find("1 differ"), std::string::npos) << differ.output;
  const CliRun missing = shell(script + (dir / "nothing_here").string() + " " + run);
  EXPECT_EQ(missing.code, 2) << missing.output;
  EXPECT_NE(missing.output.find("no reference at"), std::string::npos) << missing.output;
}

}  // namespace
}  // namespace pb
