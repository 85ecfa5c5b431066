#include "pipeline/pick/handle_feasibility.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "pipeline/core/check.h"

namespace pb {
namespace {

// The first collision along a trajectory, sampled every dt, or an empty string.
std::string CollisionAlong(const JointTrajectory& traj, double opening, const PickCell& cell,
                           const PickConfig& cfg, const char* segment) {
  const double T = traj.duration();
  const int n = std::max(1, static_cast<int>(std::ceil(T / cfg.check_dt)));
  for (int i = 0; i <= n; ++i) {
    const double t = T * i / n;
    const CollisionReport r =
        CheckConfiguration(cell.robot, cell.geometry, traj.Position(t), opening, cfg.collision_margin);
    if (r.collides) {
      std::ostringstream os;
      os << segment << ": " << r.robot_part << " reaches " << r.obstacle << " (clearance "
         << r.clearance * 1000 << " mm) at " << static_cast<int>(100.0 * i / n) << " %";
      return os.str();
    }
  }
  return "";
}

}  // namespace

TrajectoryLimits JointLimitsFor(const PickConfig& cfg) {
  TrajectoryLimits l;
  l.speed_scale = cfg.joint_speed_scale;
  return l;
}

namespace {

CartesianLimits LineLimits(double speed) {
  CartesianLimits c;
  c.max_speed = speed;
  return c;
}

}  // namespace

HandlePlan PlanHandle(const GraspHandle& h, const Ur10Joints& q_now, const PickCell& cell,
                      const PickConfig& cfg) {
  HandlePlan p;
  if (!h.X_BT.matrix().allFinite()) {
    p.reason = "handle pose is not finite";
    return p;
  }
  if (!(h.width > 0) || h.width > cell.gripper.max_opening) {
    std::ostringstream os;
    os << "width " << h.width * 1000 << " mm outside the gripper's 0-" << cell.gripper.max_opening * 1000 << " mm";
    p.reason = os.str();
    return p;
  }
  p.opening = std::min(cell.gripper.max_opening, h.width + cfg.open_clearance);
  // The pads' centre (TCP) sits TcpDepth(opening) along z from the flange; aim it at the
  // handle for the closed width, so the pads are centred once they touch.
  const Eigen::Isometry3d X_BF = h.X_BT * Eigen::Translation3d(0, 0, -cell.gripper.TcpDepth(h.width));
  if (!Ur10IkNearest(X_BF, q_now, {}, cell.robot.dh)) {
    p.reason = "grasp pose has no IK solution";
    return p;
  }
  // Pre-grasp: pregrasp_offset back along the approach. The arm enters the bin straight along
  // the bin's x axis, from an entry pose in front of the opening to the pre-grasp, already
  // turned to the handle's orientation; the joint move (not a straight line) ends at a
  // staging pose further out.
  const Eigen::Isometry3d X_BF_pre = X_BF * Eigen::Translation3d(0, 0, -cfg.pregrasp_offset);
  const Eigen::Vector3d x_bin = cell.X_BN.linear().col(0);
  const Eigen::Vector3d pre_tcp_N =
      cell.X_BN.inverse() * (X_BF_pre * Eigen::Vector3d(0, 0, cell.gripper.TcpDepth(p.opening)));
  const double front_x = -cell.bin_interior.x() / 2 - cfg.entry_clearance;
  Eigen::Isometry3d X_BF_entry = X_BF_pre;
  X_BF_entry.translation() -= std::max(0.0, pre_tcp_N.x() - front_x) * x_bin;
  // Enter high enough for the fingers to clear the lip, then slope down to the pre-grasp.
  const double entry_z = std::min(std::max(pre_tcp_N.z(), cfg.entry_height), cell.bin_interior.z() / 2);
  X_BF_entry.translation() += std::max(0.0, entry_z - pre_tcp_N.z()) * cell.X_BN.linear().col(2);
  Eigen::Isometry3d X_BF_stage = X_BF_entry;
  X_BF_stage.translation() -= cfg.staging_distance * x_bin;
  // Every IK branch of the staging pose, nearest first: the nearest one may put the wrist
  // under the tool where the bin's lip is, another clear above it.
  std::vector<Ur10Joints> branches;
  for (Ur10Joints q : Ur10IkAll(X_BF_stage, {}, cell.robot.dh)) {
    for (int j = 0; j < 6; ++j) {
      // The 2 pi equivalent nearest the current configuration, within the limits.
      while (q[j] - q_now[j] > M_PI && q[j] - 2 * M_PI >= -kUr10JointPositionLimit) q[j] -= 2 * M_PI;
      while (q_now[j] - q[j] > M_PI && q[j] + 2 * M_PI <= kUr10JointPositionLimit) q[j] += 2 * M_PI;
    }
    branches.push_back(q);
  }
  if (branches.empty()) {
    p.reason = "pre-grasp has no IK solution (staging pose)";
    return p;
  }
  const Ur10Joints w = Ur10DefaultIkWeights();
  std::sort(branches.begin(), branches.end(), [&](const Ur10Joints& a, const Ur10Joints& b) {
    return (w.cwiseProduct(a - q_now)).squaredNorm() < (w.cwiseProduct(b - q_now)).squaredNorm();
  });
  const HandlePlan base = p;
  auto plan_from = [&](const Ur10Joints& q_stage) -> HandlePlan {
    HandlePlan p = base;
    const TrajectoryLimits jl = JointLimitsFor(cfg);
    p.to_pregrasp = PlanJointMove(q_now, q_stage, jl);
    if (auto c = CollisionAlong(p.to_pregrasp, p.opening, cell, cfg, "move to staging"); !c.empty()) {
      p.reason = c;
      return p;
    }
    for (const Eigen::Isometry3d* goal : std::initializer_list<const Eigen::Isometry3d*>{&X_BF_entry, &X_BF_pre}) {
      CartesianPlan in = PlanCartesianLine(p.to_pregrasp.end(), *goal, jl, LineLimits(cfg.lift_speed), cell.robot.dh);
      if (!in.ok) {
        p.reason = "to pre-grasp: " + in.reason;
        return p;
      }
      if (auto c = CollisionAlong(in.trajectory, p.opening, cell, cfg, "to pre-grasp"); !c.empty()) {
        p.reason = c;
        return p;
      }
      p.to_pregrasp.Append(in.trajectory);
    }
    const Ur10Joints q_pre_v = p.to_pregrasp.end();
    const Ur10Joints* q_pre = &q_pre_v;
    CartesianPlan approach = PlanCartesianLine(*q_pre, X_BF, jl, LineLimits(cfg.approach_speed), cell.robot.dh);
    if (!approach.ok) {
      p.reason = "approach: " + approach.reason;
      return p;
    }
    p.approach = approach.trajectory;
    if (auto c = CollisionAlong(p.approach, p.opening, cell, cfg, "approach"); !c.empty()) {
      p.reason = c;
      return p;
    }
    // Lift straight up in the bin frame, as high as the bin above allows (down to min_lift).
    const Eigen::Vector3d up_B = cell.X_BN.linear().col(2);
    const Eigen::Vector3d out_B = -cell.X_BN.linear().col(0);
    std::string lift_reason;
    for (double lift = cfg.lift_height; lift >= cfg.min_lift - 1e-9; lift -= 0.01) {
      Eigen::Isometry3d X_BF_lift = X_BF;
      X_BF_lift.translation() += lift * up_B;
      CartesianPlan l = PlanCartesianLine(p.approach.end(), X_BF_lift, jl, LineLimits(cfg.lift_speed), cell.robot.dh);
      if (!l.ok) {
        lift_reason = "lift: " + l.reason;
        continue;
      }
      if (auto c = CollisionAlong(l.trajectory, h.width, cell, cfg, "lift"); !c.empty()) {
        lift_reason = c;
        continue;
      }
      Eigen::Isometry3d X_BF_out = X_BF_lift;
      X_BF_out.translation() += cfg.retreat_distance * out_B;
      CartesianPlan r = PlanCartesianLine(l.trajectory.end(), X_BF_out, jl, LineLimits(cfg.lift_speed), cell.robot.dh);
      if (!r.ok) {
        lift_reason = "retreat: " + r.reason;
        continue;
      }
      if (auto c = CollisionAlong(r.trajectory, h.width, cell, cfg, "retreat"); !c.empty()) {
        lift_reason = c;
        continue;
      }
      p.lift = l.trajectory;
      p.retreat = r.trajectory;
      p.lift_height = lift;
      return p;
    }
    p.reason = lift_reason.empty() ? "no lift fits" : lift_reason;
    return p;

  };
  std::string first_reason;
  const int n_branches = std::min<int>(cfg.max_branches, static_cast<int>(branches.size()));
  for (int b = 0; b < n_branches; ++b) {
    HandlePlan r = plan_from(branches[b]);
    if (r.reason.empty()) return r;
    if (first_reason.empty()) first_reason = r.reason;
  }
  p.reason = first_reason;
  return p;
}

}  // namespace pb
