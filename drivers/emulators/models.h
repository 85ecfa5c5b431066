// The physics behind the emulated controllers, as interfaces: the emulated UR controller
// commands an EmulatedArmModel once per controller step, the emulated RG2 commands an
// EmulatedGripperModel. The defaults here are kinematic (speed- and acceleration-limited
// following, fingers at a constant speed stopping on an optional object); the twin backs the
// same interfaces with the MuJoCo scene (sim/).
//
// Threading: each model is called from one emulator thread only (the controller's step
// thread, the Modbus server thread), never concurrently.
// Units SI: rad, rad/s, rad/s^2, m, m/s, N, s.
#pragma once

#include <optional>
#include <string>

#include "pipeline/robot/ur10_kinematics.h"

namespace pb {

struct EmulatedArmState {
  Ur10Joints q = Ur10Joints::Zero();   // rad, measured
  Ur10Joints qd = Ur10Joints::Zero();  // rad/s, measured
};

class EmulatedArmModel {
 public:
  virtual ~EmulatedArmModel() = default;
  // Advances the arm by dt (s) while the controller commands the joint positions q_command
  // for the end of the step (its interpolated servo target, or its braking profile); returns
  // the state at the end of the step. A physical model may lag, or stop on a contact.
  virtual EmulatedArmState Step(double dt, const Ur10Joints& q_command) = 0;
  virtual EmulatedArmState State() const = 0;
  // A protective stop the arm itself calls for after the last Step (a physical model that hit
  // the cell, or is blocked by an object it pushes on, as a real UR10 stops on the force it
  // would need), with the reason; nullopt when none. The emulator asks after every Step and
  // raises the stop. The kinematic default never asks.
  virtual std::optional<std::string> TakeProtectiveStop() { return std::nullopt; }
};

struct KinematicArmLimits {
  Ur10Joints max_velocity = Eigen::Map<const Ur10Joints>(kUr10MaxJointSpeed.data());  // rad/s
  // rad/s^2: what the joint servos can do, above the trajectory planner's 2-4 rad/s^2 so that
  // feasible commands are followed exactly. A chosen value.
  Ur10Joints max_acceleration = Ur10Joints::Constant(15.0);
};

// Follows the command exactly when that is within the limits; otherwise accelerates toward it
// as fast as the limits allow, braking so as to stop at a target that stays put.
class KinematicArmModel : public EmulatedArmModel {
 public:
  explicit KinematicArmModel(const Ur10Joints& q0 = Ur10Joints::Zero(), KinematicArmLimits limits = {});
  EmulatedArmState Step(double dt, const Ur10Joints& q_command) override;
  EmulatedArmState State() const override { return state_; }

 private:
  KinematicArmLimits limits_;
  EmulatedArmState state_;
  Ur10Joints last_command_;
  bool have_command_ = false;
};

struct EmulatedGripperState {
  double width_m = 0.0;  // between the fingers (no fingertip offset)
  bool moving = false;
  bool grip_detected = false;  // stopped on an object with the commanded force
};

class EmulatedGripperModel {
 public:
  virtual ~EmulatedGripperModel() = default;
  // Starts a motion toward target_width_m with grip force force_n.
  virtual void Command(double target_width_m, double force_n) = 0;
  virtual void Stop() = 0;
  virtual EmulatedGripperState Step(double dt) = 0;
  virtual EmulatedGripperState State() const = 0;
};

// Fingers move at `speed_m_s` (width rate; a chosen 0.1 m/s, the RG2's real figure is
// unverified here) and stop at the target, or on an object of width object_width_m when
// closing onto it with a force > 0 (then grip_detected).
class KinematicGripperModel : public EmulatedGripperModel {
 public:
  explicit KinematicGripperModel(double width0_m = 0.1, double speed_m_s = 0.1,
                                 std::optional<double> object_width_m = std::nullopt);
  void Command(double target_width_m, double force_n) override;
  void Stop() override;
  EmulatedGripperState Step(double dt) override;
  EmulatedGripperState State() const override { return state_; }
  // An object between the fingers (nullopt: none). Takes effect on the next Step.
  void SetObjectWidth(std::optional<double> width_m) { object_ = width_m; }

 private:
  double speed_;
  std::optional<double> object_;
  double target_ = 0.0;
  double force_ = 0.0;
  EmulatedGripperState state_;
};

}  // namespace pb
