// OnRobot RG2 gripper in simulation: the finger geometry of models/rg2.xml in closed form (for
// planners and for turning hinge angles into openings), and the controller that turns an
// (opening, force) command into the two finger-motor torques each physics step, the way the
// real gripper's firmware does (move to the width, stop at the force, report grip detected).
//
// Frame: the gripper frame G is the flange frame (UR tool0): z is the approach axis pointing
// away from the flange, the fingers close along y. Units: m, rad, N, N m, s.
#pragma once

#include <mujoco/mujoco.h>

#include "pipeline/robot/rg2_geometry.h"

namespace pb {

// Gains and thresholds of the simulated gripper firmware. Defaults suit models/rg2.xml at a
// 1-2 ms time step.
struct Rg2ControllerConfig {
  double max_speed = 0.10;         // m/s, opening rate (*unverified*, RG2 closes in about 1 s)
  double position_gain = 20.0;     // 1/s, desired opening rate per metre of opening error
  double damping = 100.0;          // N s/m, pad force per m/s of opening-rate error
  double integral_time = 0.02;     // s, of the PI velocity loop
  double target_tolerance = 0.001; // m, the target counts as reached within this
  double grip_tolerance = 0.002;   // m, a grip must stop at least this short of the target
  double stall_speed = 0.002;      // m/s, below this the fingers count as stalled
  double stall_time = 0.04;        // s, stalled at full force this long = grip detected
};

// The simulated RG2 firmware. Construct with the compiled model (it looks up the joints
// rg2_{left,right}_{finger,pad}_joint and the motors rg2_left/rg2_right by name and throws
// pb::InputError if one is missing), Command() a target, and call Step() once per physics step,
// before mj_step. Holds per-trial state; one per mjData.
//
// Control law, in opening space o (m), with the measured rate o' :
//   desired rate   v* = clamp(position_gain (o_target - o), +-max_speed)
//   pad force      f  = clamp(damping (v* - o') + integral, +-F)   (PI velocity loop)
// and each finger motor gets tau = f * L cos(theta) + feed-forward of the finger's own gravity
// and bias forces. L cos(theta) is the moment arm: with the pad kept parallel, a pad that moves
// by dy = L cos(theta) dtheta along y turns the hinge by dtheta, so by virtual work a torque tau
// balances a pad force tau / (L cos theta). Free fingers move at max_speed; fingers stopped by
// an object saturate the loop (the integral winds up to F), so each pad then presses with
// the commanded force F, whatever the opening. (A load W pulling a pad along z adds
// W tan(theta) to its normal force, as on the real linkage: +8 % for 1.5 kg held at 100 mm.)
struct Rg2Controller {
  explicit Rg2Controller(const mjModel* m, Rg2ControllerConfig config = {});

  // New target opening (m, clamped to [0, kRg2MaxOpening]) and grip force per pad (N, clamped
  // to [kRg2MinForce, kRg2MaxForce]). Clears grip detection. To grip, command an opening
  // below the object's width (by more than grip_tolerance), e.g. 0.
  void Command(double opening_m, double force_n);

  // Reads the finger state from d, writes d->ctrl of the two motors and updates grip
  // detection. Uses d->qfrc_bias as the last mj_step / mj_forward left it.
  void Step(const mjModel* m, mjData* d);

  // Measured opening between the pad faces (m) and its rate (m/s), from the hinge angles.
  double Opening(const mjData* d) const;
  double OpeningRate(const mjData* d) const;

  // Stalled short of the target while pressing with the commanded force, for stall_time. Stays
  // set while the fingers are held off the target; cleared when they reach it (object lost) or
  // on Command().
  bool GripDetected() const { return grip_detected_; }
  // Still moving: neither at the target and at rest, nor gripping.
  bool Busy() const { return busy_; }

  double target_opening() const { return target_opening_; }
  double target_force() const { return target_force_; }
  // Pad force the loop asked for in the last Step (N, positive = opening direction).
  double pad_force() const { return pad_force_; }

  Rg2ControllerConfig config;

 private:
  int qpos_left_ = -1, qpos_right_ = -1;  // finger hinges
  int dof_left_ = -1, dof_right_ = -1;
  int dof_left_pad_ = -1, dof_right_pad_ = -1;
  int act_left_ = -1, act_right_ = -1;
  double target_opening_ = kRg2MaxOpening;
  double target_force_ = kRg2MinForce;
  double integral_ = 0;
  double pad_force_ = 0;
  double stall_timer_ = 0;
  bool grip_detected_ = false;
  bool busy_ = true;
};

}  // namespace pb
