// Taubin quadric fit and the segment curvature attribute on sampled analytic surfaces.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pipeline/perception/taubin.h"

namespace pb {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Points of a spherical cap (half-angle cap_rad around +z... as the camera sees it) of radius r,
// centred at c, with radial Gaussian noise.
std::vector<Eigen::Vector3f> SphereCap(double r, const Eigen::Vector3d& c, double cap_rad,
                                       double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 3000; ++i) {
    const double ct = 1.0 - uni(rng) * (1.0 - std::cos(cap_rad));
    const double st = std::sqrt(1 - ct * ct), ph = 2 * kPi * uni(rng);
    const Eigen::Vector3d n(st * std::cos(ph), st * std::sin(ph), -ct);  // facing -z
    pts.push_back((c + (r + sigma * g(rng)) * n).cast<float>());
  }
  return pts;
}

// The front half (facing -z) of a cylinder of radius r with axis `axis` through c.
std::vector<Eigen::Vector3f> CylinderPatch(double r, double length, const Eigen::Vector3d& c,
                                           const Eigen::Vector3d& axis, double half_angle,
                                           double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const Eigen::Vector3d a = axis.normalized();
  const Eigen::Vector3d e1 = (Eigen::Vector3d(0, 0, -1) + a.z() * a).normalized();
  const Eigen::Vector3d e2 = a.cross(e1);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 3000; ++i) {
    const double th = half_angle * uni(rng), s = 0.5 * length * uni(rng);
    const Eigen::Vector3d n = std::cos(th) * e1 + std::sin(th) * e2;
    pts.push_back((c + s * a + (r + sigma * g(rng)) * n).cast<float>());
  }
  return pts;
}

TEST(PerceptionGeometryTaubin, SphereRadiusWithin5Percent) {
  int seed = 1;
  for (double r : {0.02, 0.03, 0.05, 0.08}) {
    const auto pts = SphereCap(r, {0.05, -0.02, 0.7}, 1.1, 0.0003, static_cast<std::uint64_t>(seed++));
    const SegmentCurvature k = EstimateSegmentCurvature(pts);
    ASSERT_TRUE(k.ok()) << k.reason;
    EXPECT_NEAR(k.radius, r, 0.05 * r) << "sphere r = " << r;
    // Both principal curvatures of a sphere are 1 / r.
    EXPECT_NEAR(k.median_min_curvature, 1.0 / r, 0.1 / r) << "sphere r = " << r;
  }
}

TEST(PerceptionGeometryTaubin, CylinderRadiusWithin5Percent) {
  int seed = 10;
  for (double r : {0.02, 0.03, 0.045, 0.06}) {
    for (const Eigen::Vector3d& axis : {Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(1, 0.3, 0.2)}) {
      const auto pts = CylinderPatch(r, 0.10, {0.0, 0.03, 0.65}, axis, 1.2, 0.0003,
                                     static_cast<std::uint64_t>(seed++));
      const SegmentCurvature k = EstimateSegmentCurvature(pts);
      ASSERT_TRUE(k.ok()) << k.reason;
      EXPECT_NEAR(k.radius, r, 0.05 * r) << "cylinder r = " << r;
      // The curvature along the axis is zero.
      EXPECT_LT(k.median_min_curvature, 0.15 / r) << "cylinder r = " << r;
    }
  }
}

TEST(PerceptionGeometryTaubin, PlaneHasLargeRadius) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 0.0005);
  std::uniform_real_distribution<double> uni(-0.04, 0.04);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 2000; ++i)
    pts.emplace_back(static_cast<float>(uni(rng)), static_cast<float>(uni(rng) + 0.2 * uni(rng)),
                     static_cast<float>(0.7 + g(rng)));
  const SegmentCurvature k = EstimateSegmentCurvature(pts);
  ASSERT_TRUE(k.ok()) << k.reason;
  EXPECT_GT(k.radius, 0.3);
}

TEST(PerceptionGeometryTaubin, DegenerateInputsGiveReasons) {
  std::vector<Eigen::Vector3f> few(5, Eigen::Vector3f(0, 0, 1));
  EXPECT_NE(FitTaubinQuadric(few).reason.find("too few"), std::string::npos);
  std::vector<Eigen::Vector3f> same(50, Eigen::Vector3f(0.1f, 0.2f, 1.0f));
  EXPECT_NE(FitTaubinQuadric(same).reason.find("coincide"), std::string::npos);
  std::vector<Eigen::Vector3f> line;
  for (int i = 0; i < 50; ++i) line.emplace_back(0.01f * i, 0.02f * i, 1.0f);
  EXPECT_NE(FitTaubinQuadric(line).reason.find("collinear"), std::string::npos);
  std::vector<Eigen::Vector3f> nan(50, Eigen::Vector3f::Constant(std::nanf("")));
  EXPECT_NE(EstimateSegmentCurvature(nan).reason.find("too few"), std::string::npos);
}

TEST(PerceptionGeometryTaubin, FitPassesThroughPoints) {
  const auto pts = SphereCap(0.04, {0, 0, 0.6}, 1.0, 0.0, 5);
  const TaubinFitResult fit = FitTaubinQuadric(pts);
  ASSERT_TRUE(fit.ok());
  for (int i = 0; i < 3000; i += 97) {
    const Eigen::Vector3d p = pts[static_cast<std::size_t>(i)].cast<double>();
    EXPECT_LT((fit.quadric.Project(p) - p).norm(), 1e-5);
  }
}

}  // namespace
}  // namespace pb
