// Ground truth of a rendered scene: each object's name, shape, size, pose in the robot base
// frame, the image box of its whole projected surface and the box of its visible mask.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipeline/core/rgbd_frame.h"
#include "sim/sim_state.h"

namespace pb {

// Pixel box; inclusive pixel indices (u = column, v = row). Empty when u_max < u_min.
struct PixelBox {
  int u_min = 0, v_min = 0, u_max = -1, v_max = -1;
  bool empty() const { return u_max < u_min || v_max < v_min; }
};

struct ObjectTruth {
  std::string name;
  Shape shape = Shape::kBox;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // m (see SceneObject::size)
  Eigen::Isometry3d X_BO = Eigen::Isometry3d::Identity();  // pose in the base frame
  // Pixels whose centres lie inside the projection of the whole object (ignoring
  // occlusion), clipped to the image; from the object's geometry, not from the render.
  PixelBox projected_box;
  PixelBox mask_box;      // extent of the object's pixels in the instance mask
  int visible_pixels = 0;
  bool in_front = true;   // every surface point in front of the camera
};

// Truth of every object of the state, seen by `frame`'s camera.
std::vector<ObjectTruth> ComputeTruth(const SimState& state, const RgbdFrame& frame);

nlohmann::json TruthToJson(const std::vector<ObjectTruth>& truth, const std::string& target,
                           const Scenario& scenario, std::uint64_t seed);

}  // namespace pb
