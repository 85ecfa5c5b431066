#include "pipeline/robot/trajectory.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <numbers>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/core/pose.h"

namespace pb {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Append joins trajectories whose ends agree this well (rad).
constexpr double kJoinTolerance = 1e-9;
// Orientation is sampled at least this often along a Cartesian line (2 deg).
constexpr double kMaxRotationStep = 2.0 * std::numbers::pi / 180.0;
// The Cartesian timing uses this fraction of each joint's velocity and acceleration limit.
// The spline bounds below are exact per-interval maxima, so this only absorbs round-off.
constexpr double kJointLimitMargin = 0.99;
// Share of a joint's acceleration limit the curvature term q'' u'^2 may take at cruise speed;
// the rest is left for the ramps (q' u'').
constexpr double kMaxCurvatureShare = 0.9;
// The cruise rate of a Cartesian line is searched among this many candidates, geometrically
// spaced from the highest allowed rate down to kMinRateFraction of it.
constexpr int kRateCandidates = 40;
constexpr double kMinRateFraction = 0.01;
// A start pose equal to the goal this well (m, rad) is a zero-length line.
constexpr double kSamePoseTolerance = 1e-12;
// Between IK samples the flange follows the spline, not the line; it may stray this far
// (m, rad) at the interval midpoints, where the interpolation error peaks. The default 5 mm
// step stays near 1e-9 m; steps of ~10 cm, or a sample right on a singularity, come near.
constexpr double kMaxLineDeviation = 1e-4;
constexpr double kMaxOrientationDeviation = 1e-3;

void CheckTrajectoryLimits(const TrajectoryLimits& lim) {
  for (int j = 0; j < kUr10NumJoints; ++j) {
    PB_CHECK(std::isfinite(lim.max_velocity[j]) && lim.max_velocity[j] > 0.0,
             "joint " << j + 1 << " max_velocity = " << lim.max_velocity[j] << " rad/s");
    PB_CHECK(std::isfinite(lim.max_acceleration[j]) && lim.max_acceleration[j] > 0.0,
             "joint " << j + 1 << " max_acceleration = " << lim.max_acceleration[j] << " rad/s^2");
    PB_CHECK(std::isfinite(lim.position.lower[j]) && std::isfinite(lim.position.upper[j]) &&
                 lim.position.lower[j] <= lim.position.upper[j],
             "joint " << j + 1 << " position limits [" << lim.position.lower[j] << ", "
                      << lim.position.upper[j] << "] rad are invalid");
  }
  PB_CHECK(lim.speed_scale > 0.0 && lim.speed_scale <= 1.0,
           "speed_scale = " << lim.speed_scale << " is outside (0, 1]");
}

void CheckWithinLimits(const char* name, const Ur10Joints& q, const Ur10JointLimits& lim) {
  PB_CHECK(q.allFinite(), name << " = " << q.transpose() << " is not finite");
  for (int j = 0; j < kUr10NumJoints; ++j) {
    PB_CHECK(q[j] >= lim.lower[j] && q[j] <= lim.upper[j],
             name << " joint " << j + 1 << " = " << q[j] << " rad is outside [" << lim.lower[j]
                  << ", " << lim.upper[j] << "]");
  }
}

// Percentage along a path, for reasons.
std::string Percent(double u) {
  std::ostringstream os;
  os << std::lround(100.0 * u) << " %";
  return os.str();
}

// Cubic Hermite on one interval of local parameter t in [0, 1], scalar: values a, b at the
// ends and end slopes p, r already multiplied by the interval length.
double Hermite(double a, double p, double b, double r, double t) {
  const double t2 = t * t, t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * a + (t3 - 2 * t2 + t) * p + (-2 * t3 + 3 * t2) * b + (t3 - t2) * r;
}

// d/dt of Hermite() as c2 t^2 + c1 t + c0.
struct Quadratic {
  double c2, c1, c0;
  double operator()(double t) const { return (c2 * t + c1) * t + c0; }
};
Quadratic HermiteSlope(double a, double p, double b, double r) {
  return {6 * a + 3 * p - 6 * b + 3 * r, -6 * a - 4 * p + 6 * b - 2 * r, p};
}

// Slopes dq/du of the C2 cubic spline through knots at u = k / n, the end slopes taken from
// third-order one-sided differences (a natural spline's zero curvature at the ends would
// bend the path off the line there).
std::vector<Ur10Joints> SplineSlopes(const std::vector<Ur10Joints>& y) {
  const int n = static_cast<int>(y.size()) - 1;
  PB_CHECK(n >= 2, "a spline needs at least 3 knots, got " << y.size());
  const double inv_h = n;
  std::vector<Ur10Joints> m(n + 1);
  if (n == 2) {
    m[0] = (-3 * y[0] + 4 * y[1] - y[2]) * (inv_h / 2);
    m[2] = (3 * y[2] - 4 * y[1] + y[0]) * (inv_h / 2);
  } else {
    m[0] = (-11 * y[0] + 18 * y[1] - 9 * y[2] + 2 * y[3]) * (inv_h / 6);
    m[n] = (11 * y[n] - 18 * y[n - 1] + 9 * y[n - 2] - 2 * y[n - 3]) * (inv_h / 6);
  }
  // m[i-1] + 4 m[i] + m[i+1] = 3 (y[i+1] - y[i-1]) / h for i = 1..n-1: Thomas algorithm.
  std::vector<double> c(n + 1, 0.0);
  std::vector<Ur10Joints> d(n + 1, Ur10Joints::Zero());
  for (int i = 1; i < n; ++i) {
    Ur10Joints rhs = 3 * inv_h * (y[i + 1] - y[i - 1]);
    if (i == 1) rhs -= m[0];
    if (i == n - 1) rhs -= m[n];
    const double lower = i == 1 ? 0.0 : 1.0;
    const double denom = 4.0 - lower * c[i - 1];
    c[i] = 1.0 / denom;
    d[i] = (rhs - lower * d[i - 1]) / denom;
  }
  for (int i = n - 1; i >= 1; --i) {
    m[i] = d[i];
    if (i + 1 < n) m[i] -= c[i] * m[i + 1];
  }
  return m;
}

// Exact maxima of |dq/du| and |d2q/du2| per interval and joint, and the first place where
// the spline leaves the position limits between knots (the knots are checked already).
struct SplineBounds {
  std::vector<Ur10Joints> max_dq, max_d2q;  // [interval][joint]
  int joint_out = -1;                       // 0-based, -1 when within the limits
  double u_out = 0.0;
};
SplineBounds BoundSpline(const std::vector<Ur10Joints>& y, const std::vector<Ur10Joints>& m,
                         const Ur10JointLimits& lim) {
  SplineBounds out;
  const int n = static_cast<int>(y.size()) - 1;
  const double h = 1.0 / n;
  out.max_dq.assign(n, Ur10Joints::Zero());
  out.max_d2q.assign(n, Ur10Joints::Zero());
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < kUr10NumJoints; ++j) {
      const double a = y[i][j], b = y[i + 1][j], p = h * m[i][j], r = h * m[i + 1][j];
      const Quadratic g = HermiteSlope(a, p, b, r);  // dq/dt = g(t), dq/du = n g(t)
      double g_max = std::max(std::abs(g(0.0)), std::abs(g(1.0)));
      if (g.c2 != 0.0) {
        const double t_vertex = -g.c1 / (2 * g.c2);
        if (t_vertex > 0.0 && t_vertex < 1.0) g_max = std::max(g_max, std::abs(g(t_vertex)));
      }
      out.max_dq[i][j] = n * g_max;
      // q'' is linear on the interval: its extremes are at the ends.
      out.max_d2q[i][j] = double(n) * n * std::max(std::abs(g.c1), std::abs(2 * g.c2 + g.c1));
      // Position extremes inside the interval are at the roots of g.
      if (out.joint_out >= 0) continue;
      double roots[2];
      int num_roots = 0;
      if (g.c2 != 0.0) {
        const double disc = g.c1 * g.c1 - 4 * g.c2 * g.c0;
        if (disc >= 0.0) {
          const double s = std::sqrt(disc);
          roots[num_roots++] = (-g.c1 - s) / (2 * g.c2);
          roots[num_roots++] = (-g.c1 + s) / (2 * g.c2);
        }
      } else if (g.c1 != 0.0) {
        roots[num_roots++] = -g.c0 / g.c1;
      }
      for (int k = 0; k < num_roots; ++k) {
        if (!(roots[k] > 0.0 && roots[k] < 1.0)) continue;
        const double q = Hermite(a, p, b, r, roots[k]);
        if (q < lim.lower[j] || q > lim.upper[j]) {
          out.joint_out = j;
          out.u_out = (i + roots[k]) * h;
        }
      }
    }
  }
  return out;
}

// What a jump between two IK samples (the second at flange pose X_BF) most likely is.
std::string JumpCause(const Ur10Joints& a, const Ur10Joints& b, const Eigen::Isometry3d& X_BF) {
  // About 6 deg from the singular value: close enough to explain a jump of a sample step.
  constexpr double kNearSingularSin = 0.1;
  // The shoulder solutions meet where the wrist centre is d4 from the base z axis.
  constexpr double kNearShoulderSingular = 0.05;  // m
  const auto near_zero_sin = [&](int j) {
    return std::min(std::abs(std::sin(a[j])), std::abs(std::sin(b[j]))) < kNearSingularSin;
  };
  const Ur10Dh dh;
  const Eigen::Vector3d p_B5 = X_BF.translation() - dh.d[5] * X_BF.linear().col(2);
  if (near_zero_sin(4)) return "wrist singularity, q5 near 0 or pi";
  if (near_zero_sin(2)) return "elbow singularity, arm stretched to the edge of its reach";
  if (std::hypot(p_B5.x(), p_B5.y()) < dh.d[3] + kNearShoulderSingular) {
    return "shoulder singularity, wrist centre near the base axis";
  }
  return "branch flip";
}

std::string Point(const Eigen::Vector3d& p) {
  std::ostringstream os;
  os << std::setprecision(4) << "(" << p.x() << ", " << p.y() << ", " << p.z() << ") m";
  return os.str();
}

}  // namespace

JointTrajectory JointTrajectory::Hold(const Ur10Joints& q) {
  PB_CHECK(q.allFinite(), "q = " << q.transpose());
  Segment s;
  s.knots = {q};
  return FromSegment(std::move(s));
}

JointTrajectory JointTrajectory::FromSegment(Segment segment) {
  JointTrajectory out;
  out.duration_ = segment.duration;
  segment.t0 = 0.0;
  out.segments_.push_back(std::move(segment));
  return out;
}

Ur10Joints JointTrajectory::start() const {
  PB_CHECK(!empty(), "the trajectory is empty");
  return segments_.front().knots.front();
}

Ur10Joints JointTrajectory::end() const {
  PB_CHECK(!empty(), "the trajectory is empty");
  return segments_.back().knots.back();
}

std::pair<const JointTrajectory::Segment*, double> JointTrajectory::SegmentAt(double t) const {
  PB_CHECK(!empty(), "the trajectory is empty");
  PB_CHECK(!std::isnan(t), "t is NaN");
  // At or after the end: the end of the last segment exactly, whatever round-off the joins
  // accumulated in t0.
  if (t >= duration_) return {&segments_.back(), segments_.back().duration};
  // The last segment starting at or before t; at a join the later one (both rest there).
  const auto it = std::upper_bound(segments_.begin(), segments_.end(), t,
                                   [](double tt, const Segment& s) { return tt < s.t0; });
  const Segment& s = it == segments_.begin() ? segments_.front() : *(it - 1);
  return {&s, t - s.t0};
}

void JointTrajectory::EvalTiming(const Segment& s, double t, double* u, double* du, double* d2u) {
  // At rest before the start and after the end; the ramp's acceleration begins at t = 0.
  if (t >= s.duration) {
    *u = 1.0, *du = 0.0, *d2u = 0.0;
  } else if (t < 0.0) {
    *u = 0.0, *du = 0.0, *d2u = 0.0;
  } else if (t < s.t_ramp) {
    *u = 0.5 * s.accel * t * t, *du = s.accel * t, *d2u = s.accel;
  } else if (t < s.duration - s.t_ramp) {
    *u = 0.5 * s.accel * s.t_ramp * s.t_ramp + s.rate * (t - s.t_ramp);
    *du = s.rate, *d2u = 0.0;
  } else {
    const double tau = s.duration - t;
    *u = 1.0 - 0.5 * s.accel * tau * tau, *du = s.accel * tau, *d2u = -s.accel;
  }
  *u = std::clamp(*u, 0.0, 1.0);
}

JointTrajectory::PathPoint JointTrajectory::EvalPath(const Segment& s, double u) {
  const int n = static_cast<int>(s.knots.size()) - 1;
  PathPoint pt;
  pt.dq_du.setZero();
  pt.d2q_du2.setZero();
  if (n == 0) {
    pt.q = s.knots[0];
  } else if (n == 1) {
    // (1 - u) a + u b is exactly a at u = 0 and exactly b at u = 1.
    pt.q = (1.0 - u) * s.knots[0] + u * s.knots[1];
    pt.dq_du = s.knots[1] - s.knots[0];
  } else {
    const double x = u * n;
    const int i = std::clamp(static_cast<int>(std::floor(x)), 0, n - 1);
    const double t = x - i, t2 = t * t, t3 = t2 * t;
    const double h = 1.0 / n;
    const Ur10Joints& a = s.knots[i];
    const Ur10Joints& b = s.knots[i + 1];
    const Ur10Joints p = h * s.slopes[i];
    const Ur10Joints r = h * s.slopes[i + 1];
    // Hermite form: the basis is exactly (1, 0, 0, 0) at t = 0 and (0, 0, 1, 0) at t = 1,
    // so the path passes through the knots exactly.
    pt.q =
        (2 * t3 - 3 * t2 + 1) * a + (t3 - 2 * t2 + t) * p + (-2 * t3 + 3 * t2) * b + (t3 - t2) * r;
    pt.dq_du = n * ((6 * t2 - 6 * t) * a + (3 * t2 - 4 * t + 1) * p + (-6 * t2 + 6 * t) * b +
                    (3 * t2 - 2 * t) * r);
    pt.d2q_du2 =
        double(n) * n * ((12 * t - 6) * a + (6 * t - 4) * p + (6 - 12 * t) * b + (6 * t - 2) * r);
  }
  return pt;
}

Ur10Joints JointTrajectory::Position(double t) const {
  const auto [s, t_local] = SegmentAt(t);
  double u, du, d2u;
  EvalTiming(*s, t_local, &u, &du, &d2u);
  return EvalPath(*s, u).q;
}

Ur10Joints JointTrajectory::Velocity(double t) const {
  const auto [s, t_local] = SegmentAt(t);
  double u, du, d2u;
  EvalTiming(*s, t_local, &u, &du, &d2u);
  return EvalPath(*s, u).dq_du * du;
}

Ur10Joints JointTrajectory::Acceleration(double t) const {
  const auto [s, t_local] = SegmentAt(t);
  double u, du, d2u;
  EvalTiming(*s, t_local, &u, &du, &d2u);
  const PathPoint pt = EvalPath(*s, u);
  return pt.dq_du * d2u + pt.d2q_du2 * (du * du);
}

void JointTrajectory::Append(const JointTrajectory& next) {
  if (next.empty()) return;
  if (empty()) {
    *this = next;
    return;
  }
  const double gap = (end() - next.start()).cwiseAbs().maxCoeff();
  PB_CHECK(gap <= kJoinTolerance,
           "next starts " << gap << " rad from where this ends: end = " << end().transpose()
                          << ", next start = " << next.start().transpose());
  for (Segment s : next.segments_) {
    s.t0 += duration_;
    segments_.push_back(std::move(s));
  }
  duration_ += next.duration_;
}

std::vector<Ur10Joints> JointTrajectory::Sample(double dt) const {
  PB_CHECK(std::isfinite(dt) && dt > 0.0, "dt = " << dt << " s");
  PB_CHECK(!empty(), "the trajectory is empty");
  PB_CHECK(duration_ / dt < 1e8,
           "dt = " << dt << " s gives too many samples for " << duration_ << " s");
  // A grid point this close to the end is the end itself, not a near-duplicate before it.
  const double tol = 1e-9 * dt;
  std::vector<Ur10Joints> out;
  for (long k = 0; k * dt < duration_ - tol; ++k) out.push_back(Position(k * dt));
  out.push_back(Position(duration_));
  return out;
}

namespace {

// Duration of SetTiming(rate, accel).
double RestToRestDuration(double rate, double accel) {
  return rate * rate >= accel ? 2.0 / std::sqrt(accel) : 1.0 / rate + rate / accel;
}

// Rest-to-rest trapezoid on u in [0, 1] with |du/dt| <= rate and |d2u/dt2| <= accel;
// triangular when the ramps alone cover the path.
template <typename Segment>
void SetTiming(double rate, double accel, Segment* s) {
  PB_CHECK(rate > 0.0 && accel > 0.0 && std::isfinite(rate) && std::isfinite(accel),
           "rate = " << rate << ", accel = " << accel);
  s->accel = accel;
  if (rate * rate >= accel) {
    s->t_ramp = std::sqrt(1.0 / accel);
    s->rate = accel * s->t_ramp;
    s->duration = 2.0 * s->t_ramp;
  } else {
    s->t_ramp = rate / accel;
    s->rate = rate;
    s->duration = 1.0 / rate + s->t_ramp;
  }
}

}  // namespace

JointTrajectory PlanJointMove(const Ur10Joints& from, const Ur10Joints& to,
                              const TrajectoryLimits& limits) {
  CheckTrajectoryLimits(limits);
  CheckWithinLimits("from", from, limits.position);
  CheckWithinLimits("to", to, limits.position);
  const Ur10Joints delta = to - from;
  if ((delta.array() == 0.0).all()) return JointTrajectory::Hold(to);
  // On the straight line q = from + u delta each joint bounds du/dt and d2u/dt2; the
  // tightest joint saturates, which makes the synchronised move time-optimal on this path.
  const double s = limits.speed_scale;
  double rate = kInf, accel = kInf;
  for (int j = 0; j < kUr10NumJoints; ++j) {
    if (delta[j] == 0.0) continue;
    rate = std::min(rate, s * limits.max_velocity[j] / std::abs(delta[j]));
    accel = std::min(accel, s * s * limits.max_acceleration[j] / std::abs(delta[j]));
  }
  JointTrajectory::Segment seg;
  seg.knots = {from, to};
  SetTiming(rate, accel, &seg);
  return JointTrajectory::FromSegment(std::move(seg));
}

CartesianPlan PlanCartesianLine(const Ur10Joints& q_start, const Eigen::Isometry3d& X_BF_goal,
                                const TrajectoryLimits& joint_limits, const CartesianLimits& cart,
                                const Ur10Dh& dh) {
  CheckTrajectoryLimits(joint_limits);
  CheckWithinLimits("q_start", q_start, joint_limits.position);
  PB_CHECK(
      cart.max_speed > 0 && cart.max_acceleration > 0 && cart.step > 0 && cart.max_joint_step > 0 &&
          std::isfinite(cart.max_speed) && std::isfinite(cart.max_acceleration) &&
          std::isfinite(cart.step) && std::isfinite(cart.max_joint_step),
      "CartesianLimits max_speed = " << cart.max_speed << " m/s, max_acceleration = "
                                     << cart.max_acceleration << " m/s^2, step = " << cart.step
                                     << " m, max_joint_step = " << cart.max_joint_step << " rad");
  PB_CHECK(X_BF_goal.matrix().allFinite(), "X_BF_goal is not finite:\n" << X_BF_goal.matrix());
  const Eigen::Matrix3d R_goal = X_BF_goal.linear();
  PB_CHECK((R_goal.transpose() * R_goal - Eigen::Matrix3d::Identity()).norm() < 1e-6 &&
               R_goal.determinant() > 0,
           "X_BF_goal rotation is not a rotation:\n"
               << R_goal);

  CartesianPlan plan;
  const Eigen::Isometry3d X_start = Ur10Fk(q_start, dh);
  const Eigen::Vector3d p0 = X_start.translation();
  const Eigen::Vector3d p1 = X_BF_goal.translation();
  const Eigen::Quaterniond quat0(X_start.linear());
  const Eigen::Quaterniond quat1(R_goal);
  const double length = (p1 - p0).norm();
  const double angle = quat0.angularDistance(quat1);
  if (length <= kSamePoseTolerance && angle <= kSamePoseTolerance) {
    plan.ok = true;
    plan.trajectory = JointTrajectory::Hold(q_start);
    return plan;
  }

  // An unreachable goal is the common failure; name it as such rather than as whatever the
  // line runs into first on its way out of the workspace (usually the stretched elbow).
  if (Ur10IkAll(X_BF_goal, {}, dh).empty()) {
    plan.reason = "no IK solution for the goal (p_BF = " + Point(p1) + "): out of reach";
    return plan;
  }

  const int n = std::max({1, static_cast<int>(std::ceil(length / cart.step)),
                          static_cast<int>(std::ceil(angle / kMaxRotationStep))});
  const Ur10JointLimits& lim = joint_limits.position;
  std::vector<Ur10Joints> knots;
  knots.reserve(n + 1);
  knots.push_back(q_start);
  std::ostringstream why;  // only written on the way out
  why << std::setprecision(4);
  for (int k = 1; k <= n; ++k) {
    const double u = static_cast<double>(k) / n;
    const Ur10Joints& q_prev = knots.back();
    const Eigen::Isometry3d X =
        k == n ? X_BF_goal
               : MakeIsometry(p0 + u * (p1 - p0), quat0.slerp(u, quat1).toRotationMatrix());
    // Search a 2 pi window around the previous sample, not the limits, so that a continuous
    // branch running out of the limits is reported as such rather than as a jump.
    Ur10JointLimits window;
    window.lower = q_prev.array() - std::numbers::pi;
    window.upper = q_prev.array() + std::numbers::pi;
    const std::optional<Ur10Joints> q = Ur10IkNearest(X, q_prev, window, dh);
    if (!q) {
      why << "no IK solution at " << Percent(u) << " of the line (p_BF = " << Point(X.translation())
          << ")";
      plan.reason = why.str();
      return plan;
    }
    int j_max;
    const double jump = (*q - q_prev).cwiseAbs().maxCoeff(&j_max);
    if (jump > cart.max_joint_step) {
      why << "joint " << j_max + 1 << " jumps " << jump << " rad between samples at " << Percent(u)
          << " of the line (" << JumpCause(q_prev, *q, X)
          << "; max_joint_step = " << cart.max_joint_step << " rad)";
      plan.reason = why.str();
      return plan;
    }
    for (int j = 0; j < kUr10NumJoints; ++j) {
      if ((*q)[j] < lim.lower[j] || (*q)[j] > lim.upper[j]) {
        why << "joint " << j + 1 << " leaves its position limits at " << Percent(u)
            << " of the line (q = " << (*q)[j] << " rad, limits [" << lim.lower[j] << ", "
            << lim.upper[j] << "])";
        plan.reason = why.str();
        return plan;
      }
    }
    knots.push_back(*q);
  }

  JointTrajectory::Segment seg;
  SplineBounds bounds;
  if (n == 1) {
    bounds.max_dq = {(knots[1] - knots[0]).cwiseAbs()};
    bounds.max_d2q = {Ur10Joints::Zero()};
  } else {
    seg.slopes = SplineSlopes(knots);
    bounds = BoundSpline(knots, seg.slopes, lim);
    if (bounds.joint_out >= 0) {
      why << "joint " << bounds.joint_out + 1 << " leaves its position limits between samples at "
          << Percent(bounds.u_out) << " of the line";
      plan.reason = why.str();
      return plan;
    }
  }
  seg.knots = std::move(knots);
  for (int i = 0; i < n; ++i) {
    const double u = (i + 0.5) / n;
    const Eigen::Isometry3d X = Ur10Fk(JointTrajectory::EvalPath(seg, u).q, dh);
    const double off_line = (X.translation() - (p0 + u * (p1 - p0))).norm();
    const double off_angle = Eigen::Quaterniond(X.linear()).angularDistance(quat0.slerp(u, quat1));
    if (off_line > kMaxLineDeviation || off_angle > kMaxOrientationDeviation) {
      why << std::setprecision(3) << "between samples at " << Percent(u)
          << " of the line the flange leaves the line by " << off_line << " m and " << off_angle
          << " rad (singularity, or step too coarse)";
      plan.reason = why.str();
      return plan;
    }
  }

  // Timing on u: the flange moves at length du/dt along the line; on interval i joint j moves
  // at dq_j/du du/dt and accelerates at dq_j/du d2u/dt2 + d2q_j/du2 (du/dt)^2, each factor
  // bounded by its maximum over the interval. Every cruise rate up to rate_cap then has a
  // largest safe ramp acceleration accel_for(rate); a coarse search takes the fastest pair.
  const double s = joint_limits.speed_scale;
  const Ur10Joints v_max = kJointLimitMargin * s * joint_limits.max_velocity;
  const Ur10Joints a_max = kJointLimitMargin * s * s * joint_limits.max_acceleration;
  double rate_cap = length > 0.0 ? s * cart.max_speed / length : kInf;
  const double accel_cart = length > 0.0 ? s * s * cart.max_acceleration / length : kInf;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < kUr10NumJoints; ++j) {
      const double dq = bounds.max_dq[i][j], d2q = bounds.max_d2q[i][j];
      if (dq > 0.0) rate_cap = std::min(rate_cap, v_max[j] / dq);
      if (d2q > 0.0) rate_cap = std::min(rate_cap, std::sqrt(kMaxCurvatureShare * a_max[j] / d2q));
    }
  }
  if (!(rate_cap < kInf)) {
    // No joint moves and the flange does not translate: the goal is the start pose.
    plan.ok = true;
    plan.trajectory = JointTrajectory::Hold(seg.knots.back());
    return plan;
  }
  const auto accel_for = [&](double rate) {
    double accel = accel_cart;
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < kUr10NumJoints; ++j) {
        const double dq = bounds.max_dq[i][j], d2q = bounds.max_d2q[i][j];
        if (dq > 0.0) accel = std::min(accel, (a_max[j] - d2q * rate * rate) / dq);
      }
    }
    return accel;
  };
  double rate = rate_cap, accel = accel_for(rate_cap);
  double best = RestToRestDuration(rate, accel);
  for (int k = 1; k < kRateCandidates; ++k) {
    const double r = rate_cap * std::pow(kMinRateFraction, double(k) / (kRateCandidates - 1));
    const double a = accel_for(r);
    const double d = RestToRestDuration(r, a);
    if (d < best) best = d, rate = r, accel = a;
  }
  SetTiming(rate, accel, &seg);
  plan.ok = true;
  plan.trajectory = JointTrajectory::FromSegment(std::move(seg));
  return plan;
}

}  // namespace pb
