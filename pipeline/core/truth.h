// Ground truth, where a backend knows it: the simulator knows every object's pose and shape,
// the real cell does not. Planners and scorers that need it (the oracle, the truth_box detector,
// the physical scorer) ask for it and say clearly when it is missing; everything else does
// without.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/shape.h"

namespace pb {

struct TrueObject {
  std::string name;
  Shape shape = Shape::kUnknown;
  // Full extents in the object's frame: box x, y, z; cylinder (2r, 2r, h); sphere 2r; mesh its
  // axis-aligned box. m.
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  double radius = 0;  // m, cylinder and sphere
  double height = 0;  // m, cylinder
  double mass = 0;    // kg
  Eigen::Isometry3d X_BO = Eigen::Isometry3d::Identity();  // pose in the robot base frame B
  int instance_id = 0;  // the value of its pixels in RgbdFrame::instance_mask (0: none)
  bool in_bin = true;   // false once removed (declutter) or out of the bin
  // Points on its surface in the object frame (box corners, rims, mesh vertices).
  std::shared_ptr<const std::vector<Eigen::Vector3d>> surface_points;
};

class Truth {
 public:
  virtual ~Truth() = default;
  // Every object of the scene as it is now.
  virtual std::vector<TrueObject> Objects() const = 0;
  // The object named `name`, or nullptr.
  std::optional<TrueObject> Find(const std::string& name) const {
    for (auto& o : Objects())
      if (o.name == name) return o;
    return std::nullopt;
  }
};

}  // namespace pb
