// Reliability of campaigns and scenes (issue 13): the watchdog (a stopped or looping worker is
// killed and its trial recorded as `timeout`, the run goes on), a killed worker's trial run
// again by --resume, no fork from a process that already renders (llvmpipe), the output-folder
// lock, merge checking what it reads, meshes validated before use, and the object limit and
// buffers that bound a worker's memory.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <fstream>

#include "pipeline/campaign/campaign.h"
#include "pipeline/campaign/worker_guard.h"
#include "pipeline/core/check.h"
#include "pipeline/core/folder_lock.h"
#include "pipeline/perception/planner_registry.h"
#include "pipeline/results/results.h"
#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/sim_backend.h"
#include "sim/sim_state.h"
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

std::filesystem::path Write(const std::filesystem::path& dir, const std::string& name, const std::string& text) {
  std::ofstream(dir / name) << text;
  return dir / name;
}

// Planners that do what a broken one might: stop the process, loop for ever, get killed.
class FaultyPlanner : public GraspPlanner {
 public:
  explicit FaultyPlanner(int signal) : signal_(signal) {}
  std::string name() const override { return "faulty"; }
  PlanResult Plan(const RgbdFrame&, const std::string&, const GripperSpec&, std::mt19937_64&) override {
    if (signal_ > 0) std::raise(signal_);
    for (volatile bool spin = true; spin;) {
    }
    return {};
  }

 private:
  int signal_;
};

CampaignOptions FaultyRun(const std::filesystem::path& dir, int signal, int trials) {
  CampaignOptions opt;
  opt.backend = MakeSimBackend();
  opt.inputs = {Write(dir, "box.yaml", kFastBox)};
  opt.trials = trials;
  opt.jobs = 1;
  opt.trial_timeout = 6;
  opt.user_planner = [signal](const PlannerContext&) { return std::make_unique<FaultyPlanner>(signal); };
  opt.user_planner_name = "faulty";
  opt.write_reports = false;
  return opt;
}

// Before: no watchdog, and the campaign waited for the stopped worker for ever.
TEST(CampaignWatchdog, AStoppedWorkerIsKilledAndItsTrialIsATimeout) {
  const auto dir = testing::ScratchDir("watchdog_stop");
  const CampaignSummary s = RunCampaign(FaultyRun(dir, SIGSTOP, 2));
  ASSERT_EQ(s.records.size(), 2u);  // the second trial ran in a new worker
  for (const auto& r : s.records) {
    EXPECT_EQ(r["outcome"], "timeout");
    EXPECT_EQ(r["stage"], "watchdog");
    EXPECT_NE(r["message"].get<std::string>().find("the watchdog killed the worker after"), std::string::npos)
        << r["message"];
    EXPECT_NE(r["message"].get<std::string>().find("(--trial-timeout 6.0 s)"), std::string::npos) << r["message"];
  }
  EXPECT_LT(s.wall_s, 60);
}

TEST(CampaignWatchdog, AWorkerInAnEndlessLoopIsATimeoutAndTheRunGoesOn) {
  const auto dir = testing::ScratchDir("watchdog_loop");
  CampaignOptions opt = FaultyRun(dir, 0, 1);
  opt.out = dir / "out";
  const CampaignSummary s = RunCampaign(opt);
  ASSERT_EQ(s.records.size(), 1u);
  EXPECT_EQ(s.records[0]["outcome"], "timeout");
  // Recorded in trials.jsonl like any trial.
  const auto file = ReadTrialsJsonl(dir / "out" / "trials.jsonl", false).records;
  ASSERT_EQ(file.size(), 1u);
  EXPECT_EQ(file[0]["outcome"], "timeout");
}

TEST(CampaignWatchdog, TheLimitIsTwiceTheScenariosSimulatedBudgetWithAFloor) {
  const Scenario box = ParseScenario(kFastBox, "box.yaml");
  const PickConfig& p = box.cell.pick;
  const TaskTimeLimit t = TaskTimeLimitFor(box, p);
  // 8 placements of settle_time 3 s; 5 arm motions, 3 gripper motions, capture and hold.
  const double budget = 8 * 3.0 + 5 * p.move_timeout + 3 * p.gripper_timeout + p.capture_timeout + 0.3;
  EXPECT_DOUBLE_EQ(t.sim_budget_s, budget);
  EXPECT_DOUBLE_EQ(t.wall_s, 2 * budget);
  const Scenario quick = ParseScenario(
      "placement: {mode: packed, margin: 0.06, settle_time: 0.1}\n"
      "pick: {move_timeout: 0.5, gripper_timeout: 0.5, capture_timeout: 0.5, hold_time: 0}\n"
      "objects:\n  - {name: red_box, shape: box, size: [0.07, 0.055, 0.13], mass: 0.3}\n",
      "quick.yaml");
  EXPECT_DOUBLE_EQ(TaskTimeLimitFor(quick, quick.cell.pick).wall_s, kWatchdogFloor);
  EXPECT_DOUBLE_EQ(TaskTimeLimitFor(quick, quick.cell.pick, 7.5).wall_s, 7.5);
  // A declutter round: every pick of it, and the settle after each.
  const Scenario round = ParseScenario(std::string(kFastBox) + "campaign: {declutter: true, max_picks: 3}\n", "r.yaml");
  EXPECT_DOUBLE_EQ(TaskTimeLimitFor(round, round.cell.pick).sim_budget_s,
                   8 * 3.0 + 3 * (budget - 8 * 3.0 + 3.0));
}

// A planner that kills its worker the first time it runs (a marker file tells), then plans
// like the oracle.
class KillOncePlanner : public GraspPlanner {
 public:
  KillOncePlanner(std::filesystem::path marker, std::unique_ptr<GraspPlanner> oracle)
      : marker_(std::move(marker)), oracle_(std::move(oracle)) {}
  std::string name() const override { return "kill_once"; }
  PlanResult Plan(const RgbdFrame& f, const std::string& t, const GripperSpec& g, std::mt19937_64& rng) override {
    if (!std::filesystem::exists(marker_)) {
      std::ofstream(marker_) << "x";
      std::raise(SIGKILL);
    }
    return oracle_->Plan(f, t, g, rng);
  }

 private:
  std::filesystem::path marker_;
  std::unique_ptr<GraspPlanner> oracle_;
};

// Before: --resume kept the `error` record of a worker that died and never ran it again.
TEST(CampaignWorkers, AKilledWorkersTrialIsAnErrorThatResumeRunsAgain) {
  const auto dir = testing::ScratchDir("resume_error");
  CampaignOptions opt;
  opt.backend = MakeSimBackend();
  opt.inputs = {Write(dir, "box.yaml", kFastBox)};
  opt.trials = 2;
  opt.jobs = 1;
  opt.out = dir / "out";
  const auto marker = dir / "killed_once";
  opt.user_planner = [marker](const PlannerContext& ctx) {
    return std::make_unique<KillOncePlanner>(marker, MakePlanner("oracle", ctx));
  };
  opt.user_planner_name = "kill_once";
  opt.write_reports = false;
  const CampaignSummary first = RunCampaign(opt);
  ASSERT_EQ(first.records.size(), 2u);
  EXPECT_EQ(first.records[0]["outcome"], "error");
  EXPECT_NE(first.records[0]["message"].get<std::string>().find("killed by signal 9"), std::string::npos);
  EXPECT_NE(first.records[1]["outcome"], "error");
  opt.resume = true;
  const CampaignSummary resumed = RunCampaign(opt);
  EXPECT_EQ(resumed.trials_run, 1);  // only the trial that had no result
  ASSERT_EQ(resumed.records.size(), 2u);
  EXPECT_EQ(resumed.records[0]["trial"], 0);
  EXPECT_NE(resumed.records[0]["outcome"], "error");
  EXPECT_EQ(resumed.records[1], first.records[1]);
}

// Before: the children of a process that had rendered waited for ever in mjr_uploadTexture,
// and so did the campaign. Now each such worker costs its trial (a `timeout` naming the
// hazard and the trial) and the run finishes.
TEST(CampaignForkSafety, WorkersForkedFromARenderingProcessCostTheirTrialNotTheRun) {
  const auto dir = testing::ScratchDir("fork_safety");
  Write(dir, "box.yaml", kFastBox);
  const auto report = dir / "report.txt";
  // In a child, so that this test process keeps no llvmpipe threads for the tests after it.
  const pid_t pid = fork();
  if (pid == 0) {
    std::ofstream log(report);
    int code = 3;
    try {
      setenv("LP_NUM_THREADS", "2", 1);
      const auto scene = SimScene::Build(LoadScenario(dir / "box.yaml"));
      SimState state(scene);
      Renderer renderer(*scene);
      renderer.Render(state, scene->wrist_camera_id(), {});
      const std::string hazard = ForkHazard();
      log << "hazard: " << hazard << "\n";
      CampaignOptions opt;
      opt.backend = MakeSimBackend();
      opt.inputs = {dir / "box.yaml"};
      opt.trials = 2;
      opt.jobs = 1;
      opt.trial_timeout = 8;
      opt.out = dir / "out";
      opt.write_reports = false;
      const CampaignSummary s = RunCampaign(opt);
      code = hazard.find("llvmpipe (OSMesa) rendering thread") == std::string::npos ? 5 : 0;
      if (s.records.size() != 2) code = 6;
      for (const auto& r : s.records) {
        log << r["trial"] << " " << r["outcome"] << ": " << r.value("message", "") << "\n";
        if (r["outcome"] == "error") code = 7;
        if (r["outcome"] == "timeout" &&
            r["message"].get<std::string>().find("forked from a process with") == std::string::npos)
          code = 8;
      }
      if (ReadTrialsJsonl(dir / "out" / "trials.jsonl", false).records.size() != 2) code = 9;
    } catch (const std::exception& e) {
      log << "exception: " << e.what() << "\n";
      code = 4;
    }
    log.close();
    _exit(code);
  }
  int status = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() - t0 > std::chrono::seconds(120)) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      FAIL() << "the campaign hung";
    }
    usleep(20000);
  }
  std::ifstream in(report);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  ASSERT_TRUE(WIFEXITED(status)) << text;
  EXPECT_EQ(WEXITSTATUS(status), 0) << text;
  std::printf("%s", text.c_str());
}

// Before: no memory limit per worker; a runaway trial took the machine's memory.
class GreedyPlanner : public GraspPlanner {
 public:
  std::string name() const override { return "greedy"; }
  PlanResult Plan(const RgbdFrame&, const std::string&, const GripperSpec&, std::mt19937_64&) override {
    std::vector<char> v(std::size_t{4} << 30);  // 4 GiB
    v[v.size() / 2] = 1;
    return {};
  }
};

TEST(CampaignWorkers, ATrialPastTheWorkersMemoryLimitIsAnErrorNamingTheLimit) {
  const auto dir = testing::ScratchDir("worker_memory");
  CampaignOptions opt;
  opt.backend = MakeSimBackend();
  opt.inputs = {Write(dir, "box.yaml", kFastBox)};
  opt.trials = 2;
  opt.jobs = 1;
  opt.worker_memory_mb = 1024;
  opt.user_planner = [](const PlannerContext&) { return std::make_unique<GreedyPlanner>(); };
  opt.user_planner_name = "greedy";
  opt.write_reports = false;
  const CampaignSummary s = RunCampaign(opt);
  ASSERT_EQ(s.records.size(), 2u);  // the worker went on with the next trial
  for (const auto& r : s.records) {
    EXPECT_EQ(r["outcome"], "error");
    EXPECT_NE(r["message"].get<std::string>().find("out of memory: the trial needed more than the worker's limit of "
                                                   "1024 MB (--worker-memory)"),
              std::string::npos)
        << r["message"];
  }
  EXPECT_LT(s.peak_worker_rss_mb, 1024);
}

// Before: no lock; --resume into a live run ran its trials a second time.
TEST(CampaignLock, ARunIntoAFolderInUseIsRefusedAndWritesNothing) {
  const auto dir = testing::ScratchDir("campaign_lock");
  std::filesystem::create_directories(dir / "out");
  const FolderLock live(dir / "out");
  CampaignOptions opt;
  opt.backend = MakeSimBackend();
  opt.inputs = {Write(dir, "box.yaml", kFastBox)};
  opt.trials = 1;
  opt.out = dir / "out";
  for (bool resume : {false, true}) {
    opt.resume = resume;
    try {
      RunCampaign(opt);
      ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("is in use by another pickbench process"), std::string::npos) << e.what();
    }
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "out" / "trials.jsonl"));
}

// Two shards of a one-scenario run, then tampered copies.
class MergeChecks : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::ScratchDir("merge_checks");
    CampaignOptions opt;
    opt.backend = MakeSimBackend();
    opt.inputs = {Write(dir_, "box.yaml", kFastBox)};
    opt.trials = 2;
    opt.jobs = 1;
    opt.write_reports = false;
    opt.shard_count = 2;
    for (int i = 1; i <= 2; ++i) {
      opt.shard_index = i;
      opt.out = dir_ / ("s" + std::to_string(i));
      RunCampaign(opt);
    }
  }
  // Rewrites shard 2's only record with `edit` and returns merge's error.
  std::string MergeWith(const std::function<void(nlohmann::json&)>& edit) {
    const auto file = dir_ / "s2" / "trials.jsonl";
    std::vector<nlohmann::json> recs = ReadTrialsJsonl(file, false).records;
    const std::vector<nlohmann::json> original = recs;
    edit(recs.back());
    std::string text;
    for (const auto& r : recs) text += r.dump() + "\n";
    std::ofstream(file, std::ios::trunc) << text;
    std::string error = "(no error)";
    try {
      MergeCampaigns({dir_ / "s1", dir_ / "s2"}, dir_ / "merged" / "out", false);
    } catch (const InputError& e) {
      error = e.what();
    }
    text.clear();
    for (const auto& r : original) text += r.dump() + "\n";
    std::ofstream(file, std::ios::trunc) << text;
    return error;
  }
  std::filesystem::path dir_;
};

// Before: merge wrote the image to ../../x.jpg, merged a foreign seed or a trial of another
// shard silently, and ended an unknown scenario with std::map::at (exit 1).
TEST_F(MergeChecks, ARecordThatIsNotATaskOfTheShardIsRefused) {
  EXPECT_EQ(MergeWith([](nlohmann::json&) {}), "(no error)");
  std::filesystem::remove_all(dir_ / "merged");
  const std::string image = MergeWith([](nlohmann::json& r) { r["image"] = "../../x.jpg"; });
  EXPECT_NE(image.find("key 'image': '../../x.jpg' is not this trial's image path"), std::string::npos) << image;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "x.jpg"));
  EXPECT_FALSE(std::filesystem::exists(dir_ / "merged" / "x.jpg"));
  EXPECT_NE(MergeWith([](nlohmann::json& r) { r["seed"] = 99; }).find("key 'seed': 99 is not the seed this run gives"),
            std::string::npos);
  EXPECT_NE(MergeWith([](nlohmann::json& r) { r["scenario"] = "ghost"; }).find("unknown scenario 'ghost' (this run has: fast_box)"),
            std::string::npos);
  // Trial 0 with its own seed: a task of the run, but shard 1's.
  const nlohmann::json first = ReadTrialsJsonl(dir_ / "s1" / "trials.jsonl", false).records.at(0);
  ASSERT_EQ(first["trial"], 0);
  const std::string other_shard = MergeWith([&](nlohmann::json& r) { r["trial"] = 0, r["seed"] = first["seed"]; });
  EXPECT_NE(other_shard.find("belongs to shard 1/2, not to this folder's shard 2/2"), std::string::npos) << other_shard;
  EXPECT_NE(MergeWith([](nlohmann::json& r) { r["planner"] = "psychic"; }).find("is not a planner of this run"),
            std::string::npos);
}

std::string BuildError(const std::filesystem::path& scenario) {
  try {
    SimScene::Build(LoadScenario(scenario));
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

constexpr const char* kTetraPly = R"(ply
format ascii 1.0
element vertex 4
property float x
property float y
property float z
element face 4
property list uchar int vertex_indices
end_header
0 0 0
0.05 0 0
0 0.05 0
0 0 0.05
3 0 2 1
3 0 1 3
3 0 3 2
3 1 2 3
)";

// Before: SIGSEGV inside assimp (the index was used before anything checked it).
TEST(SceneMeshes, AFaceIndexOutOfRangeIsBadInputNamingTheKey) {
  const auto dir = testing::ScratchDir("mesh_checks");
  const std::string scenario = "objects:\n  - {name: m, shape: mesh, mesh: m.ply, pose: {xyz: [0, 0, 0.05]}}\n";
  Write(dir, "s.yaml", scenario);
  Write(dir, "m.ply", kTetraPly);
  EXPECT_EQ(BuildError(dir / "s.yaml"), "(no error)");
  std::string bad = kTetraPly;
  bad.replace(bad.rfind("3 1 2 3"), 7, "3 1 2 70000000");
  Write(dir, "m.ply", bad);
  const std::string e = BuildError(dir / "s.yaml");
  EXPECT_NE(e.find("s.yaml:2: objects[0].mesh"), std::string::npos) << e;
  EXPECT_NE(e.find("mesh " + (dir / "m.ply").string() + ": cannot read: "), std::string::npos) << e;
  // A header that claims a billion vertices is refused before assimp reserves memory for them.
  std::string huge = kTetraPly;
  huge.replace(huge.find("element vertex 4"), 16, "element vertex 1000000000");
  Write(dir, "m.ply", huge);
  EXPECT_NE(BuildError(dir / "s.yaml").find("PLY header declares 1000000000 elements 'vertex', more than the limit"),
            std::string::npos);
  std::string nan = kTetraPly;
  nan.replace(nan.find("0.05 0 0"), 8, "nan 0 0");
  Write(dir, "m.ply", nan);
  EXPECT_NE(BuildError(dir / "s.yaml").find("s.yaml:2: objects[0].mesh"), std::string::npos) << BuildError(dir / "s.yaml");
  // The mesh itself: a FIFO, a folder, a symbolic-link loop are refused naming the key.
  std::filesystem::remove(dir / "m.ply");
  ASSERT_EQ(mkfifo((dir / "m.ply").c_str(), 0644), 0);
  EXPECT_NE(BuildError(dir / "s.yaml").find("s.yaml:2: objects[0].mesh: mesh file " + (dir / "m.ply").string() +
                                            ": is a FIFO, expected a regular file"),
            std::string::npos);
  std::filesystem::remove(dir / "m.ply");
  std::filesystem::create_symlink(dir / "m.ply", dir / "m.ply");
  EXPECT_NE(BuildError(dir / "s.yaml").find("Too many levels of symbolic links"), std::string::npos);
}

std::string ManyObjects(int n, const std::string& extra = "") {
  std::string y = "placement: {mode: drop}\nobjects:\n";
  for (int i = 0; i < n; ++i)
    y += "  - {name: o" + std::to_string(i) + ", shape: sphere, radius: 0.02, mass: 0.05" + extra + "}\n";
  return y;
}

// Before: no limit (about 3000 textured objects passed MuJoCo's texture limit, 90 failed with
// "could not create mjData" and no key).
TEST(SceneLimits, MoreObjectsThanTheLimitIsBadInputNamingTheKey) {
  try {
    ParseScenario(ManyObjects(3000, ", texture: {type: stripes}"), "many.yaml");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "many.yaml:3: objects: expected 1 to 100 entries, got 3000");
  }
  EXPECT_NO_THROW(ParseScenario(ManyObjects(static_cast<int>(kMaxObjects)), "many.yaml"));
}

// Before: 150 constraint rows per object (a 60-object bin held 1 GB of dense buffers per
// worker), and every object waited at one point, so from about 30 objects the first
// mj_forward overflowed the contact buffer and every trial was sim_unstable.
TEST(SceneLimits, BuffersStayBoundedAndObjectsWaitApart) {
  const auto scene = SimScene::Build(ParseScenario(ManyObjects(60), "sixty.yaml"));
  const mjModel* m = scene->model();
  const double dense_mb = 12.0 * m->njmax * m->njmax / 1e6;  // efc_AR and its column indices
  EXPECT_LT(dense_mb, 150) << "njmax " << m->njmax;
  SimState state(scene);  // resets and moves the arm to its observe pose (an mj_forward)
  EXPECT_EQ(state.data()->warning[mjWARN_CONTACTFULL].number, 0);
  EXPECT_EQ(state.data()->ncon, 0);
  const auto largest = SimScene::Build(ParseScenario(ManyObjects(static_cast<int>(kMaxObjects)), "max.yaml"));
  EXPECT_LT(12.0 * largest->model()->njmax * largest->model()->njmax / 1e6, 400);
}

}  // namespace
}  // namespace pb
