// Handle search on ray-cast frames: handles for each primitive, width limit, finger clearance
// against a neighbour, and no-grasp reasons.
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/core/check.h"
#include "tests/pipeline/perception/perception_geometry_pipeline.h"

namespace pb {
namespace {

using namespace pb::testing;

// Common sanity of every handle: frame orthonormal, approach not from below, TCP inside the
// object's bounds (grown by 1 cm), width below D.
void ExpectSane(const HandleSearchResult& h, const Eigen::Vector3d& centre, double half_size) {
  ASSERT_TRUE(h.ok()) << h.reason;
  for (const GraspHandle& g : h.handles) {
    EXPECT_LT((g.X_BT.linear().transpose() * g.X_BT.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-9);
    EXPECT_LE(g.approach().z(), 0.31);
    EXPECT_LT((g.position() - centre).cwiseAbs().maxCoeff(), half_size + 0.01);
    EXPECT_LE(g.width, kRg2MaxOpening);
  }
}

TEST(PerceptionGeometryHandles, BoxHandlesPerFace) {
  const Eigen::Vector3d c(0.0, 0.0, 0.04);
  const RgbdFrame f = RenderBin({SynthBox(c, {0.06, 0.05, 0.08}, 0.5)}, c, 21);
  const GeometryRun r = RunGeometry(f);
  ASSERT_EQ(r.fit.shape, Shape::kBox) << r.fit.reason;
  ExpectSane(r.handles, c, 0.04);
  EXPECT_GE(r.handles.handles.size(), 4u);
  // Several distinct approach directions (one per visible face).
  std::vector<Eigen::Vector3d> dirs;
  for (const GraspHandle& g : r.handles.handles) {
    bool seen = false;
    for (const auto& d : dirs) seen |= d.dot(g.approach()) > 0.95;
    if (!seen) dirs.push_back(g.approach());
    EXPECT_EQ(g.shape, Shape::kBox);
    // Closes across 5 or 6 cm.
    EXPECT_TRUE(std::abs(g.width - 0.05) < 0.012 || std::abs(g.width - 0.06) < 0.012) << g.width;
  }
  EXPECT_GE(dirs.size(), 2u);
  // The TCP is inside the object along the approach (pads overlap the object).
  const GraspHandle& best = r.handles.handles[0];
  const Eigen::Matrix3d R_BO = r.fit.pose.linear();
  const Eigen::Vector3d q = R_BO.transpose() * (best.position() - c);
  EXPECT_LT(std::abs(q.x()), 0.03 + 1e-3);
  EXPECT_LT(std::abs(q.y()), 0.03 + 1e-3);
}

TEST(PerceptionGeometryHandles, CylinderAndSphereHandles) {
  {
    const Eigen::Vector3d c(0.0, 0.0, 0.05);
    const RgbdFrame f = RenderBin({SynthCylinder(c, {0, 0, 1}, 0.03, 0.10)}, c, 22);
    const GeometryRun r = RunGeometry(f);
    ASSERT_EQ(r.fit.shape, Shape::kCylinder) << r.fit.reason;
    ExpectSane(r.handles, c, 0.05);
    EXPECT_GE(r.handles.handles.size(), 3u);
    const GraspHandle& best = r.handles.handles[0];
    EXPECT_NEAR(best.width, 0.06, 0.01);
    // Side grasp: roughly horizontal approach, closing horizontal across the diameter.
    EXPECT_LT(std::abs(best.approach().z()), 0.45);
    EXPECT_LT(std::abs(best.closing().z()), 0.1);
    // TCP within the pad half-height behind the skin, towards the axis.
    const double d_axis = (best.position() - c).head<2>().norm();
    EXPECT_NEAR(d_axis, 0.03 - 0.0175, 0.008);
  }
  {
    const Eigen::Vector3d c(0.0, 0.0, 0.035);
    const RgbdFrame f = RenderBin({SynthSphere(c, 0.035)}, c, 23);
    const GeometryRun r = RunGeometry(f);
    ASSERT_EQ(r.fit.shape, Shape::kSphere) << r.fit.reason;
    ExpectSane(r.handles, c, 0.035);
    EXPECT_GE(r.handles.handles.size(), 3u);
    EXPECT_NEAR(r.handles.handles[0].width, 0.07, 0.012);
  }
}

TEST(PerceptionGeometryHandles, WiderThanOpeningIsRejected) {
  // A 14 cm cube and a 14 cm ball: every span exceeds D = 11 cm.
  {
    const Eigen::Vector3d c(0.0, 0.0, 0.07);
    const RgbdFrame f = RenderBin({SynthBox(c, {0.14, 0.14, 0.14}, 0.4)}, c, 24);
    const GeometryRun r = RunGeometry(f);
    ASSERT_EQ(r.fit.shape, Shape::kBox) << r.fit.reason;
    EXPECT_FALSE(r.handles.ok());
    EXPECT_GT(r.handles.rejected_width, 0);
    EXPECT_NE(r.handles.reason.find("wider"), std::string::npos) << r.handles.reason;
  }
  {
    const Eigen::Vector3d c(0.0, 0.0, 0.07);
    const RgbdFrame f = RenderBin({SynthSphere(c, 0.07)}, c, 25);
    const GeometryRun r = RunGeometry(f);
    ASSERT_EQ(r.fit.shape, Shape::kSphere) << r.fit.reason;
    EXPECT_FALSE(r.handles.ok());
    EXPECT_NE(r.handles.reason.find("wider"), std::string::npos) << r.handles.reason;
  }
}

TEST(PerceptionGeometryHandles, NeighbourBlocksTheFinger) {
  // Target 6 deep x 5 wide x 8 cm high; a neighbour box 8 mm to its left (+y), closer than a
  // finger (11.5 mm) fits.
  const Eigen::Vector3d c(0.0, 0.0, 0.04);
  const SynthShape target = SynthBox(c, {0.06, 0.05, 0.08});
  const SynthShape neighbour = SynthBox({0.0, 0.025 + 0.008 + 0.03, 0.045}, {0.06, 0.06, 0.09});
  auto closes_along_y = [](const GraspHandle& g) { return std::abs(g.closing().y()) > 0.9; };

  const GeometryRun alone = RunGeometry(RenderBin({target}, c, 26));
  ASSERT_TRUE(alone.handles.ok()) << alone.handles.reason;
  int along_y = 0;
  for (const GraspHandle& g : alone.handles.handles) along_y += closes_along_y(g);
  EXPECT_GT(along_y, 0) << "without the neighbour, closing across the 5 cm width is possible";

  const RgbdFrame f = RenderBin({target, neighbour}, c, 26);
  const GeometryRun r = RunGeometry(f);
  ASSERT_EQ(r.fit.shape, Shape::kBox) << r.fit.reason;
  EXPECT_GT(r.handles.rejected_collision, 0);
  const SceneCloud scene = MakeSceneCloud(f);
  for (const GraspHandle& g : r.handles.handles) {
    EXPECT_FALSE(closes_along_y(g)) << "a finger would enter the neighbour";
    EXPECT_TRUE(HandleIsClear(g.X_BT, std::min(kRg2MaxOpening, g.width + 0.024), scene, GripperSpec{}));
  }
  // The blocked handle of the lone box does collide in the scene with the neighbour.
  for (const GraspHandle& g : alone.handles.handles) {
    if (!closes_along_y(g)) continue;
    int hits = 0;
    EXPECT_FALSE(HandleIsClear(g.X_BT, std::min(kRg2MaxOpening, g.width + 0.024), scene,
                               GripperSpec{}, {}, &hits));
    EXPECT_GT(hits, 0);
  }
}

TEST(PerceptionGeometryHandles, NoShapeGivesNoGraspReason) {
  const RgbdFrame f = RenderBin({}, {0, 0, 0.05});
  const PrimitiveFit fit = FitPrimitive({}, f);
  const HandleSearchResult h = SearchHandles(fit, {}, f, MakeSceneCloud(f), GripperSpec{});
  EXPECT_FALSE(h.ok());
  EXPECT_NE(h.reason.find("no grasp"), std::string::npos) << h.reason;
  // NaN-only and empty boxes: the reason travels through every stage.
  RgbdFrame nan = f;
  nan.depth.setTo(std::nanf(""));
  const SegmentationResult s = SegmentSurfaces(nan, cv::Rect(200, 150, 200, 200));
  EXPECT_NE(s.reason.find("no valid depth"), std::string::npos) << s.reason;
  const SegmentationResult e = SegmentSurfaces(f, cv::Rect(200, 150, 0, 0));
  EXPECT_NE(e.reason.find("empty"), std::string::npos) << e.reason;
  const HandleSearchResult h2 =
      SearchHandles(FitPrimitive(s.segments, nan), {}, nan, MakeSceneCloud(nan), GripperSpec{});
  EXPECT_NE(h2.reason.find("no grasp"), std::string::npos);
  HandleSearchParams bad;
  bad.search_step = 0.0;
  EXPECT_THROW(SearchHandles(fit, {}, f, MakeSceneCloud(f), GripperSpec{}, bad), CheckError);
}

}  // namespace
}  // namespace pb
