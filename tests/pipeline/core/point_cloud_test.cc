#include "pipeline/core/point_cloud.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pipeline/core/check.h"

namespace pb {
namespace {

// Depth of the plane n . p_C = d seen by every pixel (NaN where the ray misses it).
cv::Mat PlaneDepth(const CameraIntrinsics& k, const Eigen::Vector3d& n, double d) {
  cv::Mat depth(k.height, k.width, CV_32FC1);
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const double denom = n.dot(k.Backproject(u, v, 1.0));
      const double z = d / denom;
      depth.at<float>(v, u) = z > 0.0 && std::isfinite(z)
                                  ? static_cast<float>(z)
                                  : std::numeric_limits<float>::quiet_NaN();
    }
  }
  return depth;
}

RgbdFrame TiltedPlaneFrame() {
  RgbdFrame frame;
  // Non-default intrinsics, so that swapped fx/fy or cx/cy cannot pass.
  frame.intrinsics = {.width = 160, .height = 120, .fx = 150.0, .fy = 140.0, .cx = 81.5,
                      .cy = 57.25};
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
  frame.depth = PlaneDepth(frame.intrinsics, n, 1.2);
  frame.rgb.create(frame.intrinsics.height, frame.intrinsics.width, CV_8UC3);
  for (int v = 0; v < frame.rgb.rows; ++v) {
    for (int u = 0; u < frame.rgb.cols; ++u) {
      frame.rgb.at<cv::Vec3b>(v, u) = cv::Vec3b(u, v, (u + v) % 256);
    }
  }
  frame.X_BC = Eigen::Translation3d(0.4, -0.1, 1.3) *
               Eigen::AngleAxisd(2.5, Eigen::Vector3d(1.0, 0.5, -0.3).normalized());
  frame.camera_name = "test";
  return frame;
}

TEST(PointCloudTest, CameraCloudReprojectsOntoItsPixels) {
  const RgbdFrame frame = TiltedPlaneFrame();
  const auto cloud = ToOrganizedCloud(frame, CloudFrame::kCamera);
  ASSERT_EQ(cloud->width, 160u);
  ASSERT_EQ(cloud->height, 120u);
  ASSERT_TRUE(cloud->isOrganized());
  EXPECT_FALSE(cloud->is_dense);
  // Points are stored as float: relative error ~1e-7 of |u - cx| <= 80 px is ~1e-5 px, so
  // 1e-6 px cannot be met; 1e-4 px is still far below any indexing or sign mistake.
  constexpr double kTolerancePx = 1e-4;
  int valid = 0;
  double worst_px = 0.0;
  for (int v = 0; v < 120; ++v) {
    for (int u = 0; u < 160; ++u) {
      const pcl::PointXYZRGB& p = cloud->at(u, v);
      ASSERT_TRUE(std::isfinite(p.z)) << u << "," << v;
      ++valid;
      EXPECT_EQ(p.z, frame.depth.at<float>(v, u));
      const Eigen::Vector2d uv = frame.intrinsics.Project(p.getVector3fMap().cast<double>());
      worst_px = std::max(worst_px, (uv - Eigen::Vector2d(u, v)).norm());
      const cv::Vec3b c = frame.rgb.at<cv::Vec3b>(v, u);
      ASSERT_EQ(p.r, c[0]);
      ASSERT_EQ(p.g, c[1]);
      ASSERT_EQ(p.b, c[2]);
    }
  }
  EXPECT_EQ(valid, 160 * 120);
  EXPECT_LT(worst_px, kTolerancePx);
  // The cloud lies on the plane it came from.
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
  for (const auto& p : cloud->points) {
    EXPECT_NEAR(n.dot(p.getVector3fMap().cast<double>()), 1.2, 1e-5);
  }
}

TEST(PointCloudTest, BaseCloudIsCameraCloudMovedByX_BC) {
  const RgbdFrame frame = TiltedPlaneFrame();
  const auto cloud_C = ToOrganizedCloud(frame, CloudFrame::kCamera);
  const auto cloud_B = ToOrganizedCloud(frame, CloudFrame::kBase);
  ASSERT_EQ(cloud_B->width, cloud_C->width);
  ASSERT_EQ(cloud_B->height, cloud_C->height);
  double worst_m = 0.0;
  for (std::size_t i = 0; i < cloud_C->size(); ++i) {
    const Eigen::Vector3d p_BP = frame.X_BC * (*cloud_C)[i].getVector3fMap().cast<double>();
    worst_m = std::max(worst_m, (p_BP - (*cloud_B)[i].getVector3fMap().cast<double>()).norm());
    ASSERT_EQ((*cloud_B)[i].rgba, (*cloud_C)[i].rgba);
  }
  EXPECT_LT(worst_m, 1e-5);
  // Not trivially equal: X_BC really moved the points.
  EXPECT_GT(((*cloud_B)[0].getVector3fMap() - (*cloud_C)[0].getVector3fMap()).norm(), 0.1);
}

TEST(PointCloudTest, MissingDepthGivesNaNPointsInPlace) {
  RgbdFrame frame = TiltedPlaneFrame();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  frame.depth.at<float>(10, 20) = nan;
  frame.depth.at<float>(11, 20) = 0.0f;
  frame.depth.at<float>(12, 20) = -1.0f;
  frame.depth.at<float>(13, 20) = std::numeric_limits<float>::infinity();
  for (CloudFrame which : {CloudFrame::kCamera, CloudFrame::kBase}) {
    const auto cloud = ToOrganizedCloud(frame, which);
    EXPECT_EQ(cloud->width, 160u);
    EXPECT_EQ(cloud->height, 120u);
    EXPECT_FALSE(cloud->is_dense);
    for (int v = 10; v <= 13; ++v) {
      const auto& p = cloud->at(20, v);
      EXPECT_TRUE(std::isnan(p.x) && std::isnan(p.y) && std::isnan(p.z)) << v;
      EXPECT_EQ(p.r, 20);  // colour is kept
    }
    EXPECT_TRUE(std::isfinite(cloud->at(21, 10).z));
    EXPECT_TRUE(std::isfinite(cloud->at(20, 14).z));
  }
}

TEST(PointCloudTest, BadImagesThrowInputError) {
  const RgbdFrame good = TiltedPlaneFrame();
  auto expect_error = [](const RgbdFrame& frame, const std::string& needle) {
    try {
      ToOrganizedCloud(frame, CloudFrame::kCamera);
      ADD_FAILURE() << "no exception, expected one mentioning " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  RgbdFrame f = good;
  good.depth.convertTo(f.depth, CV_64FC1);
  expect_error(f, "depth must be CV_32FC1");
  f = good;
  f.rgb = cv::Mat(good.rgb.size(), CV_8UC4);
  expect_error(f, "rgb must be CV_8UC3");
  f = good;
  f.rgb = cv::Mat();
  expect_error(f, "rgb must be CV_8UC3");
  f = good;
  f.depth = cv::Mat(120, 161, CV_32FC1, cv::Scalar(1.0));
  expect_error(f, "depth is 161x120");
  f = good;
  f.rgb = cv::Mat(119, 160, CV_8UC3);
  expect_error(f, "rgb is 160x119");
  f = good;
  f.intrinsics.width = 320;
  expect_error(f, "the intrinsics say 320x120");
}

}  // namespace
}  // namespace pb
