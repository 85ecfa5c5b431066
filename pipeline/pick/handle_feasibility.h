// Handle feasibility: turns one grasp handle into the motions of a pick (joint move to a staging
// pose, Cartesian entry into the bin, approach, lift, retreat) and decides whether they can be
// executed, from the known cell only (UR10 IK with the cell's DH, continuous lines, joint
// limits, clearance of the arm, RG2 and camera housing to the rack). Nothing moves here, so the
// same check runs before the real arm moves.
#pragma once

#include <string>

#include "pipeline/pick/pick_config.h"
#include "pipeline/robot/cell.h"
#include "pipeline/robot/grasp_handle.h"
#include "pipeline/robot/trajectory.h"

namespace pb {

// One handle's planned motions (valid when `reason` is empty).
struct HandlePlan {
  std::string reason;  // why the handle is infeasible
  JointTrajectory to_pregrasp, approach, lift, retreat;
  double opening = 0;      // m, the approach opening
  double lift_height = 0;  // m, the lift that fits
};

// Plans one handle from configuration q_now; never moves anything.
HandlePlan PlanHandle(const GraspHandle& handle, const Ur10Joints& q_now, const PickCell& cell,
                      const PickConfig& config);

// The joint-space limits of the pick's motions (the UR10's, scaled by joint_speed_scale).
TrajectoryLimits JointLimitsFor(const PickConfig& config);

}  // namespace pb
