// quadric_handles (mobile picking paper 3.3 / ten Pas and Platt) on analytic and ray-cast
// data: the quadric's principal directions, the circle fit, shells of the right radius on a
// ray-cast cylinder, no shells on flat faces, handles and their reasons.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pipeline/core/check.h"
#include "pipeline/perception/quadric_handles_planner.h"
#include "tests/pipeline/perception/perception_geometry_pipeline.h"

namespace pb {
namespace {

using namespace pb::testing;

constexpr double kPi = 3.14159265358979323846;

// Front half of a cylinder of radius r about `axis` through c, seen from -z, with noise.
std::vector<Eigen::Vector3d> CylinderPatch(double r, const Eigen::Vector3d& c, const Eigen::Vector3d& axis,
                                           double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const Eigen::Vector3d a = axis.normalized();
  const Eigen::Vector3d e1 = (Eigen::Vector3d(0, 0, -1) + a.z() * a).normalized();
  const Eigen::Vector3d e2 = a.cross(e1);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 800; ++i) {
    const double th = 1.2 * uni(rng), s = 0.03 * uni(rng);
    pts.push_back(c + s * a + (r + sigma * g(rng)) * (std::cos(th) * e1 + std::sin(th) * e2));
  }
  return pts;
}

TEST(QuadricShells, CurvatureFrameFollowsTheCylinderAxis) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1.0, 0.4, 0.2).normalized();
  for (double r : {0.02, 0.035, 0.05}) {
    const Eigen::Vector3d c(0.02, -0.01, 0.7);
    const auto pts = CylinderPatch(r, c, axis, 0.0002, 7);
    const TaubinFitResult fit = FitTaubinQuadric(pts, 800);
    ASSERT_TRUE(fit.ok()) << fit.reason;
    // At the point of the patch nearest the camera.
    const Eigen::Vector3d e1 = (Eigen::Vector3d(0, 0, -1) + axis.z() * axis).normalized();
    const QuadricCurvatureFrame f = CurvatureFrame(fit.quadric, c + r * e1);
    ASSERT_TRUE(f.ok);
    EXPECT_GT(std::abs(f.dir_minor.dot(axis)), 0.99) << "r = " << r;
    EXPECT_NEAR(f.k_major, 1.0 / r, 0.08 / r) << "r = " << r;
    EXPECT_LT(f.k_minor, 0.15 / r) << "r = " << r;
    EXPECT_LT(std::abs(f.normal.dot(axis)), 0.05);
  }
}

TEST(QuadricShells, CircleFitOnAnArc) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 0.0005);
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < 200; ++i) {
    const double th = -0.8 + 1.6 * i / 199.0;
    pts.emplace_back(0.01 + 0.04 * std::cos(th) + g(rng), -0.02 + 0.04 * std::sin(th) + g(rng));
  }
  const CircleFit c = FitCircle(pts);
  ASSERT_TRUE(c.ok()) << c.reason;
  EXPECT_NEAR(c.radius, 0.04, 0.002);
  EXPECT_NEAR(c.centre.x(), 0.01, 0.002);
  EXPECT_NEAR(c.centre.y(), -0.02, 0.002);
  EXPECT_LT(c.rms, 0.001);
  // Degenerate input gives a reason.
  EXPECT_FALSE(FitCircle({{0, 0}, {1, 1}}).ok());
  EXPECT_FALSE(FitCircle({{0, 0}, {1, 1}, {2, 2}, {3, 3}}).ok());
}

// A cylinder lying on the floor across the view, ray-cast with Kinect-like noise.
RgbdFrame LyingCylinder(double r, std::uint64_t seed) {
  const Eigen::Vector3d c(0.0, 0.0, r);
  return RenderBin({SynthCylinder(c, {0, 1, 0}, r, 0.12)}, c, seed);
}

TEST(QuadricShells, RayCastCylinderGivesShellsOfItsRadius) {
  for (double r : {0.025, 0.035, 0.045}) {
    const RgbdFrame f = LyingCylinder(r, 31);
    std::mt19937_64 rng(5);
    // A hand opening 120 mm, so that the 45 mm radius is not rejected as too wide.
    const ShellSearchResult s =
        SearchShells(f, InstanceBox(f, 1, 4), kRg2FingerThickness, kRg2FingerWidth, 0.12, ShellParams{}, rng);
    ASSERT_GE(s.shells.size(), 10u) << "r = " << r << ": " << s.stats.Summary();
    std::vector<double> radii;
    int aligned = 0;
    for (const CylindricalShell& sh : s.shells) {
      radii.push_back(sh.radius);
      const Eigen::Vector3d axis_B = f.X_BC.linear() * sh.axis;
      aligned += std::abs(axis_B.y()) > std::cos(0.26);  // within 15 deg of the true axis
    }
    std::sort(radii.begin(), radii.end());
    const double median = radii[radii.size() / 2];
    // Stated tolerance: the median shell radius within 15 % of the true radius.
    EXPECT_NEAR(median, r, 0.15 * r) << "r = " << r << ", " << s.shells.size() << " shells";
    EXPECT_GE(aligned, static_cast<int>(0.8 * s.shells.size())) << "r = " << r;
  }
}

TEST(QuadricShells, FlatSurfacesGiveNoShells) {
  // The bin floor under Kinect-like noise: flat, so no neighbourhood is cylindrical. (Box
  // edges are another matter: a rounded-off crease looks like a thin cylinder.)
  const RgbdFrame f = RenderBin({}, Eigen::Vector3d::Zero(), 32);
  std::mt19937_64 rng(6);
  const cv::Rect box(260, 180, 120, 120);
  const ShellSearchResult s =
      SearchShells(f, box, kRg2FingerThickness, kRg2FingerWidth, kRg2MaxOpening, ShellParams{}, rng);
  EXPECT_LE(s.shells.size(), 4u) << s.stats.Summary();
  EXPECT_GT(s.stats.not_cylindrical + s.stats.bad_circle, s.stats.samples * 3 / 4) << s.stats.Summary();
}

TEST(QuadricShells, GroupingNeedsAlignedShells) {
  ShellParams p;
  std::vector<CylindricalShell> shells;
  for (int i = 0; i < 4; ++i) {
    CylindricalShell s;
    s.centre = Eigen::Vector3d(0.01 * i, 0.0, 0.7);
    s.axis = Eigen::Vector3d::UnitX();
    s.radius = 0.03;
    shells.push_back(s);
  }
  CylindricalShell off = shells[0];
  off.axis = Eigen::Vector3d::UnitY();  // crosswise
  shells.push_back(off);
  const auto handles = GroupShells(shells, p);
  ASSERT_EQ(handles.size(), 1u);
  EXPECT_EQ(handles[0].members.size(), 4u);
  EXPECT_NEAR(handles[0].length, 0.03, 1e-9);
  EXPECT_GT(std::abs(handles[0].axis.x()), 0.999);
  p.min_shells = 5;
  EXPECT_TRUE(GroupShells(shells, p).empty());
}

QuadricHandlesPlanner TruthBoxQuadric(const std::string& name = "can") {
  QuadricHandlesConfig cfg;
  cfg.detector = "truth_box";
  cfg.detector_options.instance_ids = {{name, 1}};
  return QuadricHandlesPlanner(cfg);
}

TEST(QuadricHandlesPlanner, HandlesAcrossARayCastCylinder) {
  const double r = 0.035;
  const RgbdFrame f = LyingCylinder(r, 33);
  QuadricHandlesPlanner planner = TruthBoxQuadric();
  std::mt19937_64 rng(9);
  const PlanResult res = planner.Plan(f, "can", GripperSpec{}, rng);
  ASSERT_FALSE(res.handles.empty()) << res.reason;
  EXPECT_EQ(res.detected_shape, Shape::kUnknown);  // it does not classify
  ASSERT_GE(res.stage_seconds.size(), 4u);
  EXPECT_EQ(res.stage_seconds[0].first, "detector");
  const Eigen::Vector3d c(0.0, 0.0, r);
  for (const GraspHandle& h : res.handles) {
    EXPECT_EQ(h.planner, "quadric_handles");
    EXPECT_EQ(h.shape, Shape::kCylinder);
    EXPECT_NEAR(h.width, 2 * r, 0.3 * r);
    // Closing across the axis (y of B), TCP near the axis, approach not from below.
    EXPECT_LT(std::abs(h.closing().y()), 0.3);
    EXPECT_LT((h.position() - c).tail<2>().norm(), r + 0.01);
    EXPECT_LE(h.approach().z(), 0.31);
  }
  for (std::size_t i = 1; i < res.handles.size(); ++i)
    EXPECT_GE(res.handles[i - 1].score, res.handles[i].score);
}

TEST(QuadricHandlesPlanner, WideObjectsAndBadFramesGiveReasons) {
  // A cylinder wider than the aperture: no shell fits.
  {
    const double r = 0.07;
    const Eigen::Vector3d c(0.0, 0.0, r);
    const RgbdFrame f = RenderBin({SynthCylinder(c, {0, 1, 0}, r, 0.12)}, c, 34);
    QuadricHandlesPlanner planner = TruthBoxQuadric();
    std::mt19937_64 rng(1);
    const PlanResult res = planner.Plan(f, "can", GripperSpec{}, rng);
    EXPECT_TRUE(res.handles.empty());
    EXPECT_NE(res.reason.find("no shell"), std::string::npos) << res.reason;
  }
  QuadricHandlesPlanner planner = TruthBoxQuadric();
  std::mt19937_64 rng(2);
  // Empty frame.
  {
    RgbdFrame f;
    const PlanResult res = planner.Plan(f, "can", GripperSpec{}, rng);
    EXPECT_TRUE(res.handles.empty());
    EXPECT_NE(res.reason.find("no depth image"), std::string::npos) << res.reason;
  }
  // All-NaN depth (the target still in the mask): a reason, no crash.
  {
    RgbdFrame f = LyingCylinder(0.03, 35);
    f.depth.setTo(std::numeric_limits<float>::quiet_NaN());
    const PlanResult res = planner.Plan(f, "can", GripperSpec{}, rng);
    EXPECT_TRUE(res.handles.empty());
    EXPECT_NE(res.reason.find("pixel(s) with depth"), std::string::npos) << res.reason;
  }
  // A tiny frame whose intrinsics disagree.
  {
    RgbdFrame f;
    f.depth = cv::Mat(2, 2, CV_32FC1, cv::Scalar(0.7));
    f.rgb = cv::Mat(2, 2, CV_8UC3, cv::Scalar(0, 0, 0));
    const PlanResult res = planner.Plan(f, "can", GripperSpec{}, rng);
    EXPECT_TRUE(res.handles.empty());
    EXPECT_NE(res.reason.find("intrinsics"), std::string::npos) << res.reason;
  }
  // Unknown target: not detected.
  {
    const RgbdFrame f = LyingCylinder(0.03, 36);
    const PlanResult res = planner.Plan(f, "teapot", GripperSpec{}, rng);
    EXPECT_FALSE(res.target_detected);
    EXPECT_FALSE(res.reason.empty());
  }
  // A malformed frame is an InputError naming the camera.
  {
    RgbdFrame f = LyingCylinder(0.03, 37);
    f.depth.convertTo(f.depth, CV_16UC1);
    EXPECT_THROW(planner.Plan(f, "can", GripperSpec{}, rng), InputError);
  }
}

TEST(QuadricHandlesPlanner, BadParamsThrow) {
  QuadricHandlesConfig cfg;
  cfg.detector = "truth_box";
  cfg.detector_options.instance_ids = {{"can", 1}};
  cfg.shells.samples = 0;
  EXPECT_THROW(QuadricHandlesPlanner{cfg}, CheckError);
  cfg.shells = ShellParams{};
  cfg.detector = "histogram";  // no model file
  EXPECT_THROW(QuadricHandlesPlanner{cfg}, InputError);
  (void)kPi;
}

}  // namespace
}  // namespace pb
