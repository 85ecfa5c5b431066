// Shape rules on ray-cast frames of each primitive, through the whole
// frame -> segments -> shape path.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/check.h"
#include "pipeline/perception/depth_curvature.h"
#include "tests/pipeline/perception/perception_geometry_pipeline.h"

namespace pb {
namespace {

using namespace pb::testing;

TEST(PerceptionGeometryShapes, TurnedBoxIsABox) {
  // 6 x 5 x 8 cm, turned 0.5 rad: two side faces and the top are visible.
  const Eigen::Vector3d c(0.0, 0.0, 0.04);
  const RgbdFrame f = RenderBin({SynthBox(c, {0.06, 0.05, 0.08}, 0.5)}, c);
  const GeometryRun r = RunGeometry(f);
  ASSERT_TRUE(r.segments.ok()) << r.segments.reason;
  ASSERT_EQ(r.fit.shape, Shape::kBox) << r.fit.reason;
  EXPECT_GE(r.fit.box_faces.size(), 2u) << r.fit.reason;
  EXPECT_LT((r.fit.pose.translation() - c).norm(), 0.015) << r.fit.reason;
  // Sorted sizes of the box match 5, 6, 8 cm within 1.2 cm.
  std::vector<double> e(r.fit.extent.data(), r.fit.extent.data() + 3);
  std::sort(e.begin(), e.end());
  EXPECT_NEAR(e[0], 0.05, 0.012) << r.fit.reason;
  EXPECT_NEAR(e[1], 0.06, 0.012) << r.fit.reason;
  EXPECT_NEAR(e[2], 0.08, 0.012) << r.fit.reason;
}

TEST(PerceptionGeometryShapes, FrontBoxTwoFacesIsABox) {
  const Eigen::Vector3d c(0.0, 0.0, 0.03);
  const RgbdFrame f = RenderBin({SynthBox(c, {0.07, 0.06, 0.06})}, c, 12);
  const GeometryRun r = RunGeometry(f);
  ASSERT_EQ(r.fit.shape, Shape::kBox) << r.fit.reason;
  EXPECT_EQ(r.fit.box_faces.size(), 2u);
}

TEST(PerceptionGeometryShapes, StandingCylinder) {
  const Eigen::Vector3d c(0.0, 0.0, 0.05);
  const RgbdFrame f = RenderBin({SynthCylinder(c, {0, 0, 1}, 0.03, 0.10)}, c, 13);
  const GeometryRun r = RunGeometry(f);
  ASSERT_EQ(r.fit.shape, Shape::kCylinder) << r.fit.reason;
  EXPECT_NEAR(r.fit.radius, 0.03, 0.005) << r.fit.reason;
  EXPECT_GT(std::abs(r.fit.pose.linear().col(2).z()), 0.98) << r.fit.reason;
  // The axis passes through the true axis (x, y of the centre).
  EXPECT_LT((r.fit.pose.translation() - c).head<2>().norm(), 0.008) << r.fit.reason;
}

TEST(PerceptionGeometryShapes, LyingCylinder) {
  const Eigen::Vector3d c(0.0, 0.0, 0.025);
  const RgbdFrame f = RenderBin({SynthCylinder(c, {0.3, 1, 0}, 0.025, 0.12)}, c, 14);
  const GeometryRun r = RunGeometry(f);
  ASSERT_EQ(r.fit.shape, Shape::kCylinder) << r.fit.reason;
  EXPECT_NEAR(r.fit.radius, 0.025, 0.005) << r.fit.reason;
  EXPECT_GT(std::abs(r.fit.pose.linear().col(2).dot(Eigen::Vector3d(0.3, 1, 0).normalized())), 0.98);
  EXPECT_NEAR(r.fit.length, 0.12, 0.02) << r.fit.reason;
}

TEST(PerceptionGeometryShapes, Sphere) {
  for (double rad : {0.025, 0.04}) {
    const Eigen::Vector3d c(0.0, 0.0, rad);
    const RgbdFrame f = RenderBin({SynthSphere(c, rad)}, c, 15);
    const GeometryRun r = RunGeometry(f);
    ASSERT_EQ(r.fit.shape, Shape::kSphere) << r.fit.reason;
    EXPECT_NEAR(r.fit.radius, rad, 0.15 * rad) << r.fit.reason;
    EXPECT_LT((r.fit.pose.translation() - c).norm(), 0.2 * rad) << r.fit.reason;
  }
}

// The outline's angle gives a sphere's radius where the noisy cap's points give it poorly:
// from a fit whose radius is 20 % short (as the points' fit under Kinect noise), the mask's
// outline and the points' distances give it back to a few percent, and the centre with it.
TEST(PerceptionGeometryShapes, SphereRadiusAndCentreFromTheOutline) {
  for (double rad : {0.025, 0.035, 0.045}) {
    SCOPED_TRACE(rad);
    const Eigen::Vector3d c(0.0, 0.0, rad);
    const RgbdFrame f = RenderBin({SynthSphere(c, rad)}, c, 15);
    const GeometryRun r = RunGeometry(f);
    ASSERT_EQ(r.fit.shape, Shape::kSphere) << r.fit.reason;
    PrimitiveFit fit = r.fit;
    fit.radius *= 0.8;
    fit.pose.translation() += Eigen::Vector3d(0, 0, 0.2 * rad);
    const cv::Mat mask = InstanceMask(f, 1);
    ASSERT_TRUE(SphereFromOutline(mask, f, PrimitiveParams{}, fit)) << fit.reason;
    EXPECT_NEAR(fit.radius, rad, 0.04 * rad) << fit.reason;
    EXPECT_NEAR(fit.extent.x(), 2 * fit.radius, 1e-12);
    EXPECT_LT((fit.pose.translation() - c).norm(), 0.08 * rad) << fit.reason;
    EXPECT_NE(fit.reason.find("from the outline"), std::string::npos);

    // An outline cut by a neighbour (the left half of the mask gone) says nothing: unchanged.
    cv::Mat cut = mask.clone();
    const cv::Rect b = cv::boundingRect(mask);
    cut(cv::Rect(b.x, b.y, b.width / 2, b.height)).setTo(0);
    PrimitiveFit kept = r.fit;
    EXPECT_FALSE(SphereFromOutline(cut, f, PrimitiveParams{}, kept));
    EXPECT_EQ(kept.radius, r.fit.radius);
    // Not a sphere, or no mask: unchanged.
    PrimitiveFit box = r.fit;
    box.shape = Shape::kBox;
    EXPECT_FALSE(SphereFromOutline(mask, f, PrimitiveParams{}, box));
    EXPECT_FALSE(SphereFromOutline(cv::Mat(), f, PrimitiveParams{}, kept));
  }
}

TEST(PerceptionGeometryShapes, WallIsNotABoxAndEmptyInputHasAReason) {
  const RgbdFrame f = RenderBin({}, {0.2, 0, 0.15});
  const SegmentationResult s = SegmentSurfaces(f, cv::Rect(150, 50, 340, 300));
  ASSERT_TRUE(s.ok()) << s.reason;
  const PrimitiveFit fit = FitPrimitive({s.segments[0]}, f);
  EXPECT_EQ(fit.shape, Shape::kUnknown);
  EXPECT_NE(fit.reason.find("wall or floor"), std::string::npos) << fit.reason;
  const PrimitiveFit none = FitPrimitive({}, f);
  EXPECT_FALSE(none.ok());
  EXPECT_FALSE(none.reason.empty());
  PrimitiveParams bad;
  bad.flat_max_variance = 0.0;
  EXPECT_THROW(FitPrimitive({}, f, bad), CheckError);
}

TEST(PerceptionGeometryShapes, DepthCurvatureSeparatesCurvedFromFlat) {
  const Eigen::Vector3d cyl(0.0, 0.06, 0.05), bx(0.0, -0.06, 0.04);
  const RgbdFrame f = RenderBin({SynthCylinder(cyl, {0, 0, 1}, 0.03, 0.10),
                                 SynthBox(bx, {0.06, 0.06, 0.08})}, {0, 0, 0.05}, 16);
  const cv::Mat k = DepthCurvatureImage(f, cv::Rect(160, 80, 320, 320), 15);
  ASSERT_EQ(k.type(), CV_32FC1);
  ASSERT_EQ(k.size(), f.depth.size());
  std::vector<float> on_cyl, on_box;
  for (int v = 80; v < 400; ++v)
    for (int u = 160; u < 480; ++u) {
      const float x = k.at<float>(v, u);
      if (std::isnan(x)) continue;
      const int id = f.instance_mask.at<std::uint16_t>(v, u);
      if (id == 1) on_cyl.push_back(x);
      if (id == 2) on_box.push_back(x);
    }
  ASSERT_GT(on_cyl.size(), 500u);
  ASSERT_GT(on_box.size(), 500u);
  std::nth_element(on_cyl.begin(), on_cyl.begin() + on_cyl.size() / 2, on_cyl.end());
  std::nth_element(on_box.begin(), on_box.begin() + on_box.size() / 2, on_box.end());
  const float kc = on_cyl[on_cyl.size() / 2], kb = on_box[on_box.size() / 2];
  EXPECT_NEAR(kc, 1.0 / 0.03, 0.35 / 0.03);  // within 35 % of 1 / r per pixel
  EXPECT_LT(kb, 10.0f);  // noise floor; the cylinder is 33 / m
  // Outside the box and on NaN depth: NaN.
  EXPECT_TRUE(std::isnan(k.at<float>(10, 10)));
  EXPECT_THROW(DepthCurvatureImage(f, cv::Rect(0, 0, 10, 10), 1), CheckError);
  // An empty box gives an all-NaN image.
  const cv::Mat e = DepthCurvatureImage(f, cv::Rect(0, 0, 0, 0), 7);
  EXPECT_EQ(cv::countNonZero(e == e), 0);
}

}  // namespace
}  // namespace pb
