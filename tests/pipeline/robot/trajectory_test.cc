// Joint trajectories: limits checked on 1 ms samples, and by finite differences of the
// positions alone, so that Velocity()/Acceleration() cannot hide a violation; Cartesian lines
// checked through FK against the line they promise.
#include "pipeline/robot/trajectory.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <numbers>
#include <random>

#include "pipeline/core/check.h"
#include "pipeline/core/pose.h"

namespace pb {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDt = 1e-3;          // s, sampling of all checks
constexpr double kLimitSlack = 1e-6;  // relative, on velocity and acceleration limits

// Times 0, dt, 2 dt, ... and the end.
std::vector<double> SampleTimes(const JointTrajectory& traj, double dt = kDt) {
  std::vector<double> t;
  for (long k = 0; k * dt < traj.duration(); ++k) t.push_back(k * dt);
  t.push_back(traj.duration());
  return t;
}

Ur10Joints ScaledVelocity(const TrajectoryLimits& lim) {
  return lim.speed_scale * lim.max_velocity;
}
Ur10Joints ScaledAcceleration(const TrajectoryLimits& lim) {
  return lim.speed_scale * lim.speed_scale * lim.max_acceleration;
}

// What the 1 ms samples showed: peak |v| / limit and |a| / limit over all joints, and how
// many samples strictly inside (0, duration) had no joint at either limit.
struct LimitStats {
  double peak_velocity_ratio = 0.0;
  double peak_acceleration_ratio = 0.0;
  int unsaturated_samples = 0;
};

// Every check that holds for any trajectory the planners return under lim.
LimitStats ExpectWithinLimits(const JointTrajectory& traj, const TrajectoryLimits& lim) {
  LimitStats stats;
  EXPECT_FALSE(traj.empty());
  if (traj.empty()) return stats;
  const Ur10Joints v_max = ScaledVelocity(lim);
  const Ur10Joints a_max = ScaledAcceleration(lim);
  const std::vector<double> ts = SampleTimes(traj);
  // At rest at both ends and outside [0, duration].
  for (const double t : {-1.0, 0.0, traj.duration(), traj.duration() + 1.0}) {
    EXPECT_EQ(traj.Velocity(t).cwiseAbs().maxCoeff(), 0.0) << "t = " << t;
  }
  for (const double t : {-1.0, traj.duration() + 1.0}) {
    EXPECT_EQ(traj.Acceleration(t).cwiseAbs().maxCoeff(), 0.0) << "t = " << t;
  }
  EXPECT_EQ(traj.Position(-1.0), traj.start());
  EXPECT_EQ(traj.Position(traj.duration() + 1.0), traj.end());

  int failures = 0;  // stop reporting after a few, not after the first
  const auto fail = [&](bool bad) { return bad && ++failures <= 5; };
  std::vector<Ur10Joints> p(ts.size());
  for (size_t k = 0; k < ts.size(); ++k) {
    const double t = ts[k];
    p[k] = traj.Position(t);
    const Ur10Joints v = traj.Velocity(t), a = traj.Acceleration(t);
    const double rv = (v.cwiseAbs().array() / v_max.array()).maxCoeff();
    const double ra = (a.cwiseAbs().array() / a_max.array()).maxCoeff();
    stats.peak_velocity_ratio = std::max(stats.peak_velocity_ratio, rv);
    stats.peak_acceleration_ratio = std::max(stats.peak_acceleration_ratio, ra);
    if (t > 0.0 && t < traj.duration() && std::max(rv, ra) < 1.0 - 1e-6) {
      ++stats.unsaturated_samples;
    }
    for (int j = 0; j < 6; ++j) {
      if (fail(!(p[k][j] >= lim.position.lower[j] && p[k][j] <= lim.position.upper[j]))) {
        ADD_FAILURE() << "t = " << t << " joint " << j + 1 << " at " << p[k][j];
      }
      if (fail(!(std::abs(v[j]) <= v_max[j] * (1 + kLimitSlack)))) {
        ADD_FAILURE() << "t = " << t << " joint " << j + 1 << " velocity " << v[j];
      }
      if (fail(!(std::abs(a[j]) <= a_max[j] * (1 + kLimitSlack)))) {
        ADD_FAILURE() << "t = " << t << " joint " << j + 1 << " acceleration " << a[j];
      }
    }
  }
  // From positions alone: a mean velocity over a step is bounded by the peak velocity, a
  // second difference by the peak acceleration (plus round-off of positions ~1e-15 rad).
  for (size_t k = 1; k < ts.size(); ++k) {
    const double h = ts[k] - ts[k - 1];
    if (h < 1e-6) continue;  // the end, just after the last grid point
    const Ur10Joints v_fd = (p[k] - p[k - 1]) / h;
    for (int j = 0; j < 6; ++j) {
      if (fail(!(std::abs(v_fd[j]) <= v_max[j] * (1 + kLimitSlack)))) {
        ADD_FAILURE() << "t = " << ts[k] << " joint " << j + 1 << " mean velocity " << v_fd[j];
      }
    }
    if (k + 1 < ts.size() && std::abs((ts[k + 1] - ts[k]) - h) < 1e-12) {
      const Ur10Joints a_fd = (p[k + 1] - 2 * p[k] + p[k - 1]) / (h * h);
      for (int j = 0; j < 6; ++j) {
        if (fail(!(std::abs(a_fd[j]) <= a_max[j] * (1 + kLimitSlack) + 1e-7))) {
          ADD_FAILURE() << "t = " << ts[k] << " joint " << j + 1 << " second difference "
                        << a_fd[j];
        }
      }
    }
  }
  // Velocity() and Acceleration() are the derivatives: central differences with a tiny h at
  // every 7th sample (enough to catch a wrong formula; all of them would slow debug builds),
  // skipping the instants where the acceleration switches within +-h.
  const double h = 1e-6;
  int skipped = 0;
  for (size_t k = 0; k < ts.size(); k += 7) {
    const double t = ts[k];
    if (t < h || t > traj.duration() - h) continue;
    const Ur10Joints v_cd = (traj.Position(t + h) - traj.Position(t - h)) / (2 * h);
    if (fail((v_cd - traj.Velocity(t)).cwiseAbs().maxCoeff() > 1e-5)) {
      ADD_FAILURE() << "t = " << t << " Velocity() = " << traj.Velocity(t).transpose()
                    << ", central difference " << v_cd.transpose();
    }
    if ((traj.Acceleration(t + h) - traj.Acceleration(t - h)).cwiseAbs().maxCoeff() > 1e-3) {
      ++skipped;
      continue;
    }
    const Ur10Joints a_cd = (traj.Velocity(t + h) - traj.Velocity(t - h)) / (2 * h);
    if (fail((a_cd - traj.Acceleration(t)).cwiseAbs().maxCoeff() > 1e-4)) {
      ADD_FAILURE() << "t = " << t << " Acceleration() = " << traj.Acceleration(t).transpose()
                    << ", central difference " << a_cd.transpose();
    }
  }
  EXPECT_LE(skipped, 8) << "the acceleration jumps more often than the 4 ramp switches";
  return stats;
}

Ur10Joints RandomJoints(std::mt19937_64& rng, const Ur10JointLimits& lim) {
  Ur10Joints q;
  for (int j = 0; j < 6; ++j)
    q[j] = std::uniform_real_distribution<double>(lim.lower[j], lim.upper[j])(rng);
  return q;
}

// A comfortable pose: the flange points down in front of the base, elbow well bent.
Ur10Joints ComfortableJoints() {
  Ur10Joints q;
  q << kPi, -1.9, 1.9, -1.6, -kPi / 2, 0.0;
  return q;
}

TEST(JointMoveTest, RandomMovesRespectLimitsAndSaturateOne) {
  std::mt19937_64 rng(20240611);
  TrajectoryLimits lim;
  lim.position.lower[2] = -kPi;  // the narrowed elbow, so limits differ per joint
  lim.position.upper[2] = kPi;
  Ur10Joints from = RandomJoints(rng, lim.position);
  for (int trial = 0; trial < 200; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const Ur10Joints to = RandomJoints(rng, lim.position);
    const JointTrajectory traj = PlanJointMove(from, to, lim);
    const LimitStats stats = ExpectWithinLimits(traj, lim);
    EXPECT_EQ(traj.Position(0.0), from);
    EXPECT_EQ(traj.Position(traj.duration()), to);  // exactly, not approximately
    EXPECT_EQ(traj.end(), to);
    // On the straight joint line: each joint stays between its endpoints.
    for (const double t : SampleTimes(traj, 0.01)) {
      const Ur10Joints q = traj.Position(t);
      for (int j = 0; j < 6; ++j) {
        EXPECT_GE(q[j], std::min(from[j], to[j]) - 1e-12);
        EXPECT_LE(q[j], std::max(from[j], to[j]) + 1e-12);
      }
    }
    // Time-optimal for the synchronised profile: at every instant some joint is at its
    // acceleration limit (ramps) or its velocity limit (cruise); a slack profile fails this.
    // (One sample may fall on the peak of a triangular profile.)
    EXPECT_LE(stats.unsaturated_samples, 1) << "duration " << traj.duration();
    // And no faster than physics allows for the slowest joint on its own.
    for (int j = 0; j < 6; ++j) {
      const double d = std::abs(to[j] - from[j]), v = lim.max_velocity[j],
                   a = lim.max_acceleration[j];
      const double t_min = d * a >= v * v ? d / v + v / a : 2 * std::sqrt(d / a);
      EXPECT_GE(traj.duration(), t_min * (1 - 1e-12)) << "joint " << j + 1;
    }
    from = to;
  }
}

TEST(JointMoveTest, SpeedScaleSlowsDownOnTheSamePath) {
  const Ur10Joints from = ComfortableJoints();
  Ur10Joints to = from;
  to << 1.0, -1.0, 0.5, -2.0, -1.0, 2.0;
  TrajectoryLimits half;
  half.speed_scale = 0.5;
  const JointTrajectory fast = PlanJointMove(from, to);
  const JointTrajectory slow = PlanJointMove(from, to, half);
  ExpectWithinLimits(slow, half);
  // Velocity halves and acceleration quarters: exactly twice as long, same path.
  EXPECT_NEAR(slow.duration(), 2.0 * fast.duration(), 1e-12 * fast.duration());
  EXPECT_GT(slow.duration(), fast.duration());
  for (const double f : {0.1, 0.3, 0.5, 0.9}) {
    EXPECT_LT((slow.Position(f * slow.duration()) - fast.Position(f * fast.duration())).norm(),
              1e-12);
  }
}

TEST(JointMoveTest, SameConfigurationAndBadInput) {
  const Ur10Joints q = ComfortableJoints();
  const JointTrajectory hold = PlanJointMove(q, q);
  EXPECT_FALSE(hold.empty());
  EXPECT_EQ(hold.duration(), 0.0);
  EXPECT_EQ(hold.Position(0.3), q);
  EXPECT_EQ(hold.Velocity(0.0), Ur10Joints::Zero());

  Ur10Joints outside = q;
  outside[1] = 7.0;  // beyond +2 pi
  EXPECT_THROW(PlanJointMove(q, outside), CheckError);
  EXPECT_THROW(PlanJointMove(outside, q), CheckError);
  Ur10Joints nan = q;
  nan[3] = std::nan("");
  EXPECT_THROW(PlanJointMove(q, nan), CheckError);
  TrajectoryLimits bad;
  bad.speed_scale = 0.0;
  EXPECT_THROW(PlanJointMove(q, Ur10Joints::Zero(), bad), CheckError);
  bad = {};
  bad.max_acceleration[0] = -1.0;
  EXPECT_THROW(PlanJointMove(q, Ur10Joints::Zero(), bad), CheckError);
}

// Rotation angle between two rotations.
double AngleBetween(const Eigen::Matrix3d& R_a, const Eigen::Matrix3d& R_b) {
  return Eigen::AngleAxisd(R_a.transpose() * R_b).angle();
}

// A straight line of the given length along dir with a 15 deg turn of the flange.
Eigen::Isometry3d LineGoal(const Ur10Joints& q_start, double length,
                           const Eigen::Vector3d& dir = Eigen::Vector3d(1.0, -1.0, 1.0)) {
  const Eigen::Isometry3d X0 = Ur10Fk(q_start);
  Eigen::Isometry3d goal = X0;
  goal.translation() += length * dir.normalized();
  goal.linear() = Eigen::AngleAxisd(15.0 * kPi / 180.0, Eigen::Vector3d(0.3, 1.0, 0.2).normalized())
                      .toRotationMatrix() *
                  X0.linear();
  return goal;
}

TEST(CartesianLineTest, FollowsTheLineWithinJointAndCartesianLimits) {
  const Ur10Joints q0 = ComfortableJoints();
  const Eigen::Isometry3d X0 = Ur10Fk(q0);
  const Eigen::Isometry3d goal = LineGoal(q0, 0.2);
  const TrajectoryLimits lim;
  const CartesianLimits cart;
  const CartesianPlan plan = PlanCartesianLine(q0, goal, lim, cart);
  ASSERT_TRUE(plan.ok) << plan.reason;
  EXPECT_TRUE(plan.reason.empty());
  const JointTrajectory& traj = plan.trajectory;
  EXPECT_EQ(traj.start(), q0);
  EXPECT_LT((Ur10Fk(traj.end()).matrix() - goal.matrix()).norm(), 1e-9);
  ExpectWithinLimits(traj, lim);

  const Eigen::Vector3d p0 = X0.translation(), p1 = goal.translation();
  const Eigen::Quaterniond quat0(X0.linear()), quat1(goal.linear());
  const std::vector<double> ts = SampleTimes(traj);
  double max_off_line = 0, max_off_angle = 0, max_speed = 0, prev_u = 0;
  Eigen::Vector3d p_prev = p0, v_prev = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < ts.size(); ++k) {
    const Eigen::Isometry3d X = Ur10Fk(traj.Position(ts[k]));
    const Eigen::Vector3d p = X.translation();
    // Where along the line the flange is, from its position; orientation must match there.
    const double u = (p - p0).dot(p1 - p0) / (p1 - p0).squaredNorm();
    EXPECT_GE(u, prev_u - 1e-9) << "the flange moves backwards at t = " << ts[k];
    prev_u = u;
    max_off_line = std::max(max_off_line, (p - (p0 + u * (p1 - p0))).norm());
    max_off_angle =
        std::max(max_off_angle, AngleBetween(X.linear(), quat0.slerp(u, quat1).toRotationMatrix()));
    if (k > 0 && ts[k] - ts[k - 1] > 1e-6) {
      const Eigen::Vector3d v = (p - p_prev) / (ts[k] - ts[k - 1]);
      max_speed = std::max(max_speed, v.norm());
      EXPECT_LE(v.norm(), cart.max_speed * (1 + 1e-3)) << "t = " << ts[k];
      if (k > 1 && std::abs((ts[k] - ts[k - 1]) - kDt) < 1e-12) {
        EXPECT_LE((v - v_prev).norm() / kDt, cart.max_acceleration * (1 + 1e-3)) << "t = " << ts[k];
      }
      v_prev = v;
    }
    p_prev = p;
  }
  // Between IK samples the joints follow a cubic spline; the flange stays this close to the
  // line (the planner guarantees 1e-4 m / 1e-3 rad at the interval midpoints; the default
  // 5 mm sampling gives ~1e-8 m).
  EXPECT_LT(max_off_line, 1e-6);
  EXPECT_LT(max_off_angle, 1e-5);
  EXPECT_GE(prev_u, 1.0 - 1e-9);
  // Joint limits do not bind on this line, so the flange reaches its Cartesian speed limit
  // (the joint-limit margin must not make it needlessly slow).
  EXPECT_GE(max_speed, 0.95 * cart.max_speed);

  TrajectoryLimits half;
  half.speed_scale = 0.5;
  const CartesianPlan slow = PlanCartesianLine(q0, goal, half, cart);
  ASSERT_TRUE(slow.ok) << slow.reason;
  EXPECT_GT(slow.trajectory.duration(), 1.5 * traj.duration());
  ExpectWithinLimits(slow.trajectory, half);
}

TEST(CartesianLineTest, JointLimitsBindWhenCartesianLimitsAreLoose) {
  // With a 10 m/s, 100 m/s^2 flange allowance the joints' own limits must take over, and be
  // used (a single timing law on the path cannot saturate every joint, but this line's
  // limiting joint gets close to its acceleration limit).
  const Ur10Joints q0 = ComfortableJoints();
  CartesianLimits loose;
  loose.max_speed = 10.0;
  loose.max_acceleration = 100.0;
  const Eigen::Isometry3d goal = LineGoal(q0, 0.3, Eigen::Vector3d(0.0, -1.0, 0.0));
  const TrajectoryLimits lim;
  const CartesianPlan plan = PlanCartesianLine(q0, goal, lim, loose);
  ASSERT_TRUE(plan.ok) << plan.reason;
  EXPECT_GT(ExpectWithinLimits(plan.trajectory, lim).peak_acceleration_ratio, 0.9)
      << "acceleration limits used too timidly";

  // Slow joints: now the velocity limit binds during the cruise.
  TrajectoryLimits slow;
  slow.max_velocity.setConstant(0.2);
  const CartesianPlan crawl = PlanCartesianLine(q0, goal, slow, loose);
  ASSERT_TRUE(crawl.ok) << crawl.reason;
  EXPECT_GT(ExpectWithinLimits(crawl.trajectory, slow).peak_velocity_ratio, 0.95)
      << "velocity limits used too timidly";
}

TEST(CartesianLineTest, PlansA30CmLineQuickly) {
  const Ur10Joints q0 = ComfortableJoints();
  const Eigen::Isometry3d goal = LineGoal(q0, 0.3);
  constexpr int kRuns = 20;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < kRuns; ++i) ASSERT_TRUE(PlanCartesianLine(q0, goal).ok);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() /
      kRuns;
  RecordProperty("plan_30cm_line_ms", std::to_string(ms));
  // ~0.5 ms in a release build, ~50 ms unoptimised; only catches gross regressions.
  EXPECT_LT(ms, 250.0);
}

TEST(CartesianLineTest, UnreachableGoalFailsWithIkReason) {
  const Ur10Joints q0 = ComfortableJoints();
  Eigen::Isometry3d goal = Ur10Fk(q0);
  goal.translation() += Eigen::Vector3d(2.0, 0.0, 0.0);
  CartesianPlan plan;
  ASSERT_NO_THROW(plan = PlanCartesianLine(q0, goal));
  EXPECT_FALSE(plan.ok);
  EXPECT_NE(plan.reason.find("IK"), std::string::npos) << plan.reason;
  EXPECT_TRUE(plan.trajectory.empty());
}

TEST(CartesianLineTest, PassingTheShoulderSingularityFailsWithJumpReason) {
  // A 1 m line across the front of the base whose wrist centre passes 11 cm from the base
  // z axis, inside the d4 = 16 cm cylinder where the shoulder cannot follow: q1 whips round
  // before the IK runs out.
  const Ur10Joints q0 = ComfortableJoints();
  Eigen::Isometry3d goal = Ur10Fk(q0);
  goal.translation() += Eigen::Vector3d(-0.98, -0.05, 0.0);
  const CartesianPlan plan = PlanCartesianLine(q0, goal);
  EXPECT_FALSE(plan.ok);
  EXPECT_NE(plan.reason.find("joint 1 jumps"), std::string::npos) << plan.reason;
  EXPECT_NE(plan.reason.find("shoulder"), std::string::npos) << plan.reason;
}

TEST(CartesianLineTest, PassingTheWristSingularityFailsWithJumpReason) {
  // q5 = 1 mrad from the wrist singularity (q5 = 0). There, with q4 = 0, the one twist the
  // arm cannot produce is a rotation about the base x axis (the left null vector of the
  // Jacobian), so a line turning about x through this pose forces a wrist flip of ~1.5 rad.
  Ur10Joints q_mid;
  q_mid << kPi, -1.9, 1.9, 0.0, 1e-3, 0.0;
  const Eigen::Isometry3d X_mid = Ur10Fk(q_mid);
  const Eigen::Vector3d d(0.1, 0.0, 0.0);
  Eigen::Isometry3d start = X_mid, goal = X_mid;
  start.translation() -= d;
  goal.translation() += d;
  start.linear() =
      Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitX()).toRotationMatrix() * X_mid.linear();
  goal.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).toRotationMatrix() * X_mid.linear();
  const std::optional<Ur10Joints> q_start = Ur10IkNearest(start, q_mid);
  ASSERT_TRUE(q_start.has_value());
  const CartesianPlan plan = PlanCartesianLine(*q_start, goal);
  EXPECT_FALSE(plan.ok);
  EXPECT_NE(plan.reason.find("jumps"), std::string::npos) << plan.reason;
  EXPECT_NE(plan.reason.find("wrist singularity"), std::string::npos) << plan.reason;

  // The same line through a pose with q5 = 0.5 rad plans fine: the failure is the
  // singularity, not the line.
  Ur10Joints q_far = q_mid;
  q_far[4] = 0.5;
  const Eigen::Isometry3d X_far = Ur10Fk(q_far);
  start.linear() =
      Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitX()).toRotationMatrix() * X_far.linear();
  goal.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).toRotationMatrix() * X_far.linear();
  start.translation() = X_far.translation() - d;
  goal.translation() = X_far.translation() + d;
  const std::optional<Ur10Joints> q_far_start = Ur10IkNearest(start, q_far);
  ASSERT_TRUE(q_far_start.has_value());
  const CartesianPlan far = PlanCartesianLine(*q_far_start, goal);
  EXPECT_TRUE(far.ok) << far.reason;
}

TEST(CartesianLineTest, LeavingThePositionLimitsFailsWithLimitReason) {
  const Ur10Joints q0 = ComfortableJoints();
  const Eigen::Isometry3d goal = LineGoal(q0, 0.2);
  const CartesianPlan free = PlanCartesianLine(q0, goal);
  ASSERT_TRUE(free.ok) << free.reason;
  // Put a limit halfway along the joint that moves most.
  int j;
  const double moved = (free.trajectory.end() - q0).cwiseAbs().maxCoeff(&j);
  ASSERT_GT(moved, 0.05);
  TrajectoryLimits lim;
  const double halfway = 0.5 * (q0[j] + free.trajectory.end()[j]);
  if (free.trajectory.end()[j] > q0[j]) {
    lim.position.upper[j] = halfway;
  } else {
    lim.position.lower[j] = halfway;
  }
  const CartesianPlan plan = PlanCartesianLine(q0, goal, lim);
  EXPECT_FALSE(plan.ok);
  EXPECT_NE(plan.reason.find("joint " + std::to_string(j + 1) + " leaves its position limits"),
            std::string::npos)
      << plan.reason;
}

TEST(CartesianLineTest, CoarseSamplingFailsWithOffLineReason) {
  // 15 cm between IK samples (with the jump check relaxed to let them through): the spline
  // between them bows ~2 mm off the line, far more than the 1e-4 m the planner allows.
  const Ur10Joints q0 = ComfortableJoints();
  CartesianLimits coarse;
  coarse.step = 0.15;
  coarse.max_joint_step = 2.0;
  Eigen::Isometry3d goal = Ur10Fk(q0);
  goal.translation().y() -= 0.3;
  const CartesianPlan plan = PlanCartesianLine(q0, goal, {}, coarse);
  EXPECT_FALSE(plan.ok);
  EXPECT_NE(plan.reason.find("leaves the line"), std::string::npos) << plan.reason;
}

TEST(CartesianLineTest, ZeroLengthAndBadInput) {
  const Ur10Joints q0 = ComfortableJoints();
  const CartesianPlan still = PlanCartesianLine(q0, Ur10Fk(q0));
  ASSERT_TRUE(still.ok) << still.reason;
  EXPECT_EQ(still.trajectory.duration(), 0.0);
  EXPECT_EQ(still.trajectory.end(), q0);

  // A pure turn of the flange (no translation) is limited by the joints alone.
  Eigen::Isometry3d turn = Ur10Fk(q0);
  turn.linear() =
      Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix() * turn.linear();
  const CartesianPlan turned = PlanCartesianLine(q0, turn);
  ASSERT_TRUE(turned.ok) << turned.reason;
  EXPECT_GT(turned.trajectory.duration(), 0.0);
  ExpectWithinLimits(turned.trajectory, TrajectoryLimits{});
  EXPECT_LT((Ur10Fk(turned.trajectory.end()).matrix() - turn.matrix()).norm(), 1e-9);

  Ur10Joints outside = q0;
  outside[0] = 7.0;
  EXPECT_THROW(PlanCartesianLine(outside, Ur10Fk(q0)), CheckError);
  Eigen::Isometry3d sheared = Ur10Fk(q0);
  sheared.linear()(0, 1) += 0.1;
  EXPECT_THROW(PlanCartesianLine(q0, sheared), CheckError);
  CartesianLimits bad;
  bad.step = 0.0;
  EXPECT_THROW(PlanCartesianLine(q0, turn, {}, bad), CheckError);
}

TEST(JointTrajectoryTest, AppendJoinsInTime) {
  const Ur10Joints a = ComfortableJoints();
  Ur10Joints b = a, c = a;
  b[0] += 0.5;
  c[1] -= 0.3;
  const JointTrajectory ab = PlanJointMove(a, b);
  const JointTrajectory bc = PlanJointMove(b, c);
  const CartesianPlan line = PlanCartesianLine(c, LineGoal(c, 0.1));
  ASSERT_TRUE(line.ok) << line.reason;

  JointTrajectory all;
  EXPECT_TRUE(all.empty());
  all.Append(ab);  // onto empty: a copy
  EXPECT_EQ(all.duration(), ab.duration());
  all.Append(bc);
  all.Append(JointTrajectory());  // empty: no change
  all.Append(line.trajectory);
  EXPECT_NEAR(all.duration(), ab.duration() + bc.duration() + line.trajectory.duration(), 1e-12);
  EXPECT_EQ(all.start(), a);
  EXPECT_EQ(all.end(), line.trajectory.end());
  for (const double f : {0.0, 0.25, 0.5, 0.99}) {
    const double t1 = f * ab.duration(), t2 = f * bc.duration(),
                 t3 = f * line.trajectory.duration();
    EXPECT_LT((all.Position(t1) - ab.Position(t1)).norm(), 1e-12);
    EXPECT_LT((all.Position(ab.duration() + t2) - bc.Position(t2)).norm(), 1e-12);
    EXPECT_LT((all.Velocity(ab.duration() + t2) - bc.Velocity(t2)).norm(), 1e-9);
    const double t = ab.duration() + bc.duration() + t3;
    EXPECT_LT((all.Position(t) - line.trajectory.Position(t3)).norm(), 1e-9);
  }
  EXPECT_EQ(all.Velocity(ab.duration()), Ur10Joints::Zero());  // at rest at the join
  ExpectWithinLimits(all, TrajectoryLimits{});

  JointTrajectory mismatch = ab;
  EXPECT_THROW(mismatch.Append(PlanJointMove(c, a)), CheckError);
  EXPECT_EQ(mismatch.duration(), ab.duration());  // unchanged by the failed append
}

TEST(JointTrajectoryTest, SampleIncludesTheEnd) {
  const Ur10Joints a = ComfortableJoints();
  Ur10Joints b = a;
  b[2] += 0.7;
  const JointTrajectory traj = PlanJointMove(a, b);
  const double dt = 0.01;
  const std::vector<Ur10Joints> s = traj.Sample(dt);
  const size_t expected = static_cast<size_t>(std::ceil(traj.duration() / dt)) + 1;
  ASSERT_EQ(s.size(), expected) << "duration " << traj.duration();
  EXPECT_EQ(s.front(), a);
  EXPECT_EQ(s.back(), b);
  for (size_t k = 0; k + 1 < s.size(); ++k) EXPECT_EQ(s[k], traj.Position(k * dt));

  // A grid that hits the end exactly does not repeat it.
  const std::vector<Ur10Joints> coarse = traj.Sample(traj.duration() / 4);
  EXPECT_EQ(coarse.size(), 5u);
  EXPECT_EQ(coarse.back(), b);
  EXPECT_EQ(JointTrajectory::Hold(a).Sample(dt).size(), 1u);
  EXPECT_THROW(traj.Sample(0.0), CheckError);
  EXPECT_THROW(JointTrajectory().Sample(dt), CheckError);
  EXPECT_THROW(JointTrajectory().Position(0.0), CheckError);
  EXPECT_THROW(JointTrajectory().start(), CheckError);
}

}  // namespace
}  // namespace pb
