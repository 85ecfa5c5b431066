// The contract the drivers must meet, checked with scripted Arm, Gripper and Camera fakes
// behind the backend seam: a timeout, a protective stop mid-approach, a collision, a missed
// close, a dropped connection, a failed capture, a gripper fault and Stop() from another thread
// each end with the arm stopped, a clear outcome and reason, and a complete trial record.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "pipeline/campaign/records.h"
#include "pipeline/campaign/trial.h"
#include "pipeline/core/check.h"
#include "pipeline/pick/grip_scorer.h"
#include "pipeline/results/results.h"

namespace pb {
namespace {

// What the fakes do, motion by motion.
struct Script {
  // Arm::Execute calls in order (observe, to pre-grasp, approach, lift, retreat): the result of
  // call i, ok when absent.
  std::map<int, MotionResult> execute;
  int block_call = -1;         // this Execute blocks until Stop() (then kStopped, kStopRequested)
  bool grip = true;            // the close ends on an object
  MotionResult close;          // the close's result
  bool lose_grip_in_lift = false;
  enum class CameraFault { kNone, kDropped, kTimeout } camera = CameraFault::kNone;
};

class FakeArm;
// The arm blocked in the Execute call of Script::block_call (for the thread that stops it).
std::atomic<FakeArm*> g_blocked_arm{nullptr};

struct Log {
  int executes = 0;
  int executes_after_failure = 0;
  int arm_stops = 0;
  bool failed = false;
};

class FakeArm : public Arm {
 public:
  FakeArm(const Script& s, Log& log) : s_(s), log_(log) {}
  Ur10Joints JointPositions() const override { return q_; }
  Eigen::Isometry3d FlangePose() const override { return Ur10Fk(q_); }
  MotionResult Execute(const JointTrajectory& traj, double timeout_s) override {
    const int call = log_.executes++;
    if (log_.failed) ++log_.executes_after_failure;
    MotionResult r;
    if (call == s_.block_call) {
      g_blocked_arm = this;
      std::unique_lock<std::mutex> lock(mutex_);
      const bool stopped = cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return stop_; });
      r.status = stopped ? MotionStatus::kStopped : MotionStatus::kTimeout;
      r.cause = stopped ? StopCause::kStopRequested : StopCause::kNone;
      r.message = stopped ? "stopped on request" : "not stopped";
    } else if (auto it = s_.execute.find(call); it != s_.execute.end()) {
      r = it->second;
    }
    if (r.ok()) {
      q_ = traj.end();
      now_ += traj.duration();
    } else {
      log_.failed = true;
    }
    return r;
  }
  MotionResult Hold(double seconds) override {
    now_ += seconds;
    return {};
  }
  void Stop() override {
    ++log_.arm_stops;
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    cv_.notify_all();
  }
  double Now() const override { return now_; }

 private:
  const Script& s_;
  Log& log_;
  Ur10Joints q_ = Ur10Joints::Zero();
  double now_ = 0;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
};

class FakeGripper : public Gripper {
 public:
  FakeGripper(const Script& s, const Log& log) : s_(s), log_(log) {}
  MotionResult Move(double width_m, double, double) override {
    if (width_m == 0.0) {  // the close
      if (!s_.close.ok()) return s_.close;
      width_ = s_.grip ? 0.06 : 0.0;
      grip_ = s_.grip;
      return {};
    }
    width_ = width_m;
    grip_ = false;
    return {};
  }
  double Width() const override { return width_; }
  bool Busy() const override { return false; }
  bool GripDetected() const override { return grip_ && !(s_.lose_grip_in_lift && log_.executes > 3); }
  void Stop() override {}

 private:
  const Script& s_;
  const Log& log_;
  double width_ = 0.11;
  bool grip_ = false;
};

class FakeCamera : public Camera {
 public:
  explicit FakeCamera(const Script& s) : s_(s) {}
  RgbdFrame Capture(double) override {
    if (s_.camera == Script::CameraFault::kDropped) throw DeviceError("camera 'fake': connection dropped");
    if (s_.camera == Script::CameraFault::kTimeout) throw TimeoutError("camera 'fake': no frame within 5 s");
    RgbdFrame f;
    f.rgb = cv::Mat(480, 640, CV_8UC3, cv::Scalar(90, 90, 90));
    f.depth = cv::Mat(480, 640, CV_32FC1, cv::Scalar(0.7));
    f.camera_name = "fake";
    return f;
  }

 private:
  const Script& s_;
};

// A box standing in the middle of the bin, as a backend with truth would report it.
class BoxTruth : public Truth {
 public:
  explicit BoxTruth(const PickCell& cell) : cell_(cell) {}
  std::vector<TrueObject> Objects() const override {
    TrueObject o;
    o.name = "box";
    o.shape = Shape::kBox;
    o.size = {0.06, 0.06, 0.10};
    o.X_BO = cell_.X_BN * Eigen::Translation3d(0.0, 0.0, 0.05);
    o.instance_id = 1;
    auto pts = std::make_shared<std::vector<Eigen::Vector3d>>();
    for (int k = 0; k < 8; ++k) pts->emplace_back(k & 1 ? 0.03 : -0.03, k & 2 ? 0.03 : -0.03, k & 4 ? 0.05 : -0.05);
    o.surface_points = pts;
    return {o};
  }

 private:
  const PickCell& cell_;
};

class FakePick : public PickSession {
 public:
  FakePick(const Script& s, Log& log, const PickCell& cell) : arm_(s, log), gripper_(s, log), camera_(s), truth_(cell) {}
  Arm& arm() override { return arm_; }
  Gripper& gripper() override { return gripper_; }
  Camera& camera() override { return camera_; }
  const Truth* truth() const override { return &truth_; }
  void Score(const PickCycleResult& cycle, const ScoreConfig&, TrialResult& out) override {
    const GripVerdict v = ScoreByGrip(cycle);
    out.outcome = v.outcome;
    out.scored_by = v.checks;
    if (!v.message.empty()) out.message += (out.message.empty() ? "" : "; ") + v.message;
  }

 private:
  FakeArm arm_;
  FakeGripper gripper_;
  FakeCamera camera_;
  BoxTruth truth_;
};

class FakeScene : public SceneSession {
 public:
  FakeScene(const Script& s, Log& log, const PickCell& cell) : s_(s), log_(log), cell_(cell) {}
  std::string FirstTarget() const override { return "box"; }
  std::vector<std::string> ObjectsInBin() const override { return {"box"}; }
  double prepare_wall_s() const override { return 0; }
  std::unique_ptr<PickSession> BeginPick(const std::string&, std::uint64_t) override {
    return std::make_unique<FakePick>(s_, log_, cell_);
  }
  std::string EndPick(const TrialResult&) override { return ""; }

 private:
  const Script& s_;
  Log& log_;
  const PickCell& cell_;
};

class FakeInstance : public BackendInstance {
 public:
  explicit FakeInstance(const Script& s) : s_(s), cell_(MakePickCell(CellConfig{})) {}
  const PickCell& cell() const override { return cell_; }
  std::unique_ptr<SceneSession> StartScene(std::uint64_t) override {
    return std::make_unique<FakeScene>(s_, log, cell_);
  }
  Log log;

 private:
  const Script& s_;
  PickCell cell_;
};

Scenario OneBox() {
  Scenario s;
  s.name = "contract";
  ObjectConfig o;
  o.name = "box";
  o.shape = Shape::kBox;
  s.objects.push_back(o);
  return s;
}

struct Outcome {
  TrialResult result;
  Log log;
};

Outcome RunScripted(const Script& script) {
  FakeInstance instance(script);
  const Scenario sc = OneBox();
  TrialConfig cfg = TrialConfigFor(sc);
  cfg.planner = "oracle";
  Outcome o{RunTrial(instance, sc, 1, cfg), instance.log};
  // The record of every ending is complete: it parses as a record the summaries accept.
  RecordContext ctx;
  ctx.scenario_file = "contract.yaml";
  const nlohmann::json j = MakeTrialRecord(o.result, ctx);
  const TrialRecord rec = ParseTrialRecord(j, "contract");
  EXPECT_EQ(rec.outcome, o.result.outcome);
  EXPECT_FALSE(j.at("stage").get<std::string>().empty());
  EXPECT_FALSE(j.at("scored_by").empty());
  return o;
}

MotionResult Fail(MotionStatus status, StopCause cause, const std::string& message) {
  MotionResult m;
  m.status = status;
  m.cause = cause;
  m.message = message;
  return m;
}

// Execute call indices of a pick: 0 observe, 1 to pre-grasp, 2 approach, 3 lift, 4 retreat.
constexpr int kApproach = 2, kLift = 3;

TEST(PickCycleContract, ScriptedPickRunsToSuccess) {
  const Outcome o = RunScripted(Script{});
  EXPECT_EQ(o.result.outcome, "success") << o.result.stage << ": " << o.result.message;
  EXPECT_EQ(o.result.stage, "done");
  EXPECT_EQ(o.log.executes, 5);
  EXPECT_EQ(o.log.arm_stops, 0);
}

TEST(PickCycleContract, TimeoutStopsTheArm) {
  Script s;
  s.execute[kApproach] = Fail(MotionStatus::kTimeout, StopCause::kNone, "did not finish in 30 s");
  const Outcome o = RunScripted(s);
  EXPECT_EQ(o.result.outcome, "timeout");
  EXPECT_EQ(o.result.stage, "approach");
  EXPECT_NE(o.result.message.find("did not finish in 30 s"), std::string::npos) << o.result.message;
  EXPECT_GE(o.log.arm_stops, 1);
  EXPECT_EQ(o.log.executes_after_failure, 0);
}

TEST(PickCycleContract, ProtectiveStopMidApproachIsStoppedNotCollision) {
  Script s;
  s.execute[kApproach] = Fail(MotionStatus::kStopped, StopCause::kProtectiveStop, "safety_mode PROTECTIVE_STOP");
  const Outcome o = RunScripted(s);
  EXPECT_EQ(o.result.outcome, "stopped");
  EXPECT_EQ(o.result.stop_cause, "protective_stop");
  EXPECT_EQ(o.result.stage, "approach");
  EXPECT_NE(o.result.message.find("PROTECTIVE_STOP"), std::string::npos);
  EXPECT_GE(o.log.arm_stops, 1);
  EXPECT_EQ(o.log.executes_after_failure, 0);
}

TEST(PickCycleContract, ContactStopIsACollision) {
  Script s;
  s.execute[kApproach] = Fail(MotionStatus::kStopped, StopCause::kContact, "blocked by rack_lip1");
  const Outcome o = RunScripted(s);
  EXPECT_EQ(o.result.outcome, "collision");
  EXPECT_EQ(o.result.stop_cause, "contact");
}

TEST(PickCycleContract, DroppedConnectionIsAFault) {
  Script s;
  s.execute[kLift] = Fail(MotionStatus::kFault, StopCause::kConnectionLost, "RTDE 127.0.0.1:30004: connection reset");
  const Outcome o = RunScripted(s);
  EXPECT_EQ(o.result.outcome, "fault");
  EXPECT_EQ(o.result.stop_cause, "connection_lost");
  EXPECT_EQ(o.result.stage, "lift");
  EXPECT_GE(o.log.arm_stops, 1);
  EXPECT_EQ(o.log.executes_after_failure, 0);
}

TEST(PickCycleContract, MissedCloseEndsBeforeTheLift) {
  Script s;
  s.grip = false;
  const Outcome o = RunScripted(s);
  EXPECT_EQ(o.result.outcome, "missed");
  EXPECT_EQ(o.result.stage, "close");
  EXPECT_EQ(o.log.executes, 3);  // no lift after a missed close
  EXPECT_GE(o.log.arm_stops, 1);
}

TEST(PickCycleContract, GripperFaultAtTheCloseIsAFault) {
  Script s;
  s.close = Fail(MotionStatus::kFault, StopCause::kControllerFault, "RG2 status: safety error");
  const Outcome o = RunScripted(s);
  EXPECT_EQ(o.result.outcome, "fault");
  EXPECT_EQ(o.result.stage, "close");
  EXPECT_NE(o.result.message.find("safety error"), std::string::npos);
}

TEST(PickCycleContract, LostGripIsSlipped) {
  Script s;
  s.lose_grip_in_lift = true;
  const Outcome o = RunScripted(s);
  EXPECT_EQ(o.result.outcome, "slipped") << o.result.message;
  EXPECT_NE(o.result.message.find("no grip"), std::string::npos) << o.result.message;
}

TEST(PickCycleContract, CameraFaultsAreFaultAndTimeout) {
  Script s;
  s.camera = Script::CameraFault::kDropped;
  Outcome o = RunScripted(s);
  EXPECT_EQ(o.result.outcome, "fault");
  EXPECT_EQ(o.result.stage, "capture");
  EXPECT_NE(o.result.message.find("connection dropped"), std::string::npos);
  s.camera = Script::CameraFault::kTimeout;
  o = RunScripted(s);
  EXPECT_EQ(o.result.outcome, "timeout");
  EXPECT_EQ(o.result.stage, "capture");
}

TEST(PickCycleContract, StopFromAnotherThreadEndsTheMotion) {
  Script s;
  s.block_call = kApproach;
  FakeInstance instance(s);
  const Scenario sc = OneBox();
  TrialConfig cfg = TrialConfigFor(sc);
  cfg.planner = "oracle";
  g_blocked_arm = nullptr;
  std::atomic<bool> done{false};
  // An operator's stop: from another thread, while the approach runs.
  std::thread stopper([&] {
    while (!done) {
      if (FakeArm* arm = g_blocked_arm.load()) {
        arm->Stop();
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  const TrialResult r = RunTrial(instance, sc, 1, cfg);
  done = true;
  stopper.join();
  g_blocked_arm = nullptr;
  EXPECT_EQ(r.outcome, "stopped") << r.message;
  EXPECT_EQ(r.stop_cause, "stop_requested");
  EXPECT_EQ(r.stage, "approach");
  EXPECT_EQ(instance.log.executes_after_failure, 0);
}

}  // namespace
}  // namespace pb
