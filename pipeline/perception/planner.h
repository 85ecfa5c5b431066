// Grasp planners: from an RGB-D frame and the name of the target to ranked GraspHandles.
// Perception planners see only the frame; the simulator's `oracle` sees the truth.
#pragma once

#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/robot/grasp_handle.h"
#include "pipeline/core/rgbd_frame.h"
#include "pipeline/robot/rg2_geometry.h"

namespace pb {

struct PlanResult {
  std::vector<GraspHandle> handles;  // best first
  bool target_detected = true;       // false: the target was not found in the frame at all
  std::string reason;                // why there are no handles (empty when there are)
  // What perception made of the target (kUnknown when a planner does not classify shapes).
  Shape detected_shape = Shape::kUnknown;
  // Wall time of each stage in seconds, in the order they ran (e.g. "detector", "segments",
  // "gmm", "shape", "handles"); empty for planners without stages.
  std::vector<std::pair<std::string, double>> stage_seconds;
};

class GraspPlanner {
 public:
  virtual ~GraspPlanner() = default;
  virtual std::string name() const = 0;
  virtual PlanResult Plan(const RgbdFrame& frame, const std::string& target,
                          const GripperSpec& gripper, std::mt19937_64& rng) = 0;
};

}  // namespace pb
