#include "pipeline/pick/pick_cycle.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/perception/planner_error.h"
#include "pipeline/pick/handle_feasibility.h"
#include "pipeline/pick/scene_obstacles.h"

namespace pb {

namespace {

// The outcome of a motion that did not finish: a stop by contact is a collision, any other stop
// (protective or emergency stop, Stop(), a safety limit) is `stopped`.
std::string FailureOf(const MotionResult& m) {
  switch (m.status) {
    case MotionStatus::kOk: return "";
    case MotionStatus::kTimeout: return "timeout";
    case MotionStatus::kStopped: return m.cause == StopCause::kContact ? "collision" : "stopped";
    case MotionStatus::kFault: return "fault";
  }
  return "fault";
}

}  // namespace

PickCycleResult RunPickCycle(Arm& arm, Gripper& gripper, Camera& camera, GraspPlanner& planner,
                             const std::string& target, const PickCell& cell,
                             const PickConfig& cfg, std::mt19937_64& rng) {
  PickCycleResult res;
  const double t_start = arm.Now();
  // Every early ending leaves the arm and the gripper stopped, whatever stopped the cycle (a
  // gripper at rest keeps its grip: stopping it would not change anything).
  auto fail = [&](const std::string& failure, const std::string& message) {
    arm.Stop();
    if (gripper.Busy()) gripper.Stop();
    res.failure = failure;
    res.message = message;
    res.execution_s = arm.Now() - t_start;
    return res;
  };
  auto motion_fail = [&](const MotionResult& m, const std::string& what) {
    res.stop_cause = m.cause;
    return fail(FailureOf(m), what + ": " + m.message);
  };
  const TrajectoryLimits jl = JointLimitsFor(cfg);

  // Observe: the arm to the camera's observe configuration, gripper open.
  res.stage = "observe";
  if (MotionResult m = gripper.Move(cell.gripper.max_opening, cfg.grip_force, cfg.gripper_timeout); !m.ok())
    return motion_fail(m, "opening the gripper");
  {
    const JointTrajectory to_observe = PlanJointMove(arm.JointPositions(), cell.observe_q, jl);
    if (MotionResult m = arm.Execute(to_observe, cfg.move_timeout); !m.ok())
      return motion_fail(m, "moving to observe");
  }

  res.stage = "capture";
  double w0 = WallSeconds();
  try {
    res.frame = camera.Capture(cfg.capture_timeout);
  } catch (const TimeoutError& e) {
    return fail("timeout", std::string("capture: ") + e.what());
  } catch (const DeviceError& e) {
    return fail("fault", std::string("capture: ") + e.what());
  }
  res.capture_wall_s = WallSeconds() - w0;

  res.stage = "plan";
  w0 = WallSeconds();
  try {
    res.plan = planner.Plan(res.frame, target, cell.gripper, rng);
  } catch (const PlannerError& e) {
    res.perception_wall_s = WallSeconds() - w0;
    return fail("planner_error", e.what());
  }
  res.perception_wall_s = WallSeconds() - w0;
  if (!res.plan.target_detected) return fail("no_detection", res.plan.reason);
  if (res.plan.handles.empty())
    return fail(res.plan.failure_class.empty() ? "no_grasp" : res.plan.failure_class, res.plan.reason);

  res.stage = "select";
  w0 = WallSeconds();
  HandlePlan chosen;
  const Ur10Joints q_now = arm.JointPositions();
  // The scene as the camera saw it, and what the planner knows of it.
  SceneObstacles obstacles;
  PlanScene scene;
  scene.target = target;
  if (cfg.scene_check) {
    SceneMapConfig map;
    map.resolution = cfg.map_resolution;
    obstacles = SceneObstacles::FromFrame(res.frame, cell, map);
    obstacles.SetKnownObjects(res.plan.known_objects);
    scene.obstacles = &obstacles;
  }
  for (const TrueObject& o : res.plan.known_objects)
    if (o.name == target) scene.target_model = o;
  res.map_voxels = obstacles.occupied_voxels();
  const int n = std::min<int>(cfg.max_handles, static_cast<int>(res.plan.handles.size()));
  const std::vector<GraspHandle> considered(res.plan.handles.begin(), res.plan.handles.begin() + n);
  // Screen every handle cheaply, then plan the best ranked ones in full.
  const std::vector<HandleScreen> screens = ScreenHandles(considered, q_now, cell, cfg, scene);
  std::vector<int> order;
  for (int i = 0; i < n; ++i) {
    if (screens[i].reason.empty()) order.push_back(i);
    else res.rejections.push_back("handle " + std::to_string(i) + ": " + screens[i].reason);
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return screens[a].rank > screens[b].rank; });
  int planned = 0;
  for (int i : order) {
    if (planned++ >= cfg.max_plans) {
      res.rejections.push_back("handle " + std::to_string(i) + ": not planned (pick.max_plans = " +
                               std::to_string(cfg.max_plans) + " tried)");
      continue;
    }
    HandlePlan hp = PlanHandle(res.plan.handles[i], q_now, cell, cfg, scene);
    if (hp.reason.empty()) {
      chosen = std::move(hp);
      res.chosen = res.plan.handles[i];
      res.chosen_index = i;
      break;
    }
    res.rejections.push_back("handle " + std::to_string(i) + ": " + hp.reason);
  }
  res.selection_wall_s = WallSeconds() - w0;
  if (!res.chosen) {
    return fail("unreachable", std::to_string(n) + " handle(s) infeasible; first: " +
                                   (res.rejections.empty() ? "" : res.rejections.front()));
  }
  res.lift_height = chosen.lift_height;

  res.stage = "pregrasp";
  if (MotionResult m = gripper.Move(chosen.opening, cfg.grip_force, cfg.gripper_timeout); !m.ok())
    return motion_fail(m, "opening for the approach");
  if (MotionResult m = arm.Execute(chosen.to_pregrasp, cfg.move_timeout); !m.ok())
    return motion_fail(m, "to pre-grasp");
  res.stage = "approach";
  if (MotionResult m = arm.Execute(chosen.approach, cfg.move_timeout); !m.ok())
    return motion_fail(m, "approach");
  res.stage = "close";
  // Command a width below the object so the fingers stop on it with the grip force. A close
  // that ends on an object is ok; a timeout or a gripper fault ends the cycle.
  if (MotionResult m = gripper.Move(0.0, cfg.grip_force, cfg.gripper_timeout); !m.ok())
    return motion_fail(m, "closing");
  res.grip_after_close = gripper.GripDetected();
  if (!res.grip_after_close)
    return fail("missed", "the fingers closed to " + std::to_string(gripper.Width() * 1000) +
                              " mm without gripping");
  res.stage = "lift";
  if (MotionResult m = arm.Execute(chosen.lift, cfg.move_timeout); !m.ok())
    return motion_fail(m, "lift");
  res.stage = "retreat";
  if (MotionResult m = arm.Execute(chosen.retreat, cfg.move_timeout); !m.ok())
    return motion_fail(m, "retreat");
  res.stage = "hold";
  if (MotionResult m = arm.Hold(cfg.hold_time); !m.ok())
    return motion_fail(m, "hold");
  res.grip_after_hold = gripper.GripDetected();
  res.width_after_hold = gripper.Width();
  res.stage = "done";
  res.execution_s = arm.Now() - t_start;
  return res;
}

}  // namespace pb
