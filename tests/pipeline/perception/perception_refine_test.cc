// The +refine stage (Hong et al.): Ceres fits with a Huber loss recover the sizes of a box, a
// cylinder and a sphere; model selection picks the right primitive; the prompt region grows
// over the object; a handle is moved towards the fitted centroid and rescored by eq. 9.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pipeline/core/check.h"
#include "pipeline/perception/refine_stage.h"
#include "tests/pipeline/perception/perception_geometry_pipeline.h"

namespace pb {
namespace {

using namespace pb::testing;

struct Cloud {
  std::vector<Eigen::Vector3d> p, n;
};

// The points of instance 1 of a ray-cast frame, camera frame C, with normals from the truth
// shape (so that the fits, not the normal estimate, are tested).
Cloud InstancePoints(const RgbdFrame& f, const SynthShape& s, int stride = 2) {
  Cloud c;
  const Eigen::Isometry3d X_CB = f.X_BC.inverse();
  const Eigen::Isometry3d X_SB = s.X_BS.inverse();
  for (int v = 0; v < f.depth.rows; v += stride)
    for (int u = 0; u < f.depth.cols; u += stride) {
      if (f.instance_mask.at<std::uint16_t>(v, u) != 1) continue;
      const float z = f.depth.at<float>(v, u);
      const Eigen::Vector3d p_C = f.intrinsics.Backproject(u, v, z);
      const Eigen::Vector3d q = X_SB * (f.X_BC * p_C);
      Eigen::Vector3d n_S;
      if (s.kind == SynthShape::kSphere) {
        n_S = q.normalized();
      } else if (s.kind == SynthShape::kCylinder) {
        n_S = std::abs(q.z()) > s.half_length - 1e-3 ? Eigen::Vector3d(0, 0, q.z() > 0 ? 1 : -1)
                                                      : Eigen::Vector3d(q.x(), q.y(), 0).normalized();
      } else {
        Eigen::Index k;
        (q.cwiseAbs() - s.half).maxCoeff(&k);
        n_S = Eigen::Vector3d::Zero();
        n_S(k) = q(k) > 0 ? 1 : -1;
      }
      c.p.push_back(p_C);
      c.n.push_back(X_CB.linear() * (s.X_BS.linear() * n_S));
    }
  return c;
}

Eigen::Vector3d ViewDir(const Cloud& c) {
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (const auto& p : c.p) m += p;
  return m.normalized();
}

TEST(PrimitiveFitting, HuberLossMatchesEquation4) {
  EXPECT_DOUBLE_EQ(HuberRho(0.002, 0.003), 0.5 * 0.002 * 0.002);
  EXPECT_DOUBLE_EQ(HuberRho(-0.01, 0.003), 0.003 * (0.01 - 0.0015));
}

TEST(PrimitiveFitting, CeresRecoversSphereCylinderAndBoxSizes) {
  {
    const SynthShape s = SynthSphere({0.0, 0.0, 0.04}, 0.04);
    const RgbdFrame f = RenderBin({s}, {0, 0, 0.04}, 71);
    const Cloud c = InstancePoints(f, s);
    const FittedPrimitive fit = FitSphere(c.p);
    ASSERT_TRUE(fit.reason.empty()) << fit.reason;
    EXPECT_NEAR(fit.radius, 0.04, 0.003);
    EXPECT_LT((f.X_BC * fit.centroid - Eigen::Vector3d(0, 0, 0.04)).norm(), 0.004);
  }
  {
    const SynthShape s = SynthCylinder({0.0, 0.0, 0.03}, {0, 1, 0}, 0.03, 0.12);
    const RgbdFrame f = RenderBin({s}, {0, 0, 0.03}, 72);
    const Cloud c = InstancePoints(f, s);
    const FittedPrimitive fit = FitCylinder(c.p, c.n);
    ASSERT_TRUE(fit.reason.empty()) << fit.reason;
    EXPECT_NEAR(fit.radius, 0.03, 0.003);
    EXPECT_GT(std::abs((f.X_BC.linear() * fit.axis).y()), 0.99);
    EXPECT_NEAR(fit.length, 0.12, 0.012);
    // The axis point in the middle of the seen length is the cylinder's centre.
    EXPECT_LT((f.X_BC * fit.centroid - Eigen::Vector3d(0, 0, 0.03)).norm(), 0.006);
  }
  {
    // Three faces in view (front, side, top): every extent is seen.
    const SynthShape s = SynthBox({0.0, 0.0, 0.04}, {0.05, 0.09, 0.08}, 0.5);
    const RgbdFrame f = RenderBin({s}, {0, 0, 0.04}, 73);
    const Cloud c = InstancePoints(f, s);
    const FittedPrimitive fit = FitBox(c.p, c.n, ViewDir(c));
    ASSERT_TRUE(fit.reason.empty()) << fit.reason;
    // Sizes in any order of the axes.
    std::vector<double> got{2 * fit.half_extents.x(), 2 * fit.half_extents.y(), 2 * fit.half_extents.z()};
    std::sort(got.begin(), got.end());
    EXPECT_NEAR(got[0], 0.05, 0.006);
    EXPECT_NEAR(got[1], 0.08, 0.006);
    EXPECT_NEAR(got[2], 0.09, 0.006);
    EXPECT_LT((f.X_BC * fit.centroid - Eigen::Vector3d(0, 0, 0.04)).norm(), 0.006);
  }
  // Too few points: a reason.
  EXPECT_FALSE(FitSphere({Eigen::Vector3d::Zero()}).reason.empty());
}

TEST(PrimitiveFitting, ModelSelectionPicksTheRightPrimitive) {
  const std::vector<std::pair<SynthShape, Shape>> cases = {
      {SynthSphere({0.0, 0.0, 0.035}, 0.035), Shape::kSphere},
      {SynthCylinder({0.0, 0.0, 0.05}, {0, 0, 1}, 0.03, 0.10), Shape::kCylinder},
      {SynthBox({0.0, 0.0, 0.04}, {0.06, 0.09, 0.08}, 0.4), Shape::kBox}};
  int seed = 74;
  for (const auto& [s, want] : cases) {
    const RgbdFrame f = RenderBin({s}, s.X_BS.translation(), static_cast<std::uint64_t>(seed++));
    const Cloud c = InstancePoints(f, s);
    const ShapeMatch m = MatchPrimitive(c.p, c.n, ViewDir(c));
    ASSERT_TRUE(m.ok()) << m.reason;
    EXPECT_EQ(m.best.shape, want) << ToString(want) << ": got " << ToString(m.best.shape);
  }
  // A flat patch is planar (eq. 2) and only a box explains it.
  Cloud plane;
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j) {
      plane.p.emplace_back(0.003 * i, 0.003 * j, 0.7);
      plane.n.emplace_back(0, 0, -1);
    }
  const ShapeMatch m = MatchPrimitive(plane.p, plane.n, {0, 0, 1});
  EXPECT_TRUE(m.planar);
  EXPECT_EQ(m.fits.size(), 1u);
  // Noise without structure is no primitive.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> uni(-0.05, 0.05);
  Cloud junk;
  for (int i = 0; i < 300; ++i) {
    junk.p.emplace_back(uni(rng), uni(rng), 0.7 + uni(rng));
    junk.n.push_back(Eigen::Vector3d(uni(rng), uni(rng), -0.06).normalized());
  }
  const ShapeMatch j = MatchPrimitive(junk.p, junk.n, {0, 0, 1});
  EXPECT_FALSE(j.ok());
  EXPECT_NE(j.reason.find("non-primitive"), std::string::npos) << j.reason;
}

TEST(RefineStage, PromptRegionCoversTheObjectOnly) {
  SynthShape box = SynthBox({0.0, -0.03, 0.04}, {0.06, 0.05, 0.08}, 0.3);
  box.colour = {220, 200, 40};
  SynthShape other = SynthBox({0.0, 0.06, 0.04}, {0.06, 0.06, 0.08}, 0.0);
  other.colour = {30, 60, 200};
  const RgbdFrame f = RenderBin({box, other}, {0, 0, 0.04}, 77);
  const cv::Rect b = InstanceBox(f, 1, 0);
  const RefineRegion r = GrowPromptRegion(f, b.x + b.width / 2, b.y + b.height / 2, RefineParams{});
  ASSERT_TRUE(r.ok()) << r.reason;
  int in = 0;
  for (int idx : r.pixels) in += f.instance_mask.at<std::uint16_t>(idx / f.depth.cols, idx % f.depth.cols) == 1;
  const int visible = cv::countNonZero(InstanceMask(f, 1));
  EXPECT_GE(in, 0.9 * r.pixels.size());
  EXPECT_GE(in, 0.8 * visible);
  EXPECT_EQ(r.match.best.shape, Shape::kBox);
  // A prompt outside the image or without depth nearby is a reason.
  EXPECT_FALSE(GrowPromptRegion(f, -5, 10, RefineParams{}).reason.empty());
  RgbdFrame holes = f;
  holes.depth.setTo(std::numeric_limits<float>::quiet_NaN());
  EXPECT_NE(GrowPromptRegion(holes, 320, 240, RefineParams{}).reason.find("no depth"), std::string::npos);
}

// A planner that returns fixed handles (for the decorator).
class FixedPlanner : public GraspPlanner {
 public:
  explicit FixedPlanner(std::vector<GraspHandle> h) : handles_(std::move(h)) {}
  std::string name() const override { return "fixed"; }
  PlanResult Plan(const RgbdFrame&, const std::string&, const GripperSpec&, std::mt19937_64&) override {
    PlanResult r;
    r.handles = handles_;
    if (r.handles.empty()) r.reason = "no handle: fixed planner has none";
    r.stage_seconds = {{"fixed", 0.0}};
    return r;
  }

 private:
  std::vector<GraspHandle> handles_;
};

TEST(RefineStage, MovesTheHandleTowardsTheFittedCentroidAndReranks) {
  // A long box lying across the view; the inner planner grasps it near one end (higher Q)
  // and near the middle (lower Q).
  const Eigen::Vector3d c(0.0, 0.0, 0.03);
  SynthShape s = SynthBox(c, {0.05, 0.20, 0.06});
  s.colour = {200, 60, 40};
  const RgbdFrame f = RenderBin({s}, c, 78);
  const Eigen::Vector3d approach(0, 0, -1);   // from the top
  const Eigen::Vector3d closing(1, 0, 0);     // across the 5 cm
  GraspHandle end;
  end.X_BT = ToolFrame(c + Eigen::Vector3d(0.0, 0.07, 0.01), approach, closing);
  end.width = 0.05;
  end.score = 1.0;
  GraspHandle mid = end;
  mid.X_BT = ToolFrame(c + Eigen::Vector3d(0.0, 0.01, 0.01), approach, closing);
  mid.score = 0.8;
  RefinePlanner planner(std::make_unique<FixedPlanner>(std::vector<GraspHandle>{end, mid}));
  EXPECT_EQ(planner.name(), "fixed+refine");
  std::mt19937_64 rng(1);
  const PlanResult res = planner.Plan(f, "box", GripperSpec{}, rng);
  // Both re-centred poses, then the planner's own two as fallbacks.
  ASSERT_EQ(res.handles.size(), 4u) << res.reason;
  const RefineDebug& d = planner.last_debug();
  ASSERT_FALSE(d.regions.empty());
  ASSERT_TRUE(d.regions[0].ok()) << d.regions[0].reason;
  const Eigen::Vector3d centroid_B = f.X_BC * d.regions[0].match.best.centroid;
  EXPECT_LT((centroid_B - c).head<2>().norm(), 0.01);
  // Both handles moved towards the centroid; the end one by most of its 7 cm.
  EXPECT_GT(d.moved[0], 0.05);
  int near = 0;
  for (std::size_t i = 0; i < res.handles.size(); ++i) {
    const GraspHandle& h = res.handles[i];
    near += std::abs((h.position() - centroid_B).dot(h.X_BT.linear().col(0))) < 0.001;
    EXPECT_GE(i > 0 ? res.handles[i - 1].score : h.score, h.score);
    EXPECT_EQ(h.planner, "fixed+refine");
    // Only along the tool's x (here the box's long axis, y of B): height and closing stay.
    EXPECT_NEAR(h.position().z(), c.z() + 0.01, 1e-9);
    EXPECT_NEAR(h.position().x(), c.x(), 1e-9);
  }
  EXPECT_EQ(near, 2);  // the two re-centred poses; the originals stay 1 and 7 cm off along x
  EXPECT_LT(std::abs(res.handles.front().position().y() - centroid_B.y()), 0.001);
  // Eq. 9 with a = 0.5: Q (normalised 1 and 0), dist normalised by the box size.
  EXPECT_DOUBLE_EQ(d.q[0], 1.0);
  EXPECT_DOUBLE_EQ(d.q[1], 0.0);
  EXPECT_NEAR(res.handles.front().score, 0.5 * d.q[0] - 0.5 * d.dist[0], 1e-9);
  EXPECT_EQ(res.detected_shape, Shape::kBox);
  ASSERT_EQ(res.stage_seconds.size(), 2u);
  EXPECT_EQ(res.stage_seconds[1].first, "refine");

  // Where the fingers cannot move (a clearance so large that every shifted pose touches the
  // floor) the handles stay put, and with a = 0 the one nearer the centroid wins although
  // the planner ranked it lower.
  RefineParams stuck;
  stuck.alpha = 0.0;
  stuck.clearance.clearance = 0.08;
  RefineDebug dbg;
  const std::vector<GraspHandle> out = RefineHandles(f, {end, mid}, GripperSpec{}, stuck, &dbg);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(dbg.moved[0], 0.0);
  EXPECT_EQ(dbg.moved[1], 0.0);
  EXPECT_GT(dbg.dist[0], dbg.dist[1]);
  EXPECT_NEAR(out.front().position().y(), c.y() + 0.01, 1e-9);  // mid first
  EXPECT_NEAR(out.front().score, -dbg.dist[1], 1e-9);
}

TEST(RefineStage, PassesEmptyPlansAndOddHandlesThrough) {
  const RgbdFrame f = RenderBin({SynthSphere({0, 0, 0.04}, 0.04)}, {0, 0, 0.04}, 79);
  RefinePlanner none(std::make_unique<FixedPlanner>(std::vector<GraspHandle>{}));
  std::mt19937_64 rng(1);
  const PlanResult r0 = none.Plan(f, "ball", GripperSpec{}, rng);
  EXPECT_TRUE(r0.handles.empty());
  EXPECT_EQ(r0.reason, "no handle: fixed planner has none");
  // A handle behind the camera and one with NaN: kept, scored without a centroid, no crash.
  GraspHandle behind;
  behind.X_BT = ToolFrame(f.X_BC * Eigen::Vector3d(0, 0, -0.5), {0, 0, -1}, {1, 0, 0});
  behind.score = 0.3;
  GraspHandle nan = behind;
  nan.X_BT.translation() = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  nan.score = std::numeric_limits<double>::quiet_NaN();
  RefinePlanner odd(std::make_unique<FixedPlanner>(std::vector<GraspHandle>{behind, nan}));
  const PlanResult r1 = odd.Plan(f, "ball", GripperSpec{}, rng);
  ASSERT_EQ(r1.handles.size(), 2u);
  EXPECT_TRUE(odd.last_debug().regions.empty());
  // An empty frame: the inner plan passes through untouched.
  const PlanResult r2 = odd.Plan(RgbdFrame{}, "ball", GripperSpec{}, rng);
  EXPECT_EQ(r2.stage_seconds.size(), 1u);
  EXPECT_THROW(RefinePlanner(nullptr), CheckError);
  RefineParams bad;
  bad.alpha = 1.5;
  EXPECT_THROW(RefinePlanner(std::make_unique<FixedPlanner>(std::vector<GraspHandle>{}), bad), CheckError);
}

}  // namespace
}  // namespace pb
