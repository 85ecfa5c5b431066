// The scene map of the pick cycle (pipeline/pick/scene_obstacles.h): the occupancy map of a
// depth frame holds what the camera saw in the bin and nothing of the bin's boards; parts are
// checked against it and against known shapes with FCL; a target exclusion frees the target's
// voxels only while it lives.
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/core/check.h"
#include "pipeline/pick/scene_obstacles.h"

namespace pb {
namespace {

constexpr double kCamHeight = 0.6;  // m above the bin floor
constexpr double kTop = 0.1;        // m, the top of the object under the camera

// A cell whose bin frame N sits 1 m in front of the base (interior 0.4 x 0.4 x 0.3 m) and a
// camera 0.6 m above the bin floor looking straight down at a 10 x 10 cm block 10 cm high.
struct Fixture {
  PickCell cell;
  RgbdFrame frame;
  Fixture() {
    cell.X_BN.translation() = Eigen::Vector3d(1.0, 0, 0);
    cell.bin_interior = Eigen::Vector3d(0.4, 0.4, 0.3);
    CameraIntrinsics& k = frame.intrinsics;
    frame.camera_name = "test";
    Eigen::Matrix3d R;
    R.col(0) = Eigen::Vector3d::UnitX();
    R.col(1) = -Eigen::Vector3d::UnitY();
    R.col(2) = -Eigen::Vector3d::UnitZ();
    frame.X_BC.linear() = R;
    frame.X_BC.translation() = Eigen::Vector3d(1.0, 0, kCamHeight);
    frame.depth = cv::Mat(k.height, k.width, CV_32FC1);
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u) {
        const double z = kCamHeight - kTop;
        const Eigen::Vector3d p = k.Backproject(u, v, z);
        frame.depth.at<float>(v, u) = std::abs(p.x()) < 0.05 && std::abs(p.y()) < 0.05 ? z : kCamHeight;
      }
  }
};

PlacedPart Cube(const Eigen::Vector3d& centre_B, double half) {
  PlacedPart p;
  p.name = "cube";
  p.geometry.shape = CollisionShape::kBox;
  p.geometry.X_AP.translation() = centre_B;
  p.geometry.half_extents = Eigen::Vector3d::Constant(half);
  return p;
}

TEST(SceneObstacles, TheMapHoldsWhatTheCameraSawAndNotTheBoards) {
  const Fixture f;
  const SceneObstacles s = SceneObstacles::FromFrame(f.frame, f.cell);
  ASSERT_GT(s.occupied_voxels(), 100);
  for (const Eigen::Vector3d& c : s.OccupiedCentres()) {
    EXPECT_NEAR(c.z(), kTop, s.resolution());           // the block's top, never the floor
    EXPECT_LT(std::abs(c.x() - 1.0), 0.05 + s.resolution());
    EXPECT_LT(std::abs(c.y()), 0.05 + s.resolution());
  }
}

TEST(SceneObstacles, PartsAreCheckedAgainstTheMapWithAMargin) {
  const Fixture f;
  const SceneObstacles s = SceneObstacles::FromFrame(f.frame, f.cell);
  const SceneHit on = s.Check({Cube({1.0, 0, kTop}, 0.01)}, 0.0);
  EXPECT_TRUE(on.collides);
  EXPECT_EQ(on.part, "cube");
  EXPECT_EQ(on.obstacle, "observed scene");
  // 5 cm above the top: clear, also with a 1 cm margin, but not with a 5 cm one.
  const PlacedPart above = Cube({1.0, 0, kTop + 0.06}, 0.01);
  EXPECT_FALSE(s.Check({above}, 0.0).collides);
  EXPECT_FALSE(s.Check({above}, 0.01).collides);
  EXPECT_TRUE(s.Check({above}, 0.05).collides);
  const double d = s.Clearance({above}, 0.2);
  // The map rounds a surface out to its voxel's face: up to one voxel nearer, never farther.
  EXPECT_GE(d, 0.05 - s.resolution() - 1e-9);
  EXPECT_LE(d, 0.05 + 1e-9);
  EXPECT_DOUBLE_EQ(s.Clearance({above}, 0.01), 0.01);  // capped
  EXPECT_DOUBLE_EQ(s.Clearance({Cube({1.0, 0, kTop}, 0.01)}, 0.2), 0.0);
}

TEST(SceneObstacles, ATargetExclusionFreesTheTargetOnlyWhileItLives) {
  Fixture f;
  SceneObstacles s = SceneObstacles::FromFrame(f.frame, f.cell);
  const PlacedPart in_block = Cube({1.0, 0, kTop}, 0.01);
  OrientedBox region;
  region.X_BO.translation() = Eigen::Vector3d(1.0, 0, kTop);
  region.half = Eigen::Vector3d(0.07, 0.07, 0.03);
  {
    const SceneObstacles::TargetExclusion ex(s, {region}, "block", false);
    EXPECT_GT(ex.excluded_voxels(), 100);
    EXPECT_FALSE(s.Check({in_block}, 0.0).collides);
    // Scopes must not overlap.
    EXPECT_ANY_THROW(SceneObstacles::TargetExclusion(s, {region}, "block", false));
  }
  EXPECT_TRUE(s.Check({in_block}, 0.0).collides);
}

TEST(SceneObstacles, KnownShapesAreObstaclesUnlessSkipped) {
  Fixture f;
  SceneObstacles s = SceneObstacles::FromFrame(f.frame, f.cell);
  TrueObject ball;
  ball.name = "ball";
  ball.shape = Shape::kSphere;
  ball.radius = 0.03;
  ball.size = Eigen::Vector3d::Constant(0.06);
  ball.X_BO.translation() = Eigen::Vector3d(1.0, 0.15, 0.03);
  s.SetKnownObjects({ball});
  const PlacedPart near_ball = Cube({1.0, 0.15, 0.085}, 0.015);  // 1 cm above the ball's top
  const SceneHit h = s.Check({near_ball}, 0.015);
  EXPECT_TRUE(h.collides);
  EXPECT_EQ(h.obstacle, "ball");
  EXPECT_FALSE(s.Check({near_ball}, 0.005).collides);
  EXPECT_FALSE(s.Check({near_ball}, 0.015, {"ball"}).collides);
  {
    const SceneObstacles::TargetExclusion ex(s, {}, "ball", true);
    EXPECT_FALSE(s.Check({near_ball}, 0.015).collides);
  }
  EXPECT_TRUE(s.Check({near_ball}, 0.015).collides);
}

TEST(SceneObstacles, AMalformedDepthImageIsBadInput) {
  Fixture f;
  f.frame.depth = cv::Mat(10, 10, CV_16UC1);
  EXPECT_THROW(SceneObstacles::FromFrame(f.frame, f.cell), InputError);
}

}  // namespace
}  // namespace pb
