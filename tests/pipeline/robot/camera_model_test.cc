// Camera presets: a cell selects a model and gets its image size, focal length, range, noise
// profile and housing; keys given beside the model override it; the collision model carries
// the housing the preset (or the cell) gives.
#include <gtest/gtest.h>

#include "pipeline/core/check.h"
#include "pipeline/robot/camera_model.h"
#include "pipeline/robot/cell.h"

namespace pb {
namespace {

CameraConfig Read(const std::string& text, CameraConfig c = {}) {
  ConfigReader("cell.yaml").Read(ParseYamlText(text, "cell.yaml"), "camera", c);
  return c;
}

TEST(CameraModel, APresetBringsItsFiguresAndKeysBesideItWin) {
  const CameraConfig d = Read("model: realsense_d435\n");
  EXPECT_EQ(d.width, 848);
  EXPECT_EQ(d.height, 480);
  EXPECT_NEAR(d.fy, 433.0, 0.1);  // 58 deg vertical field of view
  EXPECT_EQ(d.noise, "realsense_d435");
  EXPECT_DOUBLE_EQ(d.min_range, 0.2);
  EXPECT_NEAR(d.housing.size.x(), 0.090, 1e-12);
  EXPECT_NEAR(d.housing.mass, 0.072, 1e-12);
  const CameraConfig o = Read("model: realsense_d435\nfy: 600\nhousing: {size: [0.1, 0.03, 0.03]}\n");
  EXPECT_DOUBLE_EQ(o.fy, 600);
  EXPECT_DOUBLE_EQ(o.housing.size.x(), 0.1);
  EXPECT_EQ(o.width, 848);
  // The defaults are the Kinect v1 preset: a 28 cm bar.
  const CameraConfig k;
  const CameraModel& kinect = FindCameraModel("kinect_v1");
  EXPECT_EQ(k.width, kinect.width);
  EXPECT_DOUBLE_EQ(k.fy, kinect.fy);
  EXPECT_EQ(k.housing.size, kinect.housing.size);
  EXPECT_NEAR(k.housing.size.x(), 0.279, 1e-12);
  // Overriding one key of a cell's camera keeps its model's other figures.
  const CameraConfig later = Read("fy: 450\n", d);
  EXPECT_EQ(later.width, 848);
  EXPECT_DOUBLE_EQ(later.fy, 450);
}

TEST(CameraModel, BadModelsAndRangesAreNamed) {
  try {
    Read("model: kinect_v2\n");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "cell.yaml:1: camera.model: unknown value 'kinect_v2' (valid: kinect_v1, realsense_d435)");
  }
  EXPECT_THROW(Read("min_range: 5\nmax_range: 4\n"), InputError);
  EXPECT_THROW(Read("housing: {size: [0, 0.1, 0.1]}\n"), InputError);
}

TEST(CameraModel, TheCollisionModelCarriesTheHousing) {
  for (const char* model : {"kinect_v1", "realsense_d435"}) {
    const CameraModel& m = FindCameraModel(model);
    const RobotCollisionModel robot =
        RobotCollisionModel::Ur10Rg2(Eigen::Isometry3d::Identity(), m.housing.size / 2, m.housing.centre);
    const int i = robot.PartIndex("wrist_camera_housing");
    ASSERT_GE(i, 0);
    EXPECT_LT((robot.parts[i].geometry.half_extents - m.housing.size / 2).norm(), 1e-12) << model;
    EXPECT_LT((robot.parts[i].geometry.X_AP.translation() - m.housing.centre).norm(), 1e-12) << model;
  }
}

}  // namespace
}  // namespace pb
