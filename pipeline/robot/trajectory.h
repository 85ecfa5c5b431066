// Joint trajectories for the UR10: time-parametrised paths in joint space that the pick cycle
// hands to an Arm, planned so that every joint stays within its position, velocity and
// acceleration limits. Two planners: a synchronised point-to-point joint move (movej) and a
// straight Cartesian line of the flange (movel), which fails with a reason instead of
// throwing when the line is unreachable, crosses a singularity or leaves the joint limits.
//
// Units: rad, rad/s, rad/s^2 for joints; m, m/s, m/s^2 for the flange; s for time.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/robot/ur10_kinematics.h"

namespace pb {

// kUr10MaxJointSpeed as a vector, rad/s.
inline Ur10Joints Ur10MaxJointSpeedVector() {
  return Eigen::Map<const Ur10Joints>(kUr10MaxJointSpeed.data());
}

struct CartesianLimits;
struct CartesianPlan;

struct TrajectoryLimits {
  Ur10Joints max_velocity = Ur10MaxJointSpeedVector();  // rad/s, > 0
  // rad/s^2, > 0. A chosen value, not a hardware figure: UR's default movej acceleration is
  // 1.4 rad/s^2; the true per-joint maxima (payload dependent) are unverified.
  Ur10Joints max_acceleration = (Ur10Joints() << 2.0, 2.0, 3.0, 4.0, 4.0, 4.0).finished();
  Ur10JointLimits position;  // rad
  // (0, 1]: the speed slider. Scales velocities by it and accelerations by its square, so a
  // slower trajectory traces the same path; PlanCartesianLine scales its Cartesian limits too.
  double speed_scale = 1.0;
};

// A time-parametrised joint trajectory made of segments that start and end at rest. Each
// segment is a geometric path q(u), u in [0, 1], in joint space (a straight joint-space line,
// or a C2 cubic spline through densely sampled configurations of a Cartesian path), timed
// by a trapezoidal (or triangular) law u(t). Time t runs from 0 to duration(); queries
// outside are clamped, so before 0 and after the end the arm rests.
class JointTrajectory {
 public:
  JointTrajectory() = default;  // empty: no configuration at all

  // A zero-duration trajectory resting at q.
  static JointTrajectory Hold(const Ur10Joints& q);

  double duration() const { return duration_; }  // s
  bool empty() const { return segments_.empty(); }
  // First and last configuration; throw CheckError when empty.
  Ur10Joints start() const;
  Ur10Joints end() const;

  // rad, rad/s, rad/s^2 at time t (s). Throw CheckError when empty.
  Ur10Joints Position(double t) const;
  Ur10Joints Velocity(double t) const;
  Ur10Joints Acceleration(double t) const;

  // Appends next after the end of this one (next starts at rest where this ends, within
  // 1e-9 rad per joint, else CheckError). Appending to an empty trajectory copies next.
  void Append(const JointTrajectory& next);

  // Positions every dt seconds from 0, including the end (so the last gap may be shorter).
  std::vector<Ur10Joints> Sample(double dt) const;

 private:
  // One rest-to-rest piece. The path goes through knots[k] at u = k / n (n = knots - 1):
  // linear for n = 1, otherwise cubic Hermite with the C2 spline slopes dq/du at the knots.
  struct Segment {
    double t0 = 0.0;        // s, start time within the trajectory
    double duration = 0.0;  // s
    double accel = 0.0;     // 1/s^2, |d2u/dt2| during the ramps
    double t_ramp = 0.0;    // s, length of the acceleration (= deceleration) ramp
    double rate = 0.0;      // 1/s, du/dt while cruising (= accel * t_ramp)
    std::vector<Ur10Joints> knots;
    std::vector<Ur10Joints> slopes;
  };
  // The path and its first two derivatives in u at one u.
  struct PathPoint {
    Ur10Joints q, dq_du, d2q_du2;
  };

  static JointTrajectory FromSegment(Segment segment);
  // The segment at time t and the time within it (clamped to the segment).
  std::pair<const Segment*, double> SegmentAt(double t) const;
  static PathPoint EvalPath(const Segment& s, double u);
  static void EvalTiming(const Segment& s, double t_local, double* u, double* du, double* d2u);

  std::vector<Segment> segments_;
  double duration_ = 0.0;

  friend JointTrajectory PlanJointMove(const Ur10Joints&, const Ur10Joints&,
                                       const TrajectoryLimits&);
  friend CartesianPlan PlanCartesianLine(const Ur10Joints&, const Eigen::Isometry3d&,
                                         const TrajectoryLimits&, const CartesianLimits&, const Ur10Dh&);
};

// Synchronised point-to-point move along the straight joint-space line: all joints start and
// stop together, each within its velocity and acceleration limits, and the joint that limits
// the move saturates its limit (time-optimal for this path). from == to gives a zero-duration
// trajectory. Throws CheckError if from/to are not finite or outside the position limits, or
// the limits are invalid.
JointTrajectory PlanJointMove(const Ur10Joints& from, const Ur10Joints& to,
                              const TrajectoryLimits& limits = {});

struct CartesianLimits {
  double max_speed = 0.25;        // m/s, flange origin
  double max_acceleration = 1.0;  // m/s^2, flange origin
  double step = 0.005;            // m between IK samples along the line
  // rad a joint may move between consecutive samples; more is a branch flip or singularity.
  double max_joint_step = 0.05;
};

struct CartesianPlan {
  bool ok = false;
  // Why not, e.g. "no IK solution for the goal (p_BF = ...): out of reach",
  // "no IK solution at 42 % of the line (p_BF = ...)",
  // "joint 4 jumps 1.5 rad between samples at 50 % of the line (wrist singularity, ...)",
  // "joint 2 leaves its position limits at 10 % of the line (...)". Empty when ok.
  std::string reason;
  JointTrajectory trajectory;  // valid when ok
};

// Straight line of the flange from Ur10Fk(q_start) to X_BF_goal: position linear, orientation
// by slerp, sampled every cart.step m and at least every 2 deg of rotation; each sample takes
// the IK solution nearest the previous one. The joint path is the C2 cubic spline through the
// samples, so between them the flange leaves the line slightly (~1e-9 m for the defaults;
// checked at every interval midpoint against 1e-4 m and 1e-3 rad). One trapezoidal timing law
// along the line keeps the flange within max_speed/max_acceleration (times speed_scale, resp.
// its square) and every joint within its limits, curvature term included; it is not
// time-optimal when the joints bind (the limiting joint gets to ~70-100 % of its limit).
// Returns ok = false with a reason when the goal or a sample has no IK solution, a joint
// jumps more than max_joint_step between samples, a joint leaves its position limits, or the
// flange strays from the line between samples; throws CheckError only for invalid arguments
// (non-finite or out-of-limits q_start, non-finite or non-rigid goal, bad limits). `dh` is the
// arm's (calibrated) kinematics.
CartesianPlan PlanCartesianLine(const Ur10Joints& q_start, const Eigen::Isometry3d& X_BF_goal,
                                const TrajectoryLimits& joint_limits = {},
                                const CartesianLimits& cart = {}, const Ur10Dh& dh = {});

}  // namespace pb
