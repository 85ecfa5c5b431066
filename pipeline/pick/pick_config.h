// The parameters of the pick cycle and of scoring a pick, as config structs (read from the
// `pick:` and `scoring:` sections of cell and scenario files). Units: m, s, N.
#pragma once

#include "pipeline/core/config.h"
#include "pipeline/robot/rg2_geometry.h"

namespace pb {

struct PickConfig {
  double pregrasp_offset = 0.06;   // m, back from the grasp along the approach axis
  double staging_distance = 0.15;  // m, the joint move ends this far out of the bin from the pre-grasp
  double entry_height = 0.07;      // m, lowest TCP height above the bin floor when entering the bin
  double entry_clearance = 0.03;   // m, pre-grasp TCP in front of the bin opening when the approach enters it
  double open_clearance = 0.025;   // m, opening beyond the handle width for the approach
  double grip_force = 20.0;        // N per pad (RG2: 3-40)
  double lift_height = 0.08;       // m, straight up (the bin above limits it, see min_lift)
  double min_lift = 0.055;         // m, lower lifts are tried down to this before giving up
  double retreat_distance = 0.35;  // m, out of the bin towards the robot (-x of the bin)
  // s, held still after the retreat. A lost grasp shows within a fraction of a second (the
  // object falls, or pivots out); the creep of a marginal grasp is under 1 mm/s, far too slow
  // to use up the lift's margin over scoring.min_lift in any hold. Marginal grasps (3 N on
  // 0.5-0.7 kg boxes) were scored the same after 0.5, 1 and 2 s holds.
  double hold_time = 1.0;
  // Fraction of the UR10's joint speeds (accelerations: its square); the Cartesian speeds and
  // accelerations below are scaled by it too. Full speed: the arm's servo tracks it (0.08 mrad
  // error at 0.9 rad/s) and an empty arm's speed does not change the grasp.
  double joint_speed_scale = 1.0;
  double approach_speed = 0.10;    // m/s, Cartesian approach into the bin
  // m/s, entry into the bin, lift and retreat (the Cartesian acceleration is 1 m/s^2). 0.25
  // (UR's default tool speed) would save another 3.7 s per pick, but changes how the
  // gripper's entry disturbs neighbouring objects (a seeded declutter round then misses a
  // ball it otherwise picks), so it stays at what the grasp tests measured.
  double lift_speed = 0.10;
  double collision_margin = 0.002; // m, clearance to the cell required along every motion
  // s, between collision checks along a trajectory: at full joint speed the flange moves at
  // most ~2.7 mm between checks (joint moves), 1 mm on the lines, so the margin covers the
  // half-spacing a check could miss.
  double check_dt = 0.01;
  int max_branches = 8;            // IK branches of the staging pose tried per handle, nearest first
  int max_handles = 150;           // handles considered, in the planner's order
  double move_timeout = 30.0;      // s, per arm motion
  double gripper_timeout = 4.0;    // s, per gripper motion
  double capture_timeout = 5.0;    // s

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("pregrasp_offset", pregrasp_offset, Between(0.0, 0.5));
    v("staging_distance", staging_distance, Between(0.0, 1.0));
    v("entry_height", entry_height, Between(0.0, 1.0));
    v("entry_clearance", entry_clearance, Between(0.0, 0.5));
    v("open_clearance", open_clearance, Between(0.0, 0.11));
    v("grip_force", grip_force, Between(kRg2MinForce, kRg2MaxForce));
    v("lift_height", lift_height, Between(0.0, 1.0));
    v("min_lift", min_lift, Between(0.0, 1.0));
    v("retreat_distance", retreat_distance, Between(0.0, 1.5));
    v("hold_time", hold_time, Between(0.0, 60.0));
    v("joint_speed_scale", joint_speed_scale, Between(0.01, 1.0));
    v("approach_speed", approach_speed, Between(0.001, 1.0));
    v("lift_speed", lift_speed, Between(0.001, 1.0));
    v("collision_margin", collision_margin, Between(0.0, 0.1));
    v("check_dt", check_dt, Between(0.001, 0.1));
    v("max_branches", max_branches, Between(1, 8));
    v("max_handles", max_handles, Between(1, 10000));
    v("move_timeout", move_timeout, AboveUpTo(0.0, 600.0));
    v("gripper_timeout", gripper_timeout, AboveUpTo(0.0, 60.0));
    v("capture_timeout", capture_timeout, AboveUpTo(0.0, 60.0));
  }
  void Validate(const ConfigCheck& c) const {
    c.Require(min_lift <= lift_height, "min_lift", "must not exceed lift_height");
  }
};

// How a pick is scored.
struct ScoreConfig {
  double min_lift = 0.05;      // m, the target must rise at least this above its settled height
  double push_limit = 0.05;    // m, a non-target moved more than this before the close: collision

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("min_lift", min_lift, Between(0.0, 1.0));
    v("push_limit", push_limit, Between(0.0, 1.0));
  }
};

}  // namespace pb
