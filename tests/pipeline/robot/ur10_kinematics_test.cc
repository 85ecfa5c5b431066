// UR10 kinematics: FK against the hand-computed home pose, IK cross-checked against FK.
#include "pipeline/robot/ur10_kinematics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "pipeline/core/check.h"

namespace pb {
namespace {

constexpr double kPi = std::numbers::pi;

// Rotation angle of R_a^T R_b, accurate near 0 (acos of the trace is not).
double RotationAngle(const Eigen::Matrix3d& R_a, const Eigen::Matrix3d& R_b) {
  const Eigen::Matrix3d R = R_a.transpose() * R_b;
  const Eigen::Vector3d v(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  return std::atan2(0.5 * v.norm(), 0.5 * (R.trace() - 1.0));
}

double MaxWrappedDiff(const Ur10Joints& a, const Ur10Joints& b) {
  double m = 0.0;
  for (int j = 0; j < 6; ++j) m = std::max(m, std::abs(std::remainder(a[j] - b[j], 2 * kPi)));
  return m;
}

// Random configurations away from the wrist and elbow-straight singularities.
Ur10Joints RandomRegularJoints(std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  while (true) {
    Ur10Joints q;
    for (int j = 0; j < 6; ++j) q[j] = u(rng);
    if (std::abs(std::sin(q[4])) >= 1e-3 && std::abs(std::sin(q[2])) >= 1e-3) return q;
  }
}

TEST(Ur10KinematicsTest, HomePoseMatchesHandComputedDhChain) {
  // q = 0: x stays along x_B through the shoulder/elbow links (a2 + a3), d4 and d6 point
  // along -y_B, d5 along -z_B; R_BF = Rx(pi/2), i.e. x_F = x_B, y_F = z_B, z_F = -y_B.
  const Eigen::Isometry3d X_BF = Ur10Fk(Ur10Joints::Zero());
  EXPECT_NEAR(X_BF.translation().x(), -1.1843, 1e-12);
  EXPECT_NEAR(X_BF.translation().y(), -0.256141, 1e-12);
  EXPECT_NEAR(X_BF.translation().z(), 0.0116, 1e-12);
  Eigen::Matrix3d R_expected;
  R_expected << 1, 0, 0,  //
      0, 0, -1,           //
      0, 1, 0;
  EXPECT_LT((X_BF.linear() - R_expected).norm(), 1e-12) << X_BF.linear();

  const auto frames = Ur10FrameChain(Ur10Joints::Zero());
  EXPECT_TRUE(frames[0].isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_LT((frames[1].translation() - Eigen::Vector3d(0, 0, 0.1273)).norm(), 1e-12);
  EXPECT_LT((frames[3].translation() - Eigen::Vector3d(-1.1843, 0, 0.1273)).norm(), 1e-12);
  EXPECT_LT((frames[5].translation() - Eigen::Vector3d(-1.1843, -0.163941, 0.0116)).norm(), 1e-12);
  EXPECT_EQ((frames[6].matrix() - X_BF.matrix()).norm(), 0.0);  // same computation: exact
}

TEST(Ur10KinematicsTest, RoundTripOnRandomConfigurations) {
  std::mt19937_64 rng(20240611);
  int missing = 0, bad_pose = 0, outside = 0;
  constexpr int kTrials = 10000;
  for (int t = 0; t < kTrials; ++t) {
    const Ur10Joints q = RandomRegularJoints(rng, -kPi, kPi);
    const Eigen::Isometry3d X_BF = Ur10Fk(q);
    const auto sols = Ur10IkAll(X_BF);
    ASSERT_LE(sols.size(), 8u);
    bool found = false;
    for (const Ur10Joints& s : sols) {
      const Eigen::Isometry3d X = Ur10Fk(s);
      const double dp = (X.translation() - X_BF.translation()).norm();
      const double dr = RotationAngle(X.linear(), X_BF.linear());
      if (!(dp < 1e-6 && dr < 1e-6)) {
        if (++bad_pose <= 3) ADD_FAILURE() << "q = " << q.transpose() << " sol " << s.transpose()
                                           << " dp " << dp << " dr " << dr;
      }
      // Default +-2 pi limits: every joint takes the representative closest to 0.
      if (!((s.array().abs() <= kPi + 1e-12).all())) ++outside;
      if (MaxWrappedDiff(s, q) < 1e-6) found = true;
    }
    if (!found && ++missing <= 3) {
      ADD_FAILURE() << "q = " << q.transpose() << " not among " << sols.size() << " solutions";
    }
  }
  EXPECT_EQ(missing, 0);
  EXPECT_EQ(bad_pose, 0);
  EXPECT_EQ(outside, 0);
}

TEST(Ur10KinematicsTest, GenericPoseHasEightDistinctSolutions) {
  Ur10Joints q;
  q << 0.3, -1.2, 1.4, -1.0, 1.2, 0.5;
  const auto sols = Ur10IkAll(Ur10Fk(q));
  ASSERT_EQ(sols.size(), 8u);
  for (size_t i = 0; i < sols.size(); ++i) {
    for (size_t k = i + 1; k < sols.size(); ++k) EXPECT_GT(MaxWrappedDiff(sols[i], sols[k]), 1e-3);
  }
}

TEST(Ur10KinematicsTest, NearestReturnsReferenceItself) {
  std::mt19937_64 rng(7);
  for (int t = 0; t < 200; ++t) {
    // Beyond +-pi as well: the nearest call must pick the matching 2 pi-equivalent.
    const Ur10Joints q = RandomRegularJoints(rng, -2 * kPi, 2 * kPi);
    const auto s = Ur10IkNearest(Ur10Fk(q), q);
    ASSERT_TRUE(s.has_value()) << q.transpose();
    EXPECT_LT((*s - q).cwiseAbs().maxCoeff(), 1e-8) << q.transpose() << "\n" << s->transpose();
  }
}

TEST(Ur10KinematicsTest, NearestPrefersCloseBranch) {
  Ur10Joints q;
  q << 0.3, -1.2, 1.4, -1.0, 1.2, 0.5;
  Ur10Joints q_ref = q;
  q_ref[2] += 0.05;  // a little off: still nearest to the same branch
  const auto s = Ur10IkNearest(Ur10Fk(q), q_ref);
  ASSERT_TRUE(s.has_value());
  EXPECT_LT((*s - q).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(Ur10KinematicsTest, UnreachablePoseGivesNothing) {
  Eigen::Isometry3d X_BF = Eigen::Isometry3d::Identity();
  X_BF.translation() << 2.0, 0.0, 0.0;
  EXPECT_TRUE(Ur10IkAll(X_BF).empty());
  EXPECT_FALSE(Ur10IkNearest(X_BF, Ur10Joints::Zero()).has_value());

  // Wrist centre on the base axis: closer than d4 to it, never reachable.
  X_BF.translation() << 0.0, 0.0, 0.5;
  EXPECT_TRUE(Ur10IkAll(X_BF).empty());
}

TEST(Ur10KinematicsTest, WristSingularityStillSolves) {
  Ur10Joints q;
  q << 0.4, -1.0, 1.2, -0.7, 0.0, 0.3;
  const Eigen::Isometry3d X_BF = Ur10Fk(q);
  const auto sols = Ur10IkAll(X_BF);
  ASSERT_FALSE(sols.empty());
  int singular = 0;
  for (const Ur10Joints& s : sols) {
    const Eigen::Isometry3d X = Ur10Fk(s);
    EXPECT_LT((X.translation() - X_BF.translation()).norm(), 1e-6);
    EXPECT_LT(RotationAngle(X.linear(), X_BF.linear()), 1e-6);
    // The other shoulder branch sees a regular wrist; this one has q5 snapped to 0 and the
    // self-motion of (q2, q3, q4, q6) fixed by q6 = 0.
    if (std::abs(std::sin(s[4])) < 1e-9) {
      ++singular;
      EXPECT_EQ(s[4], 0.0);
      EXPECT_EQ(s[5], 0.0) << "q6 = 0 at the wrist singularity";
      EXPECT_LT(std::abs(s[0] - q[0]), 1e-9);
    }
  }
  EXPECT_EQ(singular, 2);  // elbow up and down; the two q5 signs coincide
  // The nearest call keeps q6 from the reference and so recovers q exactly.
  const auto s = Ur10IkNearest(X_BF, q);
  ASSERT_TRUE(s.has_value());
  EXPECT_LT((*s - q).cwiseAbs().maxCoeff(), 1e-8) << s->transpose();
}

TEST(Ur10KinematicsTest, WristSingularityFallsBackWhenQ6ZeroIsOutOfReach) {
  // Here q6 = 0 would move the elbow's target point out of reach on this shoulder branch.
  Ur10Joints q;
  q << -1.2, -3.0, 0.8, -0.3, 0.0, 1.6;
  const Eigen::Isometry3d X_BF = Ur10Fk(q);
  int singular = 0;
  for (const Ur10Joints& s : Ur10IkAll(X_BF)) {
    EXPECT_LT((Ur10Fk(s).translation() - X_BF.translation()).norm(), 1e-6);
    EXPECT_LT(RotationAngle(Ur10Fk(s).linear(), X_BF.linear()), 1e-6);
    if (std::abs(s[0] - q[0]) < 1e-9) {
      ++singular;
      EXPECT_EQ(s[4], 0.0);
      EXPECT_NE(s[5], 0.0);
    }
  }
  EXPECT_GE(singular, 1);
  const auto s = Ur10IkNearest(X_BF, q);
  ASSERT_TRUE(s.has_value());
  EXPECT_LT((*s - q).cwiseAbs().maxCoeff(), 1e-8) << s->transpose();
}

TEST(Ur10KinematicsTest, ElbowStraightGivesNoDuplicates) {
  Ur10Joints q;
  q << -0.5, -0.8, 0.0, 0.6, 1.1, -2.0;
  const Eigen::Isometry3d X_BF = Ur10Fk(q);
  const auto sols = Ur10IkAll(X_BF);
  ASSERT_FALSE(sols.empty());
  bool found = false;
  for (size_t i = 0; i < sols.size(); ++i) {
    EXPECT_LT((Ur10Fk(sols[i]).translation() - X_BF.translation()).norm(), 1e-6);
    if (MaxWrappedDiff(sols[i], q) < 1e-6) found = true;
    for (size_t k = i + 1; k < sols.size(); ++k) EXPECT_GT(MaxWrappedDiff(sols[i], sols[k]), 1e-7);
  }
  EXPECT_TRUE(found);
  EXPECT_LT(sols.size(), 8u);
}

TEST(Ur10KinematicsTest, CustomLimitsChooseRepresentativesInside) {
  Ur10JointLimits lim;
  lim.lower.setZero();
  lim.upper.setConstant(2 * kPi);
  Ur10Joints q;
  q << 0.3, -1.2, 1.4, -1.0, 1.2, 0.5;
  const Eigen::Isometry3d X_BF = Ur10Fk(q);
  const auto sols = Ur10IkAll(X_BF, lim);
  ASSERT_EQ(sols.size(), 8u);
  bool found = false;
  for (const Ur10Joints& s : sols) {
    EXPECT_TRUE((s.array() >= 0.0).all() && (s.array() <= 2 * kPi).all()) << s.transpose();
    if (MaxWrappedDiff(s, q) < 1e-6) found = true;
  }
  EXPECT_TRUE(found);

  // A base joint pinned far from every solution's q1 rules them all out.
  Ur10JointLimits pinned;
  pinned.lower[0] = pinned.upper[0] = 2.5;
  EXPECT_TRUE(Ur10IkAll(X_BF, pinned).empty());
  EXPECT_FALSE(Ur10IkNearest(X_BF, q, pinned).has_value());
}

TEST(Ur10KinematicsTest, BadInputThrows) {
  Eigen::Isometry3d X_BF = Ur10Fk(Ur10Joints::Zero());
  Eigen::Isometry3d scaled = X_BF;
  scaled.linear() *= 1.1;
  EXPECT_THROW(Ur10IkAll(scaled), CheckError);
  Eigen::Isometry3d nan = X_BF;
  nan.translation().x() = std::nan("");
  EXPECT_THROW(Ur10IkAll(nan), CheckError);
  Ur10JointLimits inverted;
  inverted.lower[2] = 1.0;
  inverted.upper[2] = -1.0;
  EXPECT_THROW(Ur10IkAll(X_BF, inverted), CheckError);
  Ur10Dh bent;
  bent.a[3] = 0.01;
  EXPECT_THROW(Ur10IkAll(X_BF, {}, bent), CheckError);
}

}  // namespace
}  // namespace pb
