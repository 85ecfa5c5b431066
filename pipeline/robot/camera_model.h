// Camera models: the figures of the depth cameras a cell can carry, as presets that a cell file
// selects with `camera: {model: NAME}` (any key given beside it overrides the preset). Each
// preset gives the depth image's size and focal length, the working range, the depth noise
// profile of sim/depth_noise.h, and the housing that the collision model and the simulated
// scene carry at the camera mount. Sources are in models/README.md ("Camera models").
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "pipeline/core/config.h"

namespace pb {

// The camera's body as a box in the optical frame C (x right, y down, z forward), behind the
// optical centre so that it never occludes the view.
struct CameraHousing {
  Eigen::Vector3d size{0.07, 0.04, 0.06};     // m, full extents along C's x, y, z
  Eigen::Vector3d centre{0.0, 0.0, -0.032};   // m, the box centre in C
  double mass = 0.2;                          // kg

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("size", size, Between(0.001, 1.0));
    v("centre", centre, Between(-1.0, 1.0));
    v("mass", mass, Between(0.0, 5.0));
  }
};

struct CameraModel {
  std::string name;
  int width = 640, height = 480;  // px, the depth image
  double fy = 525.0;              // px, square pixels and a centred principal point
  std::string noise;              // depth noise profile (sim/depth_noise.h)
  double min_range = 0.5;         // m, nearer surfaces give no reading
  double max_range = 4.0;         // m, farther surfaces give no reading
  CameraHousing housing;
  std::string source;             // where the figures come from
};

// The presets: kinect_v1, realsense_d435.
const std::vector<CameraModel>& CameraModels();
std::vector<std::string> CameraModelNames();
// The preset `name`; throws InputError listing the presets for an unknown name.
const CameraModel& FindCameraModel(const std::string& name);

}  // namespace pb
