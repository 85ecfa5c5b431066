// Backend `real`: the real cell behind the backend seam (pipeline/campaign/backend.h) - the
// UR10 through RTDE and the control program (drivers/ur/ur_motion.h), the RG2 through its
// Compute Box (drivers/rg2/rg2_modbus.h), the wrist camera through libfreenect or frame
// folders - with the connection settings of the cell file's `real:` section
// (pipeline/robot/real_config.h). No truth; one arm, so one trial at a time.
//
// Safety, always on:
//   - no default address: without real.controller.host (or real.gripper.host) the backend is
//     bad input naming the key;
//   - dry run unless execute is set: the backend reads the robot's state and the camera,
//     plans, checks every motion against the cell and writes the planned motions and their
//     overlay image, and moves nothing (no program is sent, no register written, no gripper
//     command); the record's outcome is `dry_run`;
//   - the speed slider is the cell's safety.speed_fraction (at most max_speed_fraction); every
//     trajectory is checked against the cell's joint limits and the flange's workspace box
//     before it is sent (refused: `stopped`, stop cause safety_limit);
//   - motion only in RUNNING with NORMAL safety; a protective stop, an e-stop, a non-normal
//     mode, stale RTDE data (late by more than three periods) or a lost connection stops the
//     arm and ends the trial with its reason, printed for the operator on stderr;
//   - nothing here powers on, releases brakes, unlocks a protective stop or power-cycles the
//     gripper.
//
// Scoring without truth: the RG2 reports a grip at a width above real.gripper.min_grip_width
// after the lift and the hold (pipeline/pick/grip_scorer.h), and a capture after the retreat
// confirms that the target's place is empty where the camera sees it. With a `real.twin`
// section (the loopback twin, `pickbench twin`) the twin also places each trial's seeded scene
// and scores the pick from its physics as the simulator does; that verdict is the outcome and
// the cell's own verdicts are kept beside it (TrialResult::verdicts).
#pragma once

#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "drivers/rg2/rg2_modbus.h"
#include "drivers/ur/ur_motion.h"
#include "pipeline/campaign/backend.h"
#include "pipeline/robot/real_config.h"

namespace pb {

class RtdeClient;

struct RealBackendOptions {
  bool execute = false;  // --execute: move the arm and the gripper; otherwise a dry run
  // Where a dry run writes its planned motions and overlay images (dry_run/<scenario>/seed_S/);
  // empty: nowhere.
  std::filesystem::path out;
  bool operator_messages = true;  // print each safety stop for the operator on stderr
  // Driver tuning (tests): the stale threshold and watchdog, as UrMotionOptions has them.
  std::optional<UrMotionOptions> motion;
};

std::shared_ptr<const Backend> MakeRealBackend(RealBackendOptions options = {});

// Checks that the scenario's cell has what the real backend needs: the controller's and the
// Compute Box's addresses, a folder for camera.source frames (unless a twin provides it), a
// plain pick scenario (no declutter). Throws InputError "FILE:LINE: real.controller.host: ...".
void CheckRealCell(const Scenario& scenario);

// Why `trajectory` may not be sent: a sample (every dt s and the end) outside the cell's joint
// limits (safety.joint_lower/upper) or with the flange outside the workspace box
// (safety.workspace_min/max, base frame, the cell's DH); "" when it may.
std::string CheckMotionAgainstCell(const JointTrajectory& trajectory, const PickCell& cell, double dt = 0.01);

// What a person must know about a motion that did not finish: what stopped the arm and what
// they have to do (pickbench recovers nothing by itself). "" for kOk.
std::string OperatorMessage(const MotionResult& result);

// The check after the retreat: is the target's place (p_B, the grasp's tool centre, inside
// the object when it was gripped) empty in a frame taken from where the arm is now? Samples a
// disc of radius 1.5 cm around p_B across the line of sight: a surface beyond the place on most
// of them (depth > its depth + 3 cm) is "empty"; a surface at the place (within 10 cm in front
// to 3 cm behind) on half of them is "occupied"; otherwise, or when the place is out of view,
// has no depth or is hidden behind the gripper and what it holds, "inconclusive".
struct PlaceCheck {
  std::string verdict;  // empty | occupied | inconclusive
  std::string message;
  int samples = 0, beyond = 0, at = 0, in_front = 0, no_reading = 0;
};
PlaceCheck CheckPlaceEmpty(const RgbdFrame& after, const Eigen::Vector3d& p_B);

// One motion the arm was asked for, with its result (the dry run writes them out).
struct PlannedMotion {
  JointTrajectory trajectory;
  MotionResult result;
  double hold_s = -1;  // >= 0: a hold of this long instead of a trajectory
};

// The UR10 of a real cell. Execute() checks the trajectory against the cell, then follows it
// through UrMotionDriver; every failure is a MotionResult (never an exception), and the state
// queries keep answering with the last state after the link is gone.
class RealArm : public Arm {
 public:
  // Connects, starts the control program once and sets the speed slider. Throws RtdeError /
  // NetworkError naming host:port when the controller cannot be reached or will not run it.
  // `tuning` (tests): the driver's options in full instead of the defaults with the cell's
  // staleness rule (host and ports always come from `config`).
  RealArm(const PickCell& cell, const RealControllerConfig& config,
          std::optional<UrMotionOptions> tuning = std::nullopt, bool operator_messages = true);
  ~RealArm() override;
  Ur10Joints JointPositions() const override;
  Eigen::Isometry3d FlangePose() const override;
  MotionResult Execute(const JointTrajectory& trajectory, double timeout_s) override;
  MotionResult Hold(double seconds) override;
  void Stop() override;
  double Now() const override;

  UrMotionDriver& driver() { return *driver_; }
  double speed_slider() const { return slider_; }
  const std::vector<PlannedMotion>& motions() const { return motions_; }

 private:
  void Remember() const;
  MotionResult Report(MotionResult r);
  PickCell cell_;
  std::unique_ptr<UrMotionDriver> driver_;
  double slider_ = 0.1;
  bool operator_messages_;
  std::vector<PlannedMotion> motions_;
  mutable std::mutex mutex_;
  mutable UrRobotState last_;
  mutable bool have_last_ = false;
};

// The dry run's arm: reads the controller's state (RTDE outputs only: no input register is
// claimed, no program sent), checks each motion against the cell and the measured start, and
// then only pretends it ran (its joint positions become the motion's end, its clock advances
// by the motion's duration).
class DryRunArm : public Arm {
 public:
  DryRunArm(const PickCell& cell, const RealControllerConfig& config);
  ~DryRunArm() override;
  Ur10Joints JointPositions() const override { return q_; }
  Eigen::Isometry3d FlangePose() const override;
  MotionResult Execute(const JointTrajectory& trajectory, double timeout_s) override;
  MotionResult Hold(double seconds) override;
  void Stop() override {}
  double Now() const override { return clock_; }
  // The measured state (the camera's pose comes from where the arm really is).
  Eigen::Isometry3d MeasuredFlangePose() const;
  // "" when the robot could move now (RUNNING, NORMAL), else why not.
  std::string NotReady() const;
  const std::vector<PlannedMotion>& motions() const { return motions_; }

 private:
  PickCell cell_;
  std::unique_ptr<RtdeClient> rtde_;
  Ur10Joints q_ = Ur10Joints::Zero();
  double clock_ = 0;
  std::vector<PlannedMotion> motions_;
};

// The RG2: widths at this interface are between the fingertips (the pipeline's pads), i.e. the
// RG2's "width with offset"; commands add twice the fingertip offset the gripper reports.
// Modbus failures become kFault results; the status queries return the last answer and
// remember the failure (error()).
class RealGripper : public Gripper {
 public:
  RealGripper(const RealGripperConfig& config, bool operator_messages = true);
  MotionResult Move(double width_m, double force_n, double timeout_s) override;
  double Width() const override;
  bool Busy() const override;
  bool GripDetected() const override;
  void Stop() override;
  // The first failure of a status read or a command since construction ("" if none).
  std::string error() const;

 private:
  bool Read() const;
  mutable std::unique_ptr<Rg2Client> client_;
  mutable Rg2Status last_;
  mutable std::string error_;
  mutable std::mutex mutex_;
  bool operator_messages_;
};

// The dry run's gripper: reads the RG2's status once and sends nothing. A close "grips" at the
// width it had (the dry run cannot know), so the cycle goes on to plan and check the lift and
// the retreat.
class DryRunGripper : public Gripper {
 public:
  explicit DryRunGripper(const RealGripperConfig& config);
  MotionResult Move(double width_m, double force_n, double timeout_s) override;
  double Width() const override { return width_; }
  bool Busy() const override { return false; }
  bool GripDetected() const override { return gripped_; }
  void Stop() override {}

 private:
  double width_ = 0;
  bool gripped_ = false;
};

// The wrist camera of a real cell: a Kinect (libfreenect; a fakenect recording with the fake
// library on the library path) or a frame stream / folder, waiting `settle` before each frame;
// X_BC = the measured flange pose times the cell's camera mount. Device problems become
// pb::TimeoutError / pb::DeviceError for the pick cycle.
class RealCamera : public Camera {
 public:
  RealCamera(const RealCameraConfig& config, const std::filesystem::path& folder,
             std::function<Eigen::Isometry3d()> flange_pose, const Eigen::Isometry3d& X_FC);
  RgbdFrame Capture(double timeout_s) override;

 private:
  std::shared_ptr<Camera> camera_;
  RealCameraConfig config_;
};

}  // namespace pb
