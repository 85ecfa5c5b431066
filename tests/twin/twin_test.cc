// The real backend against the MuJoCo-backed twin in this process, over 127.0.0.1 with free
// ports: the seeded scene the twin places, a full pick, the dry run, and every injected fault
// ending as a clean outcome with the arm stopped and a complete record.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "drivers/real_backend.h"
#include "drivers/twin_control.h"
#include "pipeline/campaign/records.h"
#include "pipeline/campaign/trial.h"
#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/results/results.h"
#include "sim/renderer.h"
#include "sim/target_choice.h"
#include "sim/sim_state.h"
#include "sim/twin/twin.h"
#include "tests/drivers/process_util.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using testing::RepoPath;
using testing::ScopedScratchDir;

// One scenario with a planner that needs no truth, and a seed whose pick succeeds in the
// simulator (`pickbench pick scenarios/single_cylinder.yaml --planner gmm_handles --detector
// histogram --seed 3`).
constexpr const char* kScenario = "scenarios/single_cylinder.yaml";
constexpr std::uint64_t kSeed = 3;

// The shared 2-core machine stalls a process for tens of milliseconds now and then: the
// driver's staleness rule is widened (200 ms, watchdog 2 Hz) so that only injected faults
// trip it, as in the drivers' own motion tests.
UrMotionOptions Tolerant() {
  UrMotionOptions o;
  o.rtde.stale_periods = 24.0;
  o.program.stale_steps = 25;
  o.program.watchdog_hz = 2.0;
  return o;
}

struct TwinSetup {
  explicit TwinSetup(const std::string& name, const TwinFaults& faults = {}) : dir(name) {
    twin_scenario = LoadScenario(RepoPath(kScenario));
    TwinOptions o;
    ParseTwinPorts("0", o.ports);
    o.camera_dir = dir / "camera";
    o.out = dir / "twin";
    o.faults = faults;
    o.seed = kSeed;
    twin = std::make_unique<Twin>(twin_scenario, o);
    twin->WriteCellFile(twin_scenario.cell_file, dir / "cell.yaml", "frames", 0.4);
    client = LoadScenario(RepoPath(kScenario), dir / "cell.yaml");
  }
  TrialResult Pick(bool execute, std::uint64_t seed = kSeed) {
    RealBackendOptions o;
    o.execute = execute;
    o.out = dir / "out";
    o.motion = Tolerant();
    o.operator_messages = false;
    const auto backend = MakeRealBackend(o);
    auto instance = backend->Open(client);
    TrialConfig cfg = TrialConfigFor(client);
    cfg.planner = "gmm_handles";
    cfg.detector = "histogram";
    TrialResult r = RunTrial(*instance, client, seed, cfg);
    r.backend = backend->name();
    // The record as pick and run write it, parsed back as the summaries read it.
    RecordContext ctx;
    ctx.scenario_file = kScenario;
    ctx.planner = cfg.planner;
    ctx.versions = backend->Versions();
    record = MakeTrialRecord(r, ctx);
    ParseTrialRecord(record, "trial");
    return r;
  }
  // Waits until the twin's arm is at rest (rad/s on every joint).
  bool ArmStops(double timeout_s = 3.0) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      if (twin->ur().Status().qd.cwiseAbs().maxCoeff() < 1e-3) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
  ScopedScratchDir dir;
  Scenario twin_scenario, client;
  std::unique_ptr<Twin> twin;
  nlohmann::json record;
};

TEST(TwinScene, TheTwinPlacesTheSimulatorsSeededScene) {
  TwinSetup t("twin_scene");
  TwinControlClient control("127.0.0.1", static_cast<uint16_t>(t.twin->ports().control));
  const nlohmann::json r = control.Request({{"cmd", "scene"}, {"seed", 11}});
  // The same placement as the simulator's, from the same seed.
  SimState reference(t.twin->world().scene_ptr());
  PlaceAndSettle(reference, 11);
  {
    // The same visible-target draw as the simulator's backend (sim/target_choice.h).
    reference.TeleportArm(t.twin->world().scene().observe_q());
    Renderer renderer(reference.scene());
    std::vector<int> all(reference.scene().objects().size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    EXPECT_EQ(r.at("target"), ChooseTarget(reference, renderer, 11, all));
  }
  {
    std::lock_guard<std::mutex> lock(t.twin->world().mutex());
    const Eigen::Vector3d twin_p = t.twin->world().state().ObjectPose(0).translation();
    EXPECT_LT((twin_p - reference.ObjectPose(0).translation()).norm(), 2e-3);
  }
  // The arm is at its observe pose and the controller holds it there.
  t.twin->ur().WaitSteps(30);
  EXPECT_LT((t.twin->ur().Status().q - t.twin->world().scene().observe_q()).cwiseAbs().maxCoeff(), 2e-3);
  // Requests the twin cannot serve are refused with a reason, not dropped.
  try {
    control.Request({{"cmd", "pick"}, {"target", "no_such_object"}});
    ADD_FAILURE() << "an unknown target was accepted";
  } catch (const TwinControlError& e) {
    EXPECT_EQ(e.error(), "input");
  }
  EXPECT_THROW(control.Request({{"cmd", "fly"}}), TwinControlError);
}

TEST(TwinPick, DryRunMovesNothing) {
  TwinSetup t("twin_dry_run");
  const TrialResult r = t.Pick(false);
  EXPECT_EQ(r.outcome, "dry_run") << r.message;
  EXPECT_EQ(t.record.at("real_mode"), "dry_run");
  ASSERT_EQ(r.scored_by.size(), 1u);
  EXPECT_NE(r.scored_by[0].find("dry run"), std::string::npos);
  EXPECT_NE(r.message.find("nothing moved"), std::string::npos) << r.message;
  const UrEmulatorStatus u = t.twin->ur().Status();
  EXPECT_EQ(u.programs_started, 0u);   // no program sent
  EXPECT_EQ(u.servo_steps, 0u);        // no set-point executed
  EXPECT_EQ(t.twin->gripper().Status().commands_accepted, 0u);  // no gripper command
  // The planned motions and their overlay.
  const auto dir = t.dir / "out" / "dry_run" / "single_cylinder" / ("seed_" + std::to_string(kSeed));
  EXPECT_TRUE(std::filesystem::exists(dir / "motions.json"));
  EXPECT_TRUE(std::filesystem::exists(dir / "motions.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "motion_0.csv"));
  const nlohmann::json motions = nlohmann::json::parse(ReadInputFile(dir / "motions.json", "motions"));
  EXPECT_GE(motions.size(), 4u);  // pre-grasp, approach, lift, retreat (and the hold)
}

TEST(TwinPick, AFullPickThroughTheNetworkPath) {
  TwinSetup t("twin_full_pick");
  const TrialResult r = t.Pick(true);
  EXPECT_EQ(r.outcome, "success") << r.stage << ": " << r.message;
  ASSERT_FALSE(r.scored_by.empty());
  EXPECT_EQ(r.scored_by[0].rfind("twin physics", 0), 0u) << r.scored_by[0];
  // The cell's own verdicts beside the twin's.
  std::map<std::string, std::string> v(r.verdicts.begin(), r.verdicts.end());
  EXPECT_EQ(v["twin_physics"], "success");
  EXPECT_EQ(v["grip"], "success");
  EXPECT_GE(r.lift_height, 0.05);
  EXPECT_TRUE(t.ArmStops());
  const nlohmann::json s = t.twin->Status();
  EXPECT_EQ(s.at("picks"), 1);
  EXPECT_EQ(s.at("verdicts"), 1);
  EXPECT_EQ(s.at("programs_started"), 1);  // one program for the whole session
  EXPECT_TRUE(s.at("gripper").at("grip_detected").get<bool>());
}

struct FaultCase {
  const char* name;
  const char* spec;
  const char* outcome;
  StopCause cause;
  const char* message;  // a part of the record's message
  bool arm;             // a fault of the arm (else of the gripper)
};

class TwinFault : public ::testing::TestWithParam<FaultCase> {};

TEST_P(TwinFault, EndsCleanlyWithTheArmStoppedAndTheRecordComplete) {
  const FaultCase& c = GetParam();
  TwinFaults f;
  ParseTwinFault(c.spec, f);
  TwinSetup t(std::string("twin_fault_") + c.name, f);
  const TrialResult r = t.Pick(true);
  EXPECT_EQ(r.outcome, c.outcome) << r.stage << ": " << r.message;
  EXPECT_EQ(r.stop_cause, ToString(c.cause)) << r.message;
  EXPECT_NE(r.message.find(c.message), std::string::npos) << r.message;
  // The arm's faults come mid-motion (the first long motion is the one to the pre-grasp);
  // the gripper's at its next command, the opening for the approach.
  EXPECT_EQ(r.stage, "pregrasp") << r.message;
  if (c.arm) EXPECT_EQ(r.message.rfind("to pre-grasp: ", 0), 0u) << r.message;
  else EXPECT_EQ(r.message.rfind("opening for the approach: ", 0), 0u) << r.message;
  EXPECT_TRUE(t.ArmStops()) << "the arm still moves: " << t.twin->ur().Status().qd.transpose();
  // The record has everything the summaries need, and the twin's verdict.
  for (const char* key : {"outcome", "stage", "message", "stop_cause", "scored_by", "verdicts", "seed", "target"})
    EXPECT_TRUE(t.record.contains(key)) << key;
  EXPECT_EQ(t.record.at("verdicts").at("twin_physics"), c.outcome);
}

INSTANTIATE_TEST_SUITE_P(
    Faults, TwinFault,
    ::testing::Values(
        FaultCase{"drop", "drop_connection@0.4", "fault", StopCause::kConnectionLost, "RTDE connection lost", true},
        FaultCase{"stale", "stale_stream@0.4", "fault", StopCause::kStaleData, "RTDE data stale", true},
        FaultCase{"pstop", "protective_stop@0.4", "stopped", StopCause::kProtectiveStop, "PROTECTIVE_STOP", true},
        FaultCase{"estop", "estop@0.4", "fault", StopCause::kEmergencyStop, "ROBOT_EMERGENCY_STOP", true},
        FaultCase{"malformed", "malformed_packet@0.4", "fault", StopCause::kConnectionLost, "needs", true},
        FaultCase{"gripper_safety", "gripper_safety_error@0.2", "fault", StopCause::kControllerFault, "safety error", false},
        FaultCase{"slow_modbus", "slow_modbus@0.2=1.0", "fault", StopCause::kControllerFault, "no reply within", false},
        FaultCase{"missing_modbus", "missing_modbus@0.2", "fault", StopCause::kControllerFault, "no reply within", false}),
    [](const ::testing::TestParamInfo<FaultCase>& i) { return std::string(i.param.name); });

TEST(TwinFaultCamera, ACameraThatStopsSendingEndsTheTrialAsATimeoutAtTheCapture) {
  TwinFaults f;
  ParseTwinFault("camera_timeout@0", f);
  TwinSetup t("twin_fault_camera", f);
  const auto t0 = std::chrono::steady_clock::now();
  const TrialResult r = t.Pick(true);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.outcome, "timeout") << r.stage << ": " << r.message;
  EXPECT_EQ(r.stage, "capture") << r.message;
  EXPECT_EQ(r.message.rfind("capture: ", 0), 0u) << r.message;
  EXPECT_LT(wall, 60.0);  // the camera's timeout (real.camera.timeout, 5 s), not a hang
  EXPECT_TRUE(t.ArmStops());
  EXPECT_EQ(t.twin->FiredFaults(), std::vector<std::string>{"camera: stream stopped"});
  EXPECT_EQ(t.record.at("verdicts").at("twin_physics"), "timeout");
  EXPECT_EQ(t.record.at("stage"), "capture");
}

}  // namespace
}  // namespace pb
