// The campaign engine: suite files, trial seeds, parallel workers that give the same records
// as one worker, shards that merge into the unsplit run, resuming after a torn write, bin
// clearing rounds, a crashing planner recorded as an error, and bad input.
#include <gtest/gtest.h>

#include <csignal>
#include <fstream>

#include "pipeline/core/check.h"
#include "pipeline/results/results.h"
#include "pipeline/campaign/campaign.h"
#include "sim/sim_backend.h"
#include "pipeline/campaign/suite.h"
#include "tests/test_data.h"

namespace pb {
namespace {

// A packed single box (seeded position and heading) with a short hold, so a trial is quick.
constexpr const char* kFastBox = R"(name: fast_box
placement: {mode: packed, margin: 0.06}
pick: {hold_time: 0.3}
objects:
  - {name: red_box, shape: box, size: [0.07, 0.055, 0.13], mass: 0.3, color: [0.8, 0.15, 0.12]}
target: red_box
)";

constexpr const char* kFastBall = R"(name: fast_ball
placement: {mode: packed, margin: 0.06}
pick: {hold_time: 0.3}
objects:
  - {name: ball, shape: sphere, radius: 0.035, mass: 0.12, color: [0.95, 0.5, 0.05]}
target: ball
)";

// Three objects standing apart, cleared pick by pick.
// Three objects standing well apart (13 cm between centres; packed placement keeps only 3 mm
// between them, and at the RG2's real friction a ball gripped 3 mm from a box can squeeze out
// while the pad lifts the box).
constexpr const char* kClearThree = R"(name: clear_three
pick: {hold_time: 0.3}
campaign: {declutter: true}
objects:
  - {name: box_a, shape: box, size: [0.06, 0.05, 0.12], mass: 0.2, color: [0.8, 0.2, 0.2],
     pose: {xyz: [0, -0.13, 0.06]}}
  - {name: can_b, shape: cylinder, radius: 0.03, height: 0.11, mass: 0.2, color: [0.2, 0.6, 0.2],
     pose: {xyz: [0, 0, 0.055]}}
  - {name: ball_c, shape: sphere, radius: 0.033, mass: 0.1, color: [0.9, 0.5, 0.1],
     pose: {xyz: [0, 0.13, 0.033]}}
target: random
)";

std::filesystem::path Write(const std::filesystem::path& dir, const std::string& name, const std::string& text) {
  std::ofstream(dir / name) << text;
  return dir / name;
}

std::vector<nlohmann::json> Stripped(const std::vector<nlohmann::json>& records) {
  std::vector<nlohmann::json> out;
  for (const auto& r : records) out.push_back(WithoutTimings(r));
  return out;
}

std::vector<nlohmann::json> ReadJsonl(const std::filesystem::path& file) {
  return ReadTrialsJsonl(file, false).records;
}

TEST(Suite, LoadsEntriesRelativeToTheSuite) {
  const auto dir = testing::ScratchDir("suite_load");
  Write(dir, "box.yaml", kFastBox);
  std::filesystem::create_directories(dir / "sub");
  Write(dir / "sub", "ball.yaml", kFastBall);
  const auto file = Write(dir, "s.yaml",
                          "seed: 9\ntrials: 3\nplanners: [oracle]\nmin_success: 0.5\n"
                          "scenarios:\n  - box.yaml\n  - {file: sub/ball.yaml, trials: 2, min_success: 0.9}\n");
  ASSERT_TRUE(IsSuiteFile(file));
  EXPECT_FALSE(IsSuiteFile(dir / "box.yaml"));
  const Suite s = LoadSuite(file);
  EXPECT_EQ(s.seed, 9u);
  EXPECT_EQ(s.trials, 3);
  ASSERT_EQ(s.scenarios.size(), 2u);
  EXPECT_EQ(s.scenarios[0].file, dir / "box.yaml");
  EXPECT_FALSE(s.scenarios[0].trials.has_value());
  EXPECT_EQ(s.scenarios[1].file, dir / "sub/ball.yaml");
  EXPECT_EQ(*s.scenarios[1].trials, 2);
  EXPECT_DOUBLE_EQ(*s.scenarios[1].min_success, 0.9);
  EXPECT_DOUBLE_EQ(*s.min_success, 0.5);
}

TEST(Suite, BadSuitesNameFileLineAndKey) {
  const auto dir = testing::ScratchDir("suite_bad");
  Write(dir, "box.yaml", kFastBox);
  auto expect_error = [&](const std::string& text, const std::string& part) {
    const auto file = Write(dir, "bad.yaml", text);
    try {
      LoadSuite(file);
      ADD_FAILURE() << "no error for: " << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect_error("scenarios: [box.yaml]\ntrails: 3\n", "bad.yaml:2: trails: unknown key");
  expect_error("scenarios: [box.yaml, nope.yaml]\n", "bad.yaml:1: scenarios[1]: no such scenario file");
  expect_error("scenarios:\n  - {file: box.yaml, min_success: 1.5}\n", "bad.yaml:2: scenarios[0].min_success: must be in [0, 1]");
  expect_error("trials: 0\nscenarios: [box.yaml]\n", "bad.yaml:1: trials: must be in");
  expect_error("planners: [oracle, oracle]\nscenarios: [box.yaml]\n", "planner 'oracle' listed twice");
  expect_error("seed: 1\n", "scenarios: a suite needs a list");
}

TEST(Suite, TrialSeedsAreStableAndPaired) {
  // FNV-1a 64 of "" and "a" (published test values).
  EXPECT_EQ(StableHash(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(StableHash("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(TrialSeed(1, "single_box", 0), TrialSeed(1, "single_box", 0));
  EXPECT_NE(TrialSeed(1, "single_box", 0), TrialSeed(1, "single_box", 1));
  EXPECT_NE(TrialSeed(1, "single_box", 0), TrialSeed(2, "single_box", 0));
  EXPECT_NE(TrialSeed(1, "single_box", 0), TrialSeed(1, "single_ball", 0));
}

// One scratch folder of inputs and the unsplit run with one worker, shared by the tests below.
class Campaign : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(testing::ScratchDir("campaign"));
    Write(*dir_, "box.yaml", kFastBox);
    Write(*dir_, "ball.yaml", kFastBall);
    suite_ = new std::filesystem::path(
        Write(*dir_, "suite.yaml", "seed: 5\ntrials: 2\nscenarios:\n  - {file: box.yaml, min_success: 0.5}\n  - ball.yaml\n"));
    CampaignOptions opt = Options(*dir_ / "jobs1");
    opt.jobs = 1;
    unsplit_ = new CampaignSummary(RunCampaign(opt));
  }
  static CampaignOptions Options(const std::filesystem::path& out) {
    CampaignOptions opt;
  opt.backend = MakeSimBackend();
    opt.backend = MakeSimBackend();
    opt.inputs = {*suite_};
    opt.out = out;
    return opt;
  }
  static std::filesystem::path* dir_;
  static std::filesystem::path* suite_;
  static CampaignSummary* unsplit_;
};
std::filesystem::path* Campaign::dir_ = nullptr;
std::filesystem::path* Campaign::suite_ = nullptr;
CampaignSummary* Campaign::unsplit_ = nullptr;

TEST_F(Campaign, RecordsFilesAndSummary) {
  const CampaignSummary& s = *unsplit_;
  ASSERT_EQ(s.records.size(), 4u);
  EXPECT_EQ(s.trials_run, 4);
  const auto& r = s.records[0];
  EXPECT_EQ(r["scenario"], "fast_box");
  EXPECT_EQ(r["trial"], 0);
  EXPECT_EQ(r["seed"], TrialSeed(5, "fast_box", 0));
  EXPECT_EQ(r["planner"], "oracle");
  EXPECT_EQ(r["clutter"], false);
  EXPECT_EQ(r["declutter"], false);
  EXPECT_EQ(r["target_shape"], "box");
  EXPECT_EQ(r["mujoco_version"], MujocoVersion());
  EXPECT_EQ(r["image"], "trials/fast_box/oracle/0.jpg");
  EXPECT_TRUE(std::filesystem::exists(*dir_ / "jobs1" / "trials/fast_box/oracle/0.jpg"));
  EXPECT_EQ(s.records[2]["scenario"], "fast_ball");
  for (const char* f : {"trials.jsonl", "run.json", "summary.json", "summary.md", "junit.xml", "report.html"})
    EXPECT_TRUE(std::filesystem::exists(*dir_ / "jobs1" / f)) << f;
  EXPECT_EQ(Stripped(ReadJsonl(*dir_ / "jobs1" / "trials.jsonl")), Stripped(s.records));
  // The oracle lifts these single objects.
  EXPECT_EQ(s.Cell("oracle", "fast_box").successes, 2);
  EXPECT_EQ(s.Cell("oracle", "fast_ball", "sphere").trials, 2);
  EXPECT_TRUE(s.thresholds_passed);
  EXPECT_GT(s.peak_worker_rss_mb, 20);
  EXPECT_THROW(s.Cell("oracle", "nothing"), InputError);
}

TEST_F(Campaign, TwoWorkersGiveTheSameRecords) {
  CampaignOptions opt = Options(*dir_ / "jobs2");
  opt.jobs = 2;
  const CampaignSummary two = RunCampaign(opt);
  EXPECT_EQ(Stripped(two.records), Stripped(unsplit_->records));
  EXPECT_EQ(Stripped(ReadJsonl(*dir_ / "jobs2" / "trials.jsonl")), Stripped(unsplit_->records));
}

TEST_F(Campaign, ShardsMergeIntoTheUnsplitRun) {
  for (int i = 1; i <= 2; ++i) {
    CampaignOptions opt = Options(*dir_ / ("shard" + std::to_string(i)));
    opt.shard_index = i;
    opt.shard_count = 2;
    opt.jobs = 1;
    const CampaignSummary s = RunCampaign(opt);
    EXPECT_EQ(s.records.size(), 2u);
  }
  // A shard alone is not the run.
  EXPECT_THROW(MergeCampaigns({*dir_ / "shard1"}, *dir_ / "merged_bad"), InputError);
  const CampaignSummary m = MergeCampaigns({*dir_ / "shard2", *dir_ / "shard1"}, *dir_ / "merged");
  EXPECT_EQ(Stripped(m.records), Stripped(unsplit_->records));
  EXPECT_EQ(Stripped(ReadJsonl(*dir_ / "merged" / "trials.jsonl")), Stripped(unsplit_->records));
  EXPECT_TRUE(std::filesystem::exists(*dir_ / "merged" / "trials/fast_ball/oracle/1.jpg"));
  EXPECT_TRUE(std::filesystem::exists(*dir_ / "merged" / "junit.xml"));
  // The same shard twice is refused.
  EXPECT_THROW(MergeCampaigns({*dir_ / "shard1", *dir_ / "shard1", *dir_ / "shard2"}, *dir_ / "merged2"), InputError);
}

TEST_F(Campaign, ResumeDropsATornLineAndRunsOnlyWhatIsMissing) {
  const auto out = *dir_ / "resume";
  std::filesystem::create_directories(out);
  std::filesystem::copy(*dir_ / "jobs1" / "run.json", out / "run.json");
  std::filesystem::copy(*dir_ / "jobs1" / "trials", out / "trials", std::filesystem::copy_options::recursive);
  // Two whole records and a torn third, as a kill -9 during a write leaves them.
  const auto lines = ReadJsonl(*dir_ / "jobs1" / "trials.jsonl");
  {
    std::ofstream f(out / "trials.jsonl");
    f << lines[0].dump() << "\n" << lines[1].dump() << "\n" << lines[2].dump().substr(0, 40);
  }
  // Without --resume an existing run is refused.
  EXPECT_THROW(RunCampaign(Options(out)), InputError);
  CampaignOptions opt = Options(out);
  opt.resume = true;
  opt.jobs = 2;
  const CampaignSummary s = RunCampaign(opt);
  EXPECT_EQ(s.trials_run, 2);
  EXPECT_EQ(Stripped(s.records), Stripped(unsplit_->records));
  EXPECT_EQ(Stripped(ReadJsonl(out / "trials.jsonl")), Stripped(unsplit_->records));
  // Resuming a finished run runs nothing; another run's options are refused.
  EXPECT_EQ(RunCampaign(opt).trials_run, 0);
  opt.trials = 3;
  EXPECT_THROW(RunCampaign(opt), InputError);
}

TEST(CampaignDeclutter, RoundsPickUntilTheBinIsClear) {
  const auto dir = testing::ScratchDir("campaign_declutter");
  CampaignOptions opt;
  opt.backend = MakeSimBackend();
  opt.inputs = {Write(dir, "clear.yaml", kClearThree)};
  opt.trials = 1;
  opt.seed = 3;
  opt.out = dir / "out";
  const CampaignSummary s = RunCampaign(opt);
  ASSERT_GE(s.records.size(), 1u);
  int in_bin = 3;
  for (std::size_t i = 0; i < s.records.size(); ++i) {
    const auto& r = s.records[i];
    EXPECT_EQ(r["declutter"], true);
    EXPECT_EQ(r["clutter"], true);
    EXPECT_EQ(r["trial"], 0);
    EXPECT_EQ(r["pick"], static_cast<int>(i));
    EXPECT_EQ(r["objects_presented"], 3);
    EXPECT_LE(r["objects_in_bin"].get<int>(), in_bin);
    in_bin = r["objects_in_bin"].get<int>() - (r["outcome"] == "success" ? 1 : 0);
    const bool last = i + 1 == s.records.size();
    EXPECT_EQ(r["last_in_round"], last);
    EXPECT_EQ(r["round_end"].is_null(), !last);
    EXPECT_EQ(r["image"], "trials/clear_three/oracle/0_" + std::to_string(i) + ".jpg");
  }
  // Standing apart, the oracle clears all three.
  EXPECT_EQ(s.records.back()["round_end"], "clear") << s.records.back().dump();
  EXPECT_EQ(s.records.size(), 3u);
  // Each pick has a different target.
  std::set<std::string> targets;
  for (const auto& r : s.records) targets.insert(r["target"].get<std::string>());
  EXPECT_EQ(targets.size(), s.records.size());
}

TEST(CampaignDeclutter, ScenarioKey) {
  const Scenario s = ParseScenario(kClearThree, "clear.yaml");
  EXPECT_TRUE(s.campaign.declutter);
  EXPECT_EQ(s.campaign.max_picks, 0);
  EXPECT_FALSE(ParseScenario(kFastBox, "box.yaml").campaign.declutter);
  try {
    ParseScenario(std::string(kFastBox) + "campaign: {declutter: true, max_picks: -1}\n", "bad.yaml");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml:7: campaign.max_picks: must be in [0, 1000]"), std::string::npos)
        << e.what();
  }
}

// A planner that crashes its process.
class CrashingPlanner : public GraspPlanner {
 public:
  std::string name() const override { return "crasher"; }
  PlanResult Plan(const RgbdFrame&, const std::string&, const GripperSpec&, std::mt19937_64&) override {
    std::raise(SIGSEGV);
    return {};
  }
};

TEST(CampaignWorkers, ACrashedWorkerIsAnErrorRecordAndTheRunGoesOn) {
  const auto dir = testing::ScratchDir("campaign_crash");
  CampaignOptions opt;
  opt.backend = MakeSimBackend();
  opt.inputs = {Write(dir, "box.yaml", kFastBox)};
  opt.trials = 2;
  opt.jobs = 1;
  opt.user_planner = [](const PlannerContext&) { return std::make_unique<CrashingPlanner>(); };
  opt.user_planner_name = "crasher";
  opt.write_reports = false;
  const CampaignSummary s = RunCampaign(opt);
  ASSERT_EQ(s.records.size(), 2u);  // the second trial ran in a fresh worker
  for (const auto& r : s.records) {
    EXPECT_EQ(r["outcome"], "error");
    EXPECT_EQ(r["planner"], "crasher");
    EXPECT_NE(r["message"].get<std::string>().find("signal 11"), std::string::npos) << r["message"];
  }
}

// --perturb through the campaign: each plain trial gets its perturbed draws in its record (their
// outcomes counted, none an error), and the results folder gets its images and summary.
TEST(CampaignPerturb, EachTrialRecordsItsDraws) {
  const auto dir = testing::ScratchDir("campaign_perturb");
  CampaignOptions opt;
  opt.backend = MakeSimBackend();
  opt.inputs = {Write(dir, "ball.yaml", kFastBall)};
  opt.planners = {"oracle"};
  opt.trials = 2;
  opt.jobs = 1;
  opt.out = dir / "out";
  opt.perturb = ParsePerturbation("friction=0.2,mass=0.2,size=0.05,mount=0.005", 2);
  const CampaignSummary s = RunCampaign(opt);
  ASSERT_EQ(s.records.size(), 2u);
  for (const auto& r : s.records) {
    ASSERT_TRUE(r.contains("perturbation")) << r.dump();
    const auto& p = r["perturbation"];
    EXPECT_EQ(p["draws"], 2);
    int counted = 0;
    for (const auto& [outcome, n] : p["outcomes"].items()) {
      EXPECT_NE(outcome, "error") << p.dump();
      counted += n.get<int>();
    }
    EXPECT_EQ(counted, 2);
    EXPECT_NE(r["outcome"], "error") << r["message"];
    EXPECT_TRUE(r["image"].is_string());
    EXPECT_TRUE(std::filesystem::is_regular_file(opt.out / r["image"].get<std::string>()));
  }
  std::ifstream md(opt.out / "summary.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("obust"), std::string::npos) << text;
}

TEST(CampaignInput, BadInputIsRefusedBeforeAnythingRuns) {
  const auto dir = testing::ScratchDir("campaign_input");
  CampaignOptions opt;
  opt.backend = MakeSimBackend();
  opt.inputs = {Write(dir, "box.yaml", kFastBox)};
  opt.planners = {"psychic"};
  try {
    RunCampaign(opt);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown planner 'psychic' (available: gmm_handles, gmm_handles_nogmm, oracle"), std::string::npos) << e.what();
  }
  opt.planners = {};
  opt.shard_index = 3;
  opt.shard_count = 2;
  EXPECT_THROW(RunCampaign(opt), InputError);
  opt.shard_index = 1;
  opt.inputs = {dir / "box.yaml", dir / "box.yaml"};  // the same scenario name twice
  EXPECT_THROW(RunCampaign(opt), InputError);
  opt.inputs = {dir / "missing.yaml"};
  EXPECT_THROW(RunCampaign(opt), InputError);
}

}  // namespace
}  // namespace pb
