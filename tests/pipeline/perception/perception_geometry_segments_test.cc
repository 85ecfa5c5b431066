// Organised normals and surface segments on ray-cast synthetic frames.
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/core/check.h"
#include "pipeline/perception/surface_segments.h"
#include "tests/pipeline/perception/perception_synthetic_scene.h"

namespace pb {
namespace {

using testing::InstanceBox;
using testing::InstanceMask;
using testing::LookAtCamera;
using testing::RenderSynthetic;
using testing::SynthBox;
using testing::SynthPlane;

// A box 8 x 6 x 5 cm (x depth, y width, z height) on the floor, seen from the front and above:
// exactly two faces (front -x, top +z) are visible.
RgbdFrame TwoFaceBoxFrame(double sigma) {
  const Eigen::Vector3d c(0.0, 0.0, 0.025);
  return RenderSynthetic({SynthBox(c, {0.08, 0.06, 0.05}), SynthPlane({0, 0, 0}, {0, 0, 1})},
                         LookAtCamera(c), sigma, 7);
}

TEST(PerceptionGeometrySegments, NormalsFaceTheCameraAndSkipNaN) {
  RgbdFrame f = TwoFaceBoxFrame(0.0);
  const cv::Rect box = InstanceBox(f, 1);
  // Punch a NaN hole in the middle of the front face.
  const cv::Point mid(box.x + box.width / 2, box.y + box.height * 3 / 4);
  f.depth.at<float>(mid.y, mid.x) = std::nanf("");
  const OrganizedGeometry g = ComputeOrganizedGeometry(f, box);
  ASSERT_TRUE(g.ok()) << g.reason;
  EXPECT_FALSE(g.HasNormal(mid.x, mid.y));
  EXPECT_GT(g.valid_normals_in_box, box.area() / 2);
  for (int v = g.box.y; v < g.box.br().y; v += 5)
    for (int u = g.box.x; u < g.box.br().x; u += 5) {
      if (!g.HasNormal(u, v)) continue;
      const auto& n = (*g.normals)[static_cast<std::size_t>(g.Index(u, v))];
      const auto& p = (*g.points)[static_cast<std::size_t>(g.Index(u, v))];
      EXPECT_NEAR(std::hypot(n.normal_x, n.normal_y, n.normal_z), 1.0, 1e-4);
      EXPECT_LT(n.normal_x * p.x + n.normal_y * p.y + n.normal_z * p.z, 0.0f);
    }
}

TEST(PerceptionGeometrySegments, TwoFaceBoxGivesTwoOrthogonalSegments) {
  const RgbdFrame f = TwoFaceBoxFrame(0.0012);
  const cv::Rect box = InstanceBox(f, 1);
  const SegmentationResult all = SegmentSurfaces(f, box);
  ASSERT_TRUE(all.ok()) << all.reason;
  const SegmentationResult seg =
      RestrictSegments(all, InstanceMask(f, 1), f.depth.cols, f.depth.rows);
  ASSERT_TRUE(seg.ok()) << seg.reason;
  ASSERT_EQ(seg.segments.size(), 2u);
  const Eigen::Matrix3d R_BC = f.X_BC.linear();
  Eigen::Vector3d n0 = R_BC * seg.segments[0].normal, n1 = R_BC * seg.segments[1].normal;
  EXPECT_LT(std::abs(n0.dot(n1)), 0.1);
  // One is the front face (-x in B), the other the top (+z).
  if (n0.z() < n1.z()) std::swap(n0, n1);
  EXPECT_GT(n0.dot(Eigen::Vector3d::UnitZ()), 0.98);
  EXPECT_GT(n1.dot(-Eigen::Vector3d::UnitX()), 0.98);
  for (const SurfaceSegment& s : seg.segments) {
    EXPECT_LT(s.normal_variance, 0.02);
    EXPECT_GT(s.radius_of_curvature, 0.3) << s.curvature_reason;
    EXPECT_LT(std::abs(s.major_axis.dot(s.normal)), 1e-9);
    EXPECT_LT(std::abs(s.minor_axis.dot(s.major_axis)), 1e-9);
  }
  // The front face is 6 cm wide (y) and 5 cm high; normals smear about a window at edges.
  const SurfaceSegment& front =
      (R_BC * seg.segments[0].normal).z() < 0.5 ? seg.segments[0] : seg.segments[1];
  EXPECT_NEAR(front.major_extent, 0.06, 0.012);
  EXPECT_NEAR(front.minor_extent, 0.05, 0.012);
}

TEST(PerceptionGeometrySegments, FloorStaysApartFromTheParallelTop) {
  const RgbdFrame f = TwoFaceBoxFrame(0.0012);
  const cv::Rect box = InstanceBox(f, 1, 30);
  const SegmentationResult all = SegmentSurfaces(f, box);
  ASSERT_TRUE(all.ok()) << all.reason;
  // No segment mixes box and floor pixels beyond a few edge pixels.
  for (const SurfaceSegment& s : all.segments) {
    int box_px = 0;
    for (int px : s.pixels)
      if (f.instance_mask.at<std::uint16_t>(px / f.depth.cols, px % f.depth.cols) == 1) ++box_px;
    const double frac = static_cast<double>(box_px) / s.size();
    EXPECT_TRUE(frac > 0.95 || frac < 0.05) << "segment " << s.id << " mixes: " << frac;
  }
}

TEST(PerceptionGeometrySegments, EmptyAndNaNBoxesGiveReasons) {
  RgbdFrame f = TwoFaceBoxFrame(0.0);
  const SegmentationResult empty = SegmentSurfaces(f, cv::Rect(10, 10, 0, 20));
  EXPECT_FALSE(empty.ok());
  EXPECT_NE(empty.reason.find("empty"), std::string::npos) << empty.reason;
  const SegmentationResult outside = SegmentSurfaces(f, cv::Rect(700, 10, 30, 20));
  EXPECT_NE(outside.reason.find("outside"), std::string::npos) << outside.reason;
  // The sky above the bin: the top rows hit nothing.
  f.depth(cv::Rect(0, 0, 640, 60)).setTo(std::nanf(""));
  const SegmentationResult nan = SegmentSurfaces(f, cv::Rect(100, 5, 80, 40));
  EXPECT_NE(nan.reason.find("no valid depth"), std::string::npos) << nan.reason;
  // A box too small for any segment.
  const SegmentationResult tiny = SegmentSurfaces(f, cv::Rect(320, 300, 6, 6));
  EXPECT_FALSE(tiny.ok());
  EXPECT_FALSE(tiny.reason.empty());
}

TEST(PerceptionGeometrySegments, RestrictToMask) {
  const RgbdFrame f = TwoFaceBoxFrame(0.0);
  const SegmentationResult all = SegmentSurfaces(f, InstanceBox(f, 1, 30));
  ASSERT_TRUE(all.ok());
  // An empty mask keeps all; a zero mask keeps nothing, with a reason.
  EXPECT_EQ(RestrictSegments(all, cv::Mat(), 640, 480).segments.size(), all.segments.size());
  const SegmentationResult none = RestrictSegments(all, cv::Mat::zeros(480, 640, CV_8UC1), 640, 480);
  EXPECT_FALSE(none.ok());
  EXPECT_NE(none.reason.find("mask"), std::string::npos);
  EXPECT_THROW(RestrictSegments(all, cv::Mat::zeros(10, 10, CV_8UC1), 640, 480), CheckError);
  EXPECT_THROW(RestrictSegments(all, cv::Mat::zeros(480, 640, CV_32FC1), 640, 480), CheckError);
}

TEST(PerceptionGeometrySegments, BadParametersThrow) {
  const RgbdFrame f = TwoFaceBoxFrame(0.0);
  NormalParams np;
  np.window_px = 1;
  EXPECT_THROW(ComputeOrganizedGeometry(f, cv::Rect(0, 0, 10, 10), np), CheckError);
  SegmentationParams sp;
  sp.neighbour_angle_deg = 0.0;
  EXPECT_THROW(SegmentSurfaces(f, cv::Rect(0, 0, 10, 10), {}, sp), CheckError);
  RgbdFrame bad = f;
  bad.depth = cv::Mat::zeros(480, 640, CV_16UC1);
  EXPECT_THROW(ComputeOrganizedGeometry(bad, cv::Rect(0, 0, 10, 10)), InputError);
}

}  // namespace
}  // namespace pb
