// Safety envelope of the validation's motions: every planned motion of the reachability map
// (staging move, entry and approach, lift, retreat) against the cell's joint limits, the
// flange workspace box and the joint speed limits, with the smallest clearance of the robot
// (arm, RG2, camera housing) to the rack along each kind of motion and the highest joint
// speeds. The torques need the arm's dynamics (the simulator adds them, sim/validation_sim.h).
// Units: m, rad, s, N m; frames: B robot base.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "pipeline/pick/handle_feasibility.h"
#include "pipeline/robot/cell.h"

namespace pb {

// One planned pick: its motions and the closed width the lift and retreat are checked with.
struct PlannedPick {
  const HandlePlan* plan = nullptr;
  double closed_width = 0;  // m
};

struct MotionEnvelope {
  std::string motion;        // to_pregrasp | approach | lift | retreat
  int count = 0;             // motions of this kind measured
  double min_clearance = std::numeric_limits<double>::infinity();  // m, robot to the cell
  std::string closest;       // "robot part vs obstacle" at the smallest clearance
  Ur10Joints max_speed = Ur10Joints::Zero();  // rad/s, |qd| per joint
  double max_flange_speed = 0;                // m/s
};

struct SafetyEnvelope {
  std::vector<MotionEnvelope> motions;  // one per kind, in the pick's order
  int picks = 0;
  Ur10Joints q_min = Ur10Joints::Constant(std::numeric_limits<double>::infinity());
  Ur10Joints q_max = Ur10Joints::Constant(-std::numeric_limits<double>::infinity());
  Eigen::Vector3d flange_min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d flange_max = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  Ur10Joints max_speed = Ur10Joints::Zero();  // rad/s over every motion
  Ur10Joints speed_limit = Ur10Joints::Zero(); // rad/s: the UR10's, times pick.joint_speed_scale
  double min_clearance = std::numeric_limits<double>::infinity();
  std::string closest;
  double required_clearance = 0;  // m, the pick's collision margin
  std::vector<std::string> violations;  // each limit crossed, with where
};

// Measures the motions of `picks` sampled every `dt` seconds (their end points included).
SafetyEnvelope MeasureSafetyEnvelope(const std::vector<PlannedPick>& picks, const PickCell& cell,
                                     const PickConfig& pick, double dt);

}  // namespace pb
