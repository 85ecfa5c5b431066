// The pick cycle, run only through the Arm, Gripper and Camera interfaces, so the same code
// drives the simulator and the real cell: observe -> capture -> plan -> choose the first
// feasible handle -> pre-grasp -> approach -> close -> lift -> retreat -> hold.
//
// Feasibility is decided before anything moves, from the known cell geometry (rack, robot,
// gripper) only, never from the simulator's object poses: every handle's pre-grasp, approach,
// lift and retreat must have IK solutions, continuous Cartesian lines, joint limits and
// clearance to the cell; the first handle (in the planner's order) that passes is executed.
#pragma once

#include <optional>
#include <random>
#include <string>
#include <vector>

#include "pipeline/core/clock.h"
#include "pipeline/perception/planner.h"
#include "pipeline/pick/handle_feasibility.h"
#include "pipeline/pick/pick_config.h"
#include "pipeline/robot/cell.h"
#include "pipeline/robot/robot.h"

namespace pb {

struct PickCycleResult {
  // "" when the cycle ran to the end; else no_detection, no_grasp, unreachable, collision,
  // missed (closed on nothing), stopped, timeout, fault (see pipeline/core/outcome.h). The
  // backend's scorer has the last word.
  std::string failure;
  StopCause stop_cause = StopCause::kNone;  // why the motion that ended the cycle stopped
  std::string stage;     // observe, capture, plan, select, pregrasp, approach, close, lift, retreat, hold, done
  std::string message;   // detail for people
  RgbdFrame frame;       // the captured frame
  PlanResult plan;
  std::optional<GraspHandle> chosen;
  int chosen_index = -1;
  std::vector<std::string> rejections;  // "handle k: reason" for the infeasible ones
  double lift_height = 0;  // m, the lift that was planned
  bool grip_after_close = false;
  bool grip_after_hold = false;
  double width_after_hold = 0;  // m, the gripper's width at the end of the hold
  // Timings: wall clock for the computations, the backend's clock for the motions.
  double capture_wall_s = 0, perception_wall_s = 0, selection_wall_s = 0;
  double execution_s = 0;
};

// Runs the whole cycle. Every ending is reported in the result with the arm and the gripper
// stopped: a motion that timed out, was stopped or faulted, a capture that timed out
// (TimeoutError) or failed (DeviceError), no detection, no handle, no feasible handle, a missed
// close. Throws only what means the trial cannot be scored at all: an unstable simulation
// (SimUnstableError) and bad input from the planner (InputError, e.g. a target without a model).
PickCycleResult RunPickCycle(Arm& arm, Gripper& gripper, Camera& camera, GraspPlanner& planner,
                             const std::string& target, const PickCell& cell,
                             const PickConfig& config, std::mt19937_64& rng);

}  // namespace pb
