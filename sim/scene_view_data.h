// The data of a 3D view (`pickbench view`, the per-trial views of report.html): every visual
// geom of the MuJoCo scene (rack, robot, gripper, objects; primitives by size, meshes by their
// triangles), the poses of the moving bodies over time, the captured point cloud and the planned
// handles, all in the world frame, as one JSON document ("pickbench-view", version 1) that
// pipeline/results/scene_view.h turns into a self-contained page.
#pragma once

#include <nlohmann/json.hpp>
#include <map>
#include <string>
#include <vector>

#include "pipeline/core/rgbd_frame.h"
#include "pipeline/robot/grasp_handle.h"
#include "sim/sim_state.h"

namespace pb {

// Records a scene's geometry once and the moving bodies' poses at up to `rate_hz`.
class ViewRecorder {
 public:
  explicit ViewRecorder(const SimState& state, double rate_hz = 20.0);
  // Samples the state if 1 / rate_hz of simulated time passed since the last sample (or `force`).
  void Sample(const SimState& state, bool force = false);
  // The captured frame as a point cloud (every `stride`-th pixel in both directions).
  void SetCloud(const RgbdFrame& frame, int stride = 4);
  // Planned handles (base frame), best first; `chosen` the executed one's index or -1.
  void SetHandles(const std::vector<GraspHandle>& handles, int chosen, int max_handles = 12);
  void SetInfo(const std::string& title, const std::string& target, const std::string& outcome);
  nlohmann::json ToJson() const;
  int samples() const { return static_cast<int>(frames_.size()); }

 private:
  Eigen::Isometry3d X_WB_;
  nlohmann::json geometry_, cloud_, handles_ = nlohmann::json::array(), info_ = nlohmann::json::object();
  std::vector<int> moving_;  // bodies whose pose is sampled
  std::vector<nlohmann::json> frames_;
  double period_ = 0.05, last_ = -1e9;
  std::map<std::string, int> object_body_;
};

}  // namespace pb
