#include "pipeline/robot/camera_model.h"

#include <cmath>

#include "pipeline/core/check.h"

namespace pb {

const std::vector<CameraModel>& CameraModels() {
  static const std::vector<CameraModel> models = [] {
    std::vector<CameraModel> m;
    CameraModel kinect;
    kinect.name = "kinect_v1";
    kinect.width = 640, kinect.height = 480;
    kinect.fy = 525.0;  // the common Kinect v1 calibration (FACTS.md)
    kinect.noise = "kinect_v1";
    kinect.min_range = 0.5, kinect.max_range = 4.0;
    // The sensor bar, about 11 x 2.5 x 1.5 in (279 x 64 x 38 mm, wide x deep x tall), mounted
    // without its motorised stand; the registered depth's optical centre near the bar's middle.
    kinect.housing.size = {0.279, 0.038, 0.064};
    kinect.housing.centre = {0.0, 0.0, -0.034};
    kinect.housing.mass = 0.5;
    kinect.source = "Microsoft Kinect for Xbox 360 sensor bar; range and calibration FACTS.md";
    m.push_back(kinect);
    CameraModel d435;
    d435.name = "realsense_d435";
    // Depth at 848 x 480, the resolution Intel recommends for the D435's best depth, with the
    // datasheet's 58 deg vertical depth field of view (87 x 58 deg).
    d435.width = 848, d435.height = 480;
    d435.fy = 240.0 / std::tan(29.0 * M_PI / 180.0);
    d435.noise = "realsense_d435";
    d435.min_range = 0.2, d435.max_range = 10.0;
    // 90 x 25 x 25 mm, 72 g; the depth origin is the left imager, 17.5 mm left of the body's
    // centre (the right imager 50 mm to its right).
    d435.housing.size = {0.090, 0.025, 0.025};
    d435.housing.centre = {0.0175, 0.0, -0.0145};
    d435.housing.mass = 0.072;
    d435.source = "Intel RealSense D400 series datasheet (D435)";
    m.push_back(d435);
    return m;
  }();
  return models;
}

std::vector<std::string> CameraModelNames() {
  std::vector<std::string> names;
  for (const auto& m : CameraModels()) names.push_back(m.name);
  return names;
}

const CameraModel& FindCameraModel(const std::string& name) {
  for (const auto& m : CameraModels())
    if (m.name == name) return m;
  std::string list;
  for (const auto& n : CameraModelNames()) list += (list.empty() ? "" : ", ") + n;
  throw InputError("unknown camera model '" + name + "' (valid: " + list + ")");
}

}  // namespace pb
