// UR10 (CB3) kinematics: the standard-DH forward chain and the closed-form inverse kinematics
// that the reachability filter and the pick cycle use to turn a flange pose into joint angles.
//
// Conventions: SI units (m, rad). The base frame B is DH frame 0, the flange frame F is DH
// frame 6 (UR "tool0", z out of the flange). Link i is T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)
// with zero joint offsets (theta_i = q_i). These are CB3 numbers; the UR10e differs.
// With q = 0 the flange sits at p_BF = (a2 + a3, -(d4 + d6), d1 - d5) = (-1.1843, -0.256141,
// 0.0116) with x_F = x_B, y_F = z_B, z_F = -y_B.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <utility>
#include <vector>

#include "pipeline/core/config.h"

namespace pb {

using Ur10Joints = Eigen::Matrix<double, 6, 1>;  // rad, joints 1..6 (base first)

inline constexpr int kUr10NumJoints = 6;
inline constexpr double kUr10JointPositionLimit = 2.0 * std::numbers::pi;  // rad, +- each joint
// Max joint speed, rad/s: base and shoulder 120 deg/s, elbow and wrists 180 deg/s.
inline constexpr std::array<double, 6> kUr10MaxJointSpeed = {
    2.0944, 2.0944, std::numbers::pi, std::numbers::pi, std::numbers::pi, std::numbers::pi};
// Max joint torque, N m.
inline constexpr std::array<double, 6> kUr10MaxJointTorque = {330.0, 330.0, 150.0,
                                                              56.0,  56.0,  56.0};

// Joint position limits, rad. The controller allows +-2 pi on every joint; planners often
// narrow the elbow to +-pi.
struct Ur10JointLimits {
  Ur10Joints lower = Ur10Joints::Constant(-kUr10JointPositionLimit);  // rad
  Ur10Joints upper = Ur10Joints::Constant(kUr10JointPositionLimit);   // rad
};

// Standard DH parameters of the UR10 CB3, index i = link i + 1. The closed-form IK needs the
// UR structure (a1 = a4 = a5 = a6 = 0, d2 = d3 = 0, alpha as below) and checks for it.
struct Ur10Dh {
  std::array<double, 6> d = {0.1273, 0.0, 0.0, 0.163941, 0.1157, 0.0922};  // m
  std::array<double, 6> a = {0.0, -0.612, -0.5723, 0.0, 0.0, 0.0};         // m
  std::array<double, 6> alpha = {std::numbers::pi / 2, 0.0, 0.0, std::numbers::pi / 2,
                                 -std::numbers::pi / 2, 0.0};  // rad

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("d", d, Between(-2.0, 2.0));
    v("a", a, Between(-2.0, 2.0));
    v("alpha", alpha, Between(-4.0, 4.0));
  }
  // The first part of the UR structure this set breaks, as {key, what the IK needs}, or
  // {nullptr, nullptr} when it has the structure (to 1e-12). A cell file that breaks it is bad
  // input named by its key (Validate); Ur10IkAll checks the same as an invariant.
  std::pair<const char*, const char*> UrStructureViolation() const {
    const auto near = [](double x, double v) { return std::abs(x - v) <= 1e-12; };
    const double h = std::numbers::pi / 2;
    if (!(near(a[0], 0) && near(a[3], 0) && near(a[4], 0) && near(a[5], 0)))
      return {"a", "the closed-form IK needs the UR structure: a1 = a4 = a5 = a6 = 0"};
    if (!(a[1] != 0.0 && a[2] != 0.0)) return {"a", "the closed-form IK needs a2 and a3 other than 0"};
    if (!(near(d[1], 0) && near(d[2], 0)))
      return {"d", "the closed-form IK needs the UR structure: d2 = d3 = 0"};
    if (!(near(alpha[0], h) && near(alpha[1], 0) && near(alpha[2], 0) && near(alpha[3], h) &&
          near(alpha[4], -h) && near(alpha[5], 0)))
      return {"alpha",
              "the closed-form IK needs the UR structure: (pi/2, 0, 0, pi/2, -pi/2, 0), pi/2 "
              "written as 1.5707963267948966"};
    return {nullptr, nullptr};
  }
  void Validate(const ConfigCheck& c) const {
    const auto [key, need] = UrStructureViolation();
    if (key != nullptr) c.Require(false, key, need);
  }
};

// Pose of DH frame link + 1 in DH frame link (link = 0..5) at joint angle q (rad).
Eigen::Isometry3d Ur10LinkTransform(int link, double q, const Ur10Dh& dh = {});

// Pose of DH frame i (0..6) in B for all i: frames[0] = identity, frames[6] = X_BF.
std::array<Eigen::Isometry3d, 7> Ur10FrameChain(const Ur10Joints& q, const Ur10Dh& dh = {});

// X_BF, the flange pose in the base frame.
Eigen::Isometry3d Ur10Fk(const Ur10Joints& q, const Ur10Dh& dh = {});

// Closed-form IK: all distinct solutions (up to 8: shoulder left/right x wrist flip x elbow
// up/down, in that loop order), each FK-verified and expressed within the limits; of the
// 2 pi-equivalents inside the limits each joint takes the one closest to 0. At the wrist
// singularity (sin q5 ~ 0) q6 = 0 is chosen, or the nearest 5 deg step from it where q6 = 0
// leaves the elbow out of reach. Unreachable pose -> empty. Throws CheckError
// on a non-finite or non-rigid X_BF, inverted limits or a DH set without the UR structure.
std::vector<Ur10Joints> Ur10IkAll(const Eigen::Isometry3d& X_BF, const Ur10JointLimits& lim = {},
                                  const Ur10Dh& dh = {});

// Default weights of the nearest-solution distance: 1 / max joint speed (s/rad), so the
// distance sum_i (w_i dq_i)^2 is in s^2 and favours moving the slow big joints less.
Ur10Joints Ur10DefaultIkWeights();

// The IK solution nearest q_ref in sum_i (w_i dq_i)^2, each joint choosing among its
// 2 pi-equivalents within the limits; at the wrist singularity q6 is taken from q_ref (with
// the same fallback). Near it (|sin q5| < ~1e-6) the pose fixes the joints only to about
// 1e-13 / |sin q5| rad, though the returned pose stays exact.
// nullopt when no solution lies within the limits.
std::optional<Ur10Joints> Ur10IkNearest(const Eigen::Isometry3d& X_BF, const Ur10Joints& q_ref,
                                        const Ur10JointLimits& lim = {}, const Ur10Dh& dh = {});
std::optional<Ur10Joints> Ur10IkNearestWeighted(const Eigen::Isometry3d& X_BF,
                                                const Ur10Joints& q_ref,
                                                const Ur10Joints& weights,
                                                const Ur10JointLimits& lim = {},
                                                const Ur10Dh& dh = {});

}  // namespace pb
