#include "pipeline/robot/ur10_kinematics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pipeline/core/check.h"

namespace pb {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
// acos/asin arguments this far outside [-1, 1] are round-off, anything beyond is unreachable.
constexpr double kTrigArgTolerance = 1e-12;
// |sin q5| below this is the wrist singularity: z_F is parallel to the shoulder axis and only
// q4 + q6 (or q4 - q6) is determined, so q6 is chosen and q5 snapped to 0 or pi.
constexpr double kWristSingularSin = 1e-10;
constexpr int kSingularQ6Steps = 72;  // 5 deg grid of fallback q6 at the wrist singularity
// Every returned solution reproduces the pose this well (round-off is ~1e-15).
constexpr double kVerifyPositionTol = 1e-6;  // m
constexpr double kVerifyRotationTol = 1e-6;  // Frobenius norm of R_a - R_b, ~sqrt(2) * angle
// Branches closer than this (max over joints, rad) are one solution: they meet at the
// elbow-straight, shoulder and wrist singularities, where round-off splits them slightly.
constexpr double kDuplicateTol = 1e-6;
// Limits are honoured to round-off, then the value is clamped into them.
constexpr double kLimitSlack = 1e-12;  // rad

std::optional<double> SafeAcos(double x) {
  if (!(std::abs(x) <= 1.0 + kTrigArgTolerance)) return std::nullopt;  // also rejects NaN
  return std::acos(std::clamp(x, -1.0, 1.0));
}

std::optional<double> SafeAsin(double x) {
  if (!(std::abs(x) <= 1.0 + kTrigArgTolerance)) return std::nullopt;
  return std::asin(std::clamp(x, -1.0, 1.0));
}

double WrapToPi(double x) { return std::remainder(x, kTwoPi); }

// The 2 pi-equivalent of a within [lo, hi] closest to target, or nullopt. |x - target| is
// convex in the number of turns k, so clamping the unconstrained best k is optimal.
std::optional<double> Representative(double a, double lo, double hi, double target) {
  const double k_min = std::ceil((lo - kLimitSlack - a) / kTwoPi);
  const double k_max = std::floor((hi + kLimitSlack - a) / kTwoPi);
  if (k_min > k_max) return std::nullopt;
  const double k = std::clamp(std::round((target - a) / kTwoPi), k_min, k_max);
  return std::clamp(a + k * kTwoPi, lo, hi);
}

// Maps each joint of a solution into the limits, nearest target; nullopt if one cannot be.
std::optional<Ur10Joints> IntoLimits(const Ur10Joints& q, const Ur10JointLimits& lim,
                                     const Ur10Joints& target) {
  Ur10Joints out;
  for (int j = 0; j < kUr10NumJoints; ++j) {
    const auto v = Representative(q[j], lim.lower[j], lim.upper[j], target[j]);
    if (!v) return std::nullopt;
    out[j] = *v;
  }
  return out;
}

bool ReproducesPose(const Ur10Joints& q, const Eigen::Isometry3d& X_BF, const Ur10Dh& dh) {
  const Eigen::Isometry3d X = Ur10Fk(q, dh);
  return (X.translation() - X_BF.translation()).norm() <= kVerifyPositionTol &&
         (X.linear() - X_BF.linear()).norm() <= kVerifyRotationTol;
}

double MaxWrappedDistance(const Ur10Joints& a, const Ur10Joints& b) {
  double m = 0.0;
  for (int j = 0; j < kUr10NumJoints; ++j) m = std::max(m, std::abs(WrapToPi(a[j] - b[j])));
  return m;
}

void CheckInputs(const Eigen::Isometry3d& X_BF, const Ur10JointLimits& lim, const Ur10Dh& dh) {
  PB_CHECK(X_BF.matrix().allFinite(), "X_BF is not finite:\n" << X_BF.matrix());
  const Eigen::Matrix3d R = X_BF.linear();
  PB_CHECK((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-6 && R.determinant() > 0,
           "X_BF rotation is not a rotation:\n" << R);
  for (int j = 0; j < kUr10NumJoints; ++j) {
    PB_CHECK(std::isfinite(lim.lower[j]) && std::isfinite(lim.upper[j]) &&
                 lim.lower[j] <= lim.upper[j],
             "joint " << j + 1 << " limits [" << lim.lower[j] << ", " << lim.upper[j]
                      << "] rad are invalid");
  }
  // The closed form below assumes the UR structure; another chain would get wrong answers
  // that FK verification would silently discard.
  const auto [key, need] = dh.UrStructureViolation();
  PB_CHECK(key == nullptr, "DH set, " << key << ": " << need);
}

// All distinct closed-form solutions, angles in [-pi, pi], not yet FK-verified.
//
// Derivation (frames 1..4 share the shoulder axis direction z1 = (s1, -c1, 0) in B):
// - frames 1..5 origins lie in the arm plane shifted by d4 along z1, so the wrist centre
//   p_B5 = p_BF - d6 z_F satisfies p_B5 . z1 = d4: r sin(q1 - phi) = d4;
// - z1 = y4, and z1 in F is (s5 c6, -s5 s6, c5): c5 from its z part (equivalently, the
//   flange position, p_BF . z1 = d4 + d6 c5), |s5| and q6 from its x, y parts;
// - then X_14 = T_01^-1 X_BF T_56^-1 T_45^-1 leaves the planar 3R problem
//   p_14 = (a2 c2 + a3 c23, a2 s2 + a3 s23, d4), x_4 in frame 1 = (c234, s234, 0).
std::vector<Ur10Joints> RawSolutions(const Eigen::Isometry3d& X_BF, double q6_singular,
                                     const Ur10Dh& dh) {
  const double d4 = dh.d[3];
  const double d6 = dh.d[5];
  const double a2 = dh.a[1];
  const double a3 = dh.a[2];
  const Eigen::Matrix3d R = X_BF.linear();
  const Eigen::Vector3d p_B5 = X_BF.translation() - d6 * R.col(2);

  std::vector<Ur10Joints> out;
  const double r = std::hypot(p_B5.x(), p_B5.y());
  if (r == 0.0) return out;  // wrist centre on the base axis: r >= |d4| for every reachable pose
  const auto psi = SafeAsin(d4 / r);
  if (!psi) return out;
  const double phi = std::atan2(p_B5.y(), p_B5.x());

  // The planar 3R problem for given q1, q5, q6; false when the wrist point is out of reach.
  const auto solve_arm = [&](double q1, double q5, double q6) {
    const Eigen::Isometry3d X_14 = Ur10LinkTransform(0, q1, dh).inverse() * X_BF *
                                   Ur10LinkTransform(5, q6, dh).inverse() *
                                   Ur10LinkTransform(4, q5, dh).inverse();
    const double px = X_14.translation().x();
    const double py = X_14.translation().y();
    const auto q3_abs = SafeAcos((px * px + py * py - a2 * a2 - a3 * a3) / (2.0 * a2 * a3));
    if (!q3_abs) return false;
    const double q234 = std::atan2(X_14.linear()(1, 0), X_14.linear()(0, 0));
    for (const double sign3 : {1.0, -1.0}) {
      const double q3 = sign3 * *q3_abs;
      const double q2 = std::atan2(py, px) - std::atan2(a3 * std::sin(q3), a2 + a3 * std::cos(q3));
      const double q4 = q234 - q2 - q3;
      Ur10Joints q;
      q << q1, q2, q3, q4, q5, q6;
      for (int j = 0; j < kUr10NumJoints; ++j) q[j] = WrapToPi(q[j]);
      const bool duplicate = std::any_of(out.begin(), out.end(), [&](const Ur10Joints& o) {
        return MaxWrappedDistance(o, q) < kDuplicateTol;
      });
      if (!duplicate) out.push_back(q);
    }
    return true;
  };

  for (const double q1 : {phi + *psi, phi + kPi - *psi}) {
    const Eigen::Vector3d z1(std::sin(q1), -std::cos(q1), 0.0);
    const Eigen::Vector3d z1_F = R.transpose() * z1;
    // |s5| from the x, y parts, not acos(c5): acos near +-1 resolves no better than 1e-8
    // and would blur the singularity test and q6.
    const double s5_abs = std::hypot(z1_F.x(), z1_F.y());
    if (s5_abs < kWristSingularSin) {
      // q6 (with q2, q3, q4) is a self-motion here and moves the elbow's target point, so
      // the preferred q6 may leave it out of reach: then take the nearest q6 on a 5 deg grid
      // that reaches. Both q5 signs give the same q5 (0 or pi).
      const double q5 = z1_F.z() > 0.0 ? 0.0 : kPi;
      for (int k = 0; k <= kSingularQ6Steps; ++k) {
        const double step = (k % 2 == 1 ? 1.0 : -1.0) * ((k + 1) / 2) * kTwoPi / kSingularQ6Steps;
        if (solve_arm(q1, q5, q6_singular + step)) break;
      }
      continue;
    }
    for (const double sign5 : {1.0, -1.0}) {
      const double s5 = sign5 * s5_abs;
      solve_arm(q1, std::atan2(s5, z1_F.z()), std::atan2(-z1_F.y() / s5, z1_F.x() / s5));
    }
  }
  return out;
}

}  // namespace

Eigen::Isometry3d Ur10LinkTransform(int link, double q, const Ur10Dh& dh) {
  PB_CHECK(link >= 0 && link < kUr10NumJoints, "link = " << link);
  const double ct = std::cos(q), st = std::sin(q);
  const double ca = std::cos(dh.alpha[link]), sa = std::sin(dh.alpha[link]);
  const double a = dh.a[link], d = dh.d[link];
  // Rz(q) Tz(d) Tx(a) Rx(alpha) written out.
  Eigen::Matrix4d m;
  m << ct, -st * ca, st * sa, a * ct,  //
      st, ct * ca, -ct * sa, a * st,   //
      0.0, sa, ca, d,                  //
      0.0, 0.0, 0.0, 1.0;
  Eigen::Isometry3d T;
  T.matrix() = m;
  return T;
}

std::array<Eigen::Isometry3d, 7> Ur10FrameChain(const Ur10Joints& q, const Ur10Dh& dh) {
  std::array<Eigen::Isometry3d, 7> frames;
  frames[0] = Eigen::Isometry3d::Identity();
  for (int i = 0; i < kUr10NumJoints; ++i) {
    frames[i + 1] = frames[i] * Ur10LinkTransform(i, q[i], dh);
  }
  return frames;
}

Eigen::Isometry3d Ur10Fk(const Ur10Joints& q, const Ur10Dh& dh) {
  return Ur10FrameChain(q, dh)[6];
}

std::vector<Ur10Joints> Ur10IkAll(const Eigen::Isometry3d& X_BF, const Ur10JointLimits& lim,
                                  const Ur10Dh& dh) {
  CheckInputs(X_BF, lim, dh);
  std::vector<Ur10Joints> out;
  for (const Ur10Joints& raw : RawSolutions(X_BF, 0.0, dh)) {
    const auto q = IntoLimits(raw, lim, Ur10Joints::Zero());
    if (q && ReproducesPose(*q, X_BF, dh)) out.push_back(*q);
  }
  return out;
}

Ur10Joints Ur10DefaultIkWeights() {
  Ur10Joints w;
  for (int j = 0; j < kUr10NumJoints; ++j) w[j] = 1.0 / kUr10MaxJointSpeed[j];
  return w;
}

std::optional<Ur10Joints> Ur10IkNearest(const Eigen::Isometry3d& X_BF, const Ur10Joints& q_ref,
                                        const Ur10JointLimits& lim, const Ur10Dh& dh) {
  return Ur10IkNearestWeighted(X_BF, q_ref, Ur10DefaultIkWeights(), lim, dh);
}

std::optional<Ur10Joints> Ur10IkNearestWeighted(const Eigen::Isometry3d& X_BF,
                                                const Ur10Joints& q_ref,
                                                const Ur10Joints& weights,
                                                const Ur10JointLimits& lim, const Ur10Dh& dh) {
  CheckInputs(X_BF, lim, dh);
  PB_CHECK(q_ref.allFinite(), "q_ref = " << q_ref.transpose());
  PB_CHECK(weights.allFinite() && (weights.array() > 0.0).all(),
           "weights = " << weights.transpose());
  std::optional<Ur10Joints> best;
  double best_cost = std::numeric_limits<double>::infinity();
  // The per-joint cost is separable, so each joint's nearest 2 pi-equivalent is optimal.
  for (const Ur10Joints& raw : RawSolutions(X_BF, WrapToPi(q_ref[5]), dh)) {
    const auto q = IntoLimits(raw, lim, q_ref);
    if (!q || !ReproducesPose(*q, X_BF, dh)) continue;
    const double cost = (weights.array() * (*q - q_ref).array()).square().sum();
    if (cost < best_cost) {
      best_cost = cost;
      best = q;
    }
  }
  return best;
}

}  // namespace pb
