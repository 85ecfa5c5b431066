// Handle feasibility: turns one grasp handle into the motions of a pick (joint move to a staging
// pose, Cartesian entry into the bin, approach, close, lift, retreat out of the bin, rise) and
// decides whether they can be executed: UR10 IK with the cell's DH, continuous lines, joint
// limits, clearance of the arm, RG2 and camera housing (and, once it is held, the target) to
// the rack, and to the scene the camera observed and the objects the planner knows
// (pipeline/pick/scene_obstacles.h). Nothing moves here, so the same check runs before the real
// arm moves.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/truth.h"
#include "pipeline/pick/pick_config.h"
#include "pipeline/pick/scene_obstacles.h"
#include "pipeline/robot/cell.h"
#include "pipeline/robot/grasp_handle.h"
#include "pipeline/robot/trajectory.h"

namespace pb {

// One handle's planned motions (valid when `reason` is empty).
struct HandlePlan {
  std::string reason;  // why the handle is infeasible
  JointTrajectory to_pregrasp, approach, lift, retreat;
  double opening = 0;      // m, the approach opening
  double lift_height = 0;  // m, the target's planned rise at the end of the retreat
  double bin_lift = 0;     // m, of it straight up inside the bin before the retreat
  std::string entry;       // how the hand enters the bin: "level" or "along the approach"
};

// What the checks know of the scene besides the cell.
struct PlanScene {
  SceneObstacles* obstacles = nullptr;  // nullptr: the cell only
  std::string target;                   // the target's name among the known objects
  // The target's shape where the planner knows it (the truth; a fitted primitive): the held
  // object during the lift and retreat, and the voxels inside it are the target's.
  std::optional<TrueObject> target_model;
};

// Plans one handle from configuration q_now; never moves anything.
HandlePlan PlanHandle(const GraspHandle& handle, const Ur10Joints& q_now, const PickCell& cell,
                      const PickConfig& config, const PlanScene& scene = {});

// The cheap part of PlanHandle for every handle, before any is planned in full: the grasp
// and pre-grasp poses have an IK solution clear of the cell and the scene. `rank` is higher
// for handles worth planning first: early in the planner's order, far from the scene and the
// cell at the grasp.
struct HandleScreen {
  std::string reason;  // empty when the handle passed
  double scene_clearance = 0;  // m, gripper and camera to the scene at the grasp (capped)
  double cell_clearance = 0;   // m, the robot to the cell at the grasp and pre-grasp (capped)
  double rank = 0;
};
std::vector<HandleScreen> ScreenHandles(const std::vector<GraspHandle>& handles, const Ur10Joints& q_now,
                                        const PickCell& cell, const PickConfig& config,
                                        const PlanScene& scene = {});

// The volume between the pads of a handle, grown by margin on the sides and generously along
// the approach: what the fingers close on, the target's own.
OrientedBox TargetRegion(const GraspHandle& handle, const GripperSpec& gripper, double margin);

// The joint-space limits of the pick's motions (the UR10's, scaled by joint_speed_scale).
TrajectoryLimits JointLimitsFor(const PickConfig& config);

}  // namespace pb
