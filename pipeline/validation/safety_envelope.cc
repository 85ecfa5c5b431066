#include "pipeline/validation/safety_envelope.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "pipeline/core/check.h"

namespace pb {

SafetyEnvelope MeasureSafetyEnvelope(const std::vector<PlannedPick>& picks, const PickCell& cell,
                                     const PickConfig& pick, double dt) {
  PB_CHECK(dt > 0, "dt must be > 0, got " << dt);
  SafetyEnvelope e;
  e.picks = static_cast<int>(picks.size());
  e.speed_limit = Ur10MaxJointSpeedVector() * pick.joint_speed_scale;
  e.required_clearance = pick.collision_margin;
  const char* kinds[] = {"to_pregrasp", "approach", "lift", "retreat"};
  for (const char* k : kinds) {
    MotionEnvelope me;
    me.motion = k;
    e.motions.push_back(me);
  }
  const SafetyConfig& lim = cell.safety;
  auto violation = [&](const std::string& what) {
    if (e.violations.size() < 20 &&
        std::find(e.violations.begin(), e.violations.end(), what) == e.violations.end())
      e.violations.push_back(what);
  };
  for (const PlannedPick& p : picks) {
    const JointTrajectory* trajs[] = {&p.plan->to_pregrasp, &p.plan->approach, &p.plan->lift, &p.plan->retreat};
    for (int m = 0; m < 4; ++m) {
      const JointTrajectory& traj = *trajs[m];
      if (traj.empty()) continue;
      MotionEnvelope& me = e.motions[m];
      ++me.count;
      const double opening = m < 2 ? p.plan->opening : p.closed_width;
      const double T = traj.duration();
      const int n = std::max(1, static_cast<int>(std::ceil(T / dt)));
      Eigen::Vector3d prev = Eigen::Vector3d::Zero();
      for (int i = 0; i <= n; ++i) {
        const double t = T * i / n;
        const Ur10Joints q = traj.Position(t), qd = traj.Velocity(t);
        const Eigen::Vector3d p_F = Ur10Fk(q, cell.robot.dh).translation();
        if (i > 0) me.max_flange_speed = std::max(me.max_flange_speed, (p_F - prev).norm() / (T / n));
        prev = p_F;
        e.q_min = e.q_min.cwiseMin(q);
        e.q_max = e.q_max.cwiseMax(q);
        e.flange_min = e.flange_min.cwiseMin(p_F);
        e.flange_max = e.flange_max.cwiseMax(p_F);
        me.max_speed = me.max_speed.cwiseMax(qd.cwiseAbs());
        for (int j = 0; j < 6; ++j) {
          if (q[j] < lim.joint_lower[j] || q[j] > lim.joint_upper[j]) {
            std::ostringstream os;
            os << kinds[m] << ": joint " << j + 1 << " at " << q[j] << " rad outside [" << lim.joint_lower[j]
               << ", " << lim.joint_upper[j] << "]";
            violation(os.str());
          }
          if (std::abs(qd[j]) > e.speed_limit[j] * (1 + 1e-6)) {
            std::ostringstream os;
            os << kinds[m] << ": joint " << j + 1 << " speed " << std::abs(qd[j]) << " rad/s above "
               << e.speed_limit[j];
            violation(os.str());
          }
        }
        for (int a = 0; a < 3; ++a)
          if (p_F[a] < lim.workspace_min[a] || p_F[a] > lim.workspace_max[a]) {
            std::ostringstream os;
            os << kinds[m] << ": flange " << "xyz"[a] << " = " << p_F[a] << " m outside the workspace ["
               << lim.workspace_min[a] << ", " << lim.workspace_max[a] << "]";
            violation(os.str());
          }
        const CollisionReport r = CheckConfiguration(cell.robot, cell.geometry, q, opening, 0.0);
        if (r.clearance < me.min_clearance) {
          me.min_clearance = r.clearance;
          me.closest = r.robot_part + " vs " + r.obstacle;
        }
      }
      if (me.min_clearance < pick.collision_margin) {
        std::ostringstream os;
        os << kinds[m] << ": " << me.closest << " clearance " << me.min_clearance * 1000 << " mm below the margin "
           << pick.collision_margin * 1000 << " mm";
        violation(os.str());
      }
    }
  }
  for (const auto& me : e.motions) {
    e.max_speed = e.max_speed.cwiseMax(me.max_speed);
    if (me.min_clearance < e.min_clearance) e.min_clearance = me.min_clearance, e.closest = me.closest;
  }
  if (lim.speed_fraction > lim.max_speed_fraction) {
    std::ostringstream os;
    os << "safety.speed_fraction " << lim.speed_fraction << " above safety.max_speed_fraction "
       << lim.max_speed_fraction;
    violation(os.str());
  }
  return e;
}

}  // namespace pb
