// The interfaces the pick cycle drives, and nothing else: Arm, Gripper, Camera. The
// simulator implements them (sim/sim_robot.h) and so will the real UR10 / RG2 / camera
// drivers (drivers/), so they are shaped for a real controller: every call has a timeout,
// reports why it stopped, and can be stopped.
//
// Units SI; joint order base to wrist 3; poses in the robot base frame B.
#pragma once

#include <Eigen/Geometry>
#include <string>

#include "pipeline/core/rgbd_frame.h"
#include "pipeline/robot/trajectory.h"
#include "pipeline/robot/ur10_kinematics.h"

namespace pb {

enum class MotionStatus {
  kOk,        // finished as commanded
  kTimeout,   // did not finish within its timeout
  kStopped,   // stopped: Stop(), a protective stop, a contact the backend will not push through
  kFault,     // the backend cannot go on (dropped connection, safety fault, unstable simulation)
};
std::string ToString(MotionStatus status);

// Why a motion was stopped or faulted (kNone when it finished or timed out).
enum class StopCause {
  kNone,
  kContact,          // blocked by a contact the backend will not push through (a collision)
  kProtectiveStop,   // the controller's protective stop
  kEmergencyStop,    // an emergency stop
  kStopRequested,    // Stop() was called
  kSafetyLimit,      // a joint, Cartesian or speed limit of the cell, or a safety mode
  kConnectionLost,   // the connection to the controller dropped
  kStaleData,        // the controller's state stream went stale
  kControllerFault,  // the controller or gripper reported a fault
  kStartMismatch,    // the trajectory does not start where the arm is
};
std::string ToString(StopCause cause);

struct MotionResult {
  MotionStatus status = MotionStatus::kOk;
  StopCause cause = StopCause::kNone;
  std::string message;   // what happened, for logs and trial records
  double duration = 0;   // s of the backend's clock
  bool ok() const { return status == MotionStatus::kOk; }
};

class Arm {
 public:
  virtual ~Arm() = default;
  virtual Ur10Joints JointPositions() const = 0;   // rad, measured
  virtual Eigen::Isometry3d FlangePose() const = 0;  // X_BF, measured
  // Follows a time-parametrised trajectory that starts at the current configuration (within
  // a small tolerance, else kFault without moving). Blocks until it has ended and the arm has
  // settled, it was stopped, or timeout_s of the backend's clock passed.
  virtual MotionResult Execute(const JointTrajectory& trajectory, double timeout_s) = 0;
  // Holds the current configuration for `seconds` (a dwell).
  virtual MotionResult Hold(double seconds) = 0;
  virtual void Stop() = 0;
  virtual double Now() const = 0;  // s, the backend's clock
};

class Gripper {
 public:
  virtual ~Gripper() = default;
  // Moves the fingers to `width_m` (distance between the pads) with grip force `force_n`;
  // blocks until not busy (target reached or an object gripped) or timeout_s passed.
  virtual MotionResult Move(double width_m, double force_n, double timeout_s) = 0;
  virtual double Width() const = 0;         // m, measured
  virtual bool Busy() const = 0;
  virtual bool GripDetected() const = 0;    // stopped on an object with the commanded force
  virtual void Stop() = 0;
};

class Camera {
 public:
  virtual ~Camera() = default;
  // One RGB-D frame with intrinsics and its pose in B; throws pb::CheckError (naming the
  // camera) when no frame arrives within timeout_s.
  virtual RgbdFrame Capture(double timeout_s) = 0;
};

}  // namespace pb
