// Grasp planners: from an RGB-D frame and the name of the target to ranked GraspHandles.
// Perception planners see only the frame; the simulator's `oracle` sees the truth.
#pragma once

#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/core/rgbd_frame.h"
#include "pipeline/core/truth.h"
#include "pipeline/robot/grasp_handle.h"
#include "pipeline/robot/rg2_geometry.h"

namespace pb {

struct PlanResult {
  std::vector<GraspHandle> handles;  // best first
  bool target_detected = true;       // false: the target was not found in the frame at all
  std::string reason;                // why there are no handles (empty when there are)
  // Where there are no handles because of the target itself rather than the planner: the
  // outcome that says so, "too_small" (too small or too low for the gripper to take) or
  // "too_large" (wider than the gripper opens in every direction); "" otherwise.
  std::string failure_class;
  // What perception made of the target (kUnknown when a planner does not classify shapes).
  Shape detected_shape = Shape::kUnknown;
  // Wall time of each stage in seconds, in the order they ran (e.g. "detector", "segments",
  // "gmm", "shape", "handles"); empty for planners without stages.
  std::vector<std::pair<std::string, double>> stage_seconds;
  // Objects whose shapes the planner knows, in B: the oracle knows every object (the truth),
  // a perception planner at most the primitive it fitted to the target (named as the target).
  // The pick cycle checks every motion against them as well as against the frame's map, and
  // holds the target's shape once it is gripped.
  std::vector<TrueObject> known_objects;
};

class GraspPlanner {
 public:
  virtual ~GraspPlanner() = default;
  virtual std::string name() const = 0;
  virtual PlanResult Plan(const RgbdFrame& frame, const std::string& target,
                          const GripperSpec& gripper, std::mt19937_64& rng) = 0;
};

}  // namespace pb
