#include "pipeline/pick/handle_feasibility.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "pipeline/core/check.h"

namespace pb {

namespace {

constexpr const char* kHeld = "held object";
// Scene checks along a line every this many trajectory samples (check_dt each): 5 mm of
// flange travel at the default 0.1 m/s, about the voxel edge; the scene margin covers half.
constexpr int kSceneEvery = 5;
// The held object may touch what it rested against (the map's voxels reach up to half a voxel
// past a surface, true shapes touch or sink a millimetre into each other), not sink into it.
constexpr double kPayloadTouch = 0.003;  // m

CartesianLimits LineLimits(double speed) {
  CartesianLimits c;
  c.max_speed = speed;
  return c;
}

// The box of a known object's hull (or size) in its own frame: centre offset and half extents.
std::pair<Eigen::Vector3d, Eigen::Vector3d> ObjectBox(const TrueObject& o) {
  if (o.surface_points && !o.surface_points->empty()) {
    Eigen::Vector3d lo = o.surface_points->front(), hi = lo;
    for (const auto& p : *o.surface_points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    return {0.5 * (lo + hi), 0.5 * (hi - lo)};
  }
  return {Eigen::Vector3d::Zero(), 0.5 * o.size};
}

// Everything one handle's checks need: the cell, the scene, the held object.
struct Checker {
  const PickCell& cell;
  const PickConfig& cfg;
  const PlanScene& scene;
  RobotCollisionModel holding;  // cell.robot plus the held object (a box fixed in F)
  double width = 0;             // m, the handle's span: the pads' opening once closed

  std::string At(const Ur10Joints& q, double opening, bool held, bool skip_target, bool scene_too) const {
    const RobotCollisionModel& robot = held ? holding : cell.robot;
    const CollisionReport r = CheckConfiguration(cell.robot, cell.geometry, q, opening, cfg.collision_margin);
    if (r.collides) {
      std::ostringstream os;
      os << r.robot_part << " reaches " << r.obstacle << " (clearance " << r.clearance * 1000 << " mm)";
      return os.str();
    }
    if (held) {
      // The held object starts on what it rested on (the bin's floor, a wall): it may touch
      // the boards (kPayloadTouch, as against the scene), not sink into them.
      std::vector<std::string> others;
      for (const RobotPart& part : cell.robot.parts) others.push_back(part.name);
      const CollisionReport hr = CheckConfiguration(holding, cell.geometry, q, opening, 0.0, others);
      if (hr.clearance < -kPayloadTouch) {
        std::ostringstream os;
        os << hr.robot_part << " reaches " << hr.obstacle << " (clearance " << hr.clearance * 1000 << " mm)";
        return os.str();
      }
    }
    if (!scene_too || !scene.obstacles) return "";
    // Held, the target leaves with the fingers; without its shape (a perception planner that
    // fits none yet) the map cannot tell its voxels from a neighbour's beyond the pads, so the
    // lift and retreat are checked against the cell only (the approach and close are not).
    if (held && !scene.target_model) return "";
    std::vector<PlacedPart> parts = PlaceRobot(robot, q, opening);
    std::vector<PlacedPart> payload;
    if (held) {
      payload.push_back(parts.back());
      parts.pop_back();
    }
    const std::vector<std::string> skip = skip_target || held ? std::vector<std::string>{scene.target}
                                                               : std::vector<std::string>{};
    SceneHit h = scene.obstacles->Check(parts, cfg.scene_margin - cfg.push_allowance, skip);
    if (!h.collides && !payload.empty())
      h = scene.obstacles->Check(payload, -kPayloadTouch - cfg.push_allowance, skip);
    if (!h.collides) return "";
    return h.part + " reaches " + h.obstacle;
  }

  // The first collision along a trajectory, sampled every check_dt, or "".
  std::string Along(const JointTrajectory& traj, double opening, bool held, bool skip_target,
                    const char* segment) const {
    const double T = traj.duration();
    const int n = std::max(1, static_cast<int>(std::ceil(T / cfg.check_dt)));
    for (int i = 0; i <= n; ++i) {
      const bool scene_too = i % kSceneEvery == 0 || i == n;
      const std::string c = At(traj.Position(T * i / n), opening, held, skip_target, scene_too);
      if (!c.empty()) {
        std::ostringstream os;
        os << segment << ": " << c << " at " << static_cast<int>(100.0 * i / n) << " %";
        return os.str();
      }
    }
    return "";
  }
};

// Every IK branch of X_BF, each turned to the 2 pi equivalent nearest q_ref within the limits,
// nearest first.
std::vector<Ur10Joints> BranchesNear(const Eigen::Isometry3d& X_BF, const Ur10Joints& q_ref, const Ur10Dh& dh) {
  std::vector<Ur10Joints> branches;
  for (Ur10Joints q : Ur10IkAll(X_BF, {}, dh)) {
    for (int j = 0; j < 6; ++j) {
      while (q[j] - q_ref[j] > M_PI && q[j] - 2 * M_PI >= -kUr10JointPositionLimit) q[j] -= 2 * M_PI;
      while (q_ref[j] - q[j] > M_PI && q[j] + 2 * M_PI <= kUr10JointPositionLimit) q[j] += 2 * M_PI;
    }
    branches.push_back(q);
  }
  const Ur10Joints w = Ur10DefaultIkWeights();
  std::sort(branches.begin(), branches.end(), [&](const Ur10Joints& a, const Ur10Joints& b) {
    return (w.cwiseProduct(a - q_ref)).squaredNorm() < (w.cwiseProduct(b - q_ref)).squaredNorm();
  });
  return branches;
}

// The poses of one handle's pick, in B.
struct Poses {
  double opening = 0;
  Eigen::Isometry3d X_BF, X_BF_pre;
  // Entries tried in order: the flange where the hand crosses the bin's front, and the staging
  // pose further out where the joint move ends.
  struct Entry {
    std::string name;
    Eigen::Isometry3d X_BF_entry, X_BF_stage;
  };
  std::vector<Entry> entries;
};

Poses MakePoses(const GraspHandle& h, const PickCell& cell, const PickConfig& cfg) {
  Poses p;
  p.opening = std::min(cell.gripper.max_opening, h.width + cfg.open_clearance);
  // The pads' centre (TCP) sits TcpDepth(opening) along z from the flange; aim it at the
  // handle for the closed width, so the pads are centred once they touch.
  p.X_BF = h.X_BT * Eigen::Translation3d(0, 0, -cell.gripper.TcpDepth(h.width));
  p.X_BF_pre = p.X_BF * Eigen::Translation3d(0, 0, -cfg.pregrasp_offset);
  const Eigen::Isometry3d X_NB = cell.X_BN.inverse();
  const Eigen::Vector3d x_bin = cell.X_BN.linear().col(0), z_bin = cell.X_BN.linear().col(2);
  const Eigen::Vector3d pre_tcp_N = X_NB * (p.X_BF_pre * Eigen::Vector3d(0, 0, cell.gripper.TcpDepth(p.opening)));
  const double front_x = -cell.bin_interior.x() / 2 - cfg.entry_clearance;
  // Level: in front of the opening at the pre-grasp's height (at least entry_height, for the
  // fingers to clear the lip), then a line sloping down to the pre-grasp.
  Poses::Entry level{"level", p.X_BF_pre, {}};
  level.X_BF_entry.translation() -= std::max(0.0, pre_tcp_N.x() - front_x) * x_bin;
  const double entry_z = std::min(std::max(pre_tcp_N.z(), cfg.entry_height), cell.bin_interior.z() / 2);
  level.X_BF_entry.translation() += std::max(0.0, entry_z - pre_tcp_N.z()) * z_bin;
  level.X_BF_stage = level.X_BF_entry;
  level.X_BF_stage.translation() -= cfg.staging_distance * x_bin;
  // Along the approach: the approach line itself, back out through the opening (for a
  // tilted approach, the hand then never turns inside the bin).
  const Eigen::Vector3d a_N = X_NB.linear() * h.approach();
  std::optional<Poses::Entry> along;
  if (a_N.x() > 0.2 && a_N.z() < -0.15 && pre_tcp_N.x() > front_x) {
    const double s = (pre_tcp_N.x() - front_x) / a_N.x();
    const Eigen::Vector3d cross_N = pre_tcp_N - s * a_N;
    if (cross_N.z() > 0 && cross_N.z() < cell.bin_interior.z()) {
      Poses::Entry e{"along the approach", p.X_BF_pre, {}};
      e.X_BF_entry.translation() -= s * h.approach();
      e.X_BF_stage = e.X_BF_entry;
      e.X_BF_stage.translation() -= cfg.staging_distance * x_bin;
      along = e;
    }
  }
  if (along) p.entries.push_back(*along);
  p.entries.push_back(level);
  return p;
}

// The held object as a box in F: the target's known shape, else the part between the pads.
CollisionPrimitive PayloadInFlange(const GraspHandle& h, const Eigen::Isometry3d& X_BF, const PlanScene& scene,
                                   const GripperSpec& g) {
  CollisionPrimitive box;
  box.shape = CollisionShape::kBox;
  const Eigen::Isometry3d X_FB = X_BF.inverse();
  if (scene.target_model && scene.target_model->radius > 0 &&
      (scene.target_model->shape == Shape::kSphere || scene.target_model->shape == Shape::kCylinder)) {
    // Its true primitive: a sphere (a capsule of no length) or a cylinder along its z. A box
    // around a turned sphere would reach into the floor it rests on.
    const TrueObject& o = *scene.target_model;
    const Eigen::Isometry3d X_FO = X_FB * o.X_BO;
    CollisionPrimitive p;
    p.radius = o.radius;
    if (o.shape == Shape::kSphere) {
      p.shape = CollisionShape::kCapsule;
      p.p0 = p.p1 = X_FO.translation();
    } else {
      p.shape = CollisionShape::kCylinder;
      p.p0 = X_FO * Eigen::Vector3d(0, 0, -o.height / 2);
      p.p1 = X_FO * Eigen::Vector3d(0, 0, o.height / 2);
    }
    return p;
  }
  if (scene.target_model) {
    const auto [centre, half] = ObjectBox(*scene.target_model);
    box.X_AP = X_FB * scene.target_model->X_BO * Eigen::Translation3d(centre);
    box.half_extents = half;
  } else {
    box.X_AP = X_FB * h.X_BT;
    box.half_extents = Eigen::Vector3d(g.finger_width / 2, h.width / 2, g.finger_depth / 2);
  }
  return box;
}

// Where the handle's target is: the region between the pads, and the target's known box.
std::vector<OrientedBox> TargetRegions(const GraspHandle& h, const PickCell& cell, const PickConfig& cfg,
                                       const PlanScene& scene) {
  std::vector<OrientedBox> regions{TargetRegion(h, cell.gripper, cfg.target_margin)};
  if (scene.target_model) {
    const auto [centre, half] = ObjectBox(*scene.target_model);
    OrientedBox b;
    b.X_BO = scene.target_model->X_BO * Eigen::Translation3d(centre);
    b.half = half.array() + cfg.target_margin;
    regions.push_back(b);
  }
  return regions;
}

std::optional<SceneObstacles::TargetExclusion> Exclude(const GraspHandle& h, const PickCell& cell,
                                                       const PickConfig& cfg, const PlanScene& scene) {
  if (!scene.obstacles) return std::nullopt;
  return std::optional<SceneObstacles::TargetExclusion>(std::in_place, *scene.obstacles,
                                                        TargetRegions(h, cell, cfg, scene), scene.target, false);
}

// The rack's front face in the bin frame (x): where the lip's front is; the interior's front
// when the cell has no boards there.
double FrontOfRack(const PickCell& cell) {
  const Eigen::Isometry3d X_NB = cell.X_BN.inverse();
  double front = -cell.bin_interior.x() / 2;
  for (const CellBox& b : cell.geometry.boxes) {
    if (b.name.rfind("rack_", 0) != 0) continue;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner((c & 1 ? 1 : -1) * b.half_extents.x(), (c & 2 ? 1 : -1) * b.half_extents.y(),
                                   (c & 4 ? 1 : -1) * b.half_extents.z());
      front = std::min(front, (X_NB * (b.X_BO * corner)).x());
    }
  }
  return std::max(front, -cell.bin_interior.x() / 2 - 0.1);
}

std::string WidthProblem(const GraspHandle& h, const PickCell& cell) {
  if (!h.X_BT.matrix().allFinite()) return "handle pose is not finite";
  if (!(h.width > 0) || h.width > cell.gripper.max_opening) {
    std::ostringstream os;
    os << "width " << h.width * 1000 << " mm outside the gripper's 0-" << cell.gripper.max_opening * 1000 << " mm";
    return os.str();
  }
  return "";
}

}  // namespace

TrajectoryLimits JointLimitsFor(const PickConfig& cfg) {
  TrajectoryLimits l;
  l.speed_scale = cfg.joint_speed_scale;
  return l;
}

OrientedBox TargetRegion(const GraspHandle& h, const GripperSpec& g, double margin) {
  // Across: the span plus the margin; along x: the pads' width plus the margin; along the
  // approach: from the pads' top edge (grown by the margin) to 3 cm past their bottom edge,
  // where the fingertips go while they close.
  OrientedBox b;
  const double z_lo = -g.finger_depth / 2 - margin, z_hi = g.finger_depth / 2 + 0.03;
  b.X_BO = h.X_BT * Eigen::Translation3d(0, 0, 0.5 * (z_lo + z_hi));
  b.half = Eigen::Vector3d(g.finger_width / 2 + margin, h.width / 2 + margin, 0.5 * (z_hi - z_lo));
  return b;
}

std::vector<HandleScreen> ScreenHandles(const std::vector<GraspHandle>& handles, const Ur10Joints& q_now,
                                        const PickCell& cell, const PickConfig& cfg, const PlanScene& scene) {
  std::vector<HandleScreen> out(handles.size());
  constexpr double kSceneCap = 0.02, kCellCap = 0.03;  // m: more clearance than this ranks the same
  const std::vector<std::string> gripper_parts = {"rg2_left_pad_col", "rg2_right_pad_col", "rg2_left_link_col",
                                                  "rg2_right_link_col", "rg2_housing_col", "rg2_fork_col",
                                                  "wrist_camera_housing"};
  const int n = static_cast<int>(handles.size());
  for (int i = 0; i < n; ++i) {
    const GraspHandle& h = handles[i];
    HandleScreen& s = out[i];
    if (s.reason = WidthProblem(h, cell); !s.reason.empty()) continue;
    const Poses p = MakePoses(h, cell, cfg);
    const auto exclusion = Exclude(h, cell, cfg, scene);
    Checker ck{cell, cfg, scene, cell.robot, h.width};
    // The grasp: some IK branch clear of the cell and of the scene at the approach opening.
    // The reason reported is the nearest branch's, unless a farther one clears the cell and
    // only the scene is in the way (that says more).
    std::string first, first_scene;
    std::optional<Ur10Joints> q_grasp;
    int branches = 0;
    for (const Ur10Joints& q : BranchesNear(p.X_BF, q_now, cell.robot.dh)) {
      ++branches;
      const std::string c = ck.At(q, p.opening, false, false, true);
      if (c.empty()) {
        q_grasp = q;
        break;
      }
      if (first.empty()) first = c;
      if (first_scene.empty() && ck.At(q, p.opening, false, false, false).empty()) first_scene = c;
    }
    if (!q_grasp) {
      s.reason = branches == 0 ? "grasp pose has no IK solution"
                               : "at the grasp (" + std::to_string(branches) + " IK branches): " +
                                     (first_scene.empty() ? first : first_scene);
      continue;
    }
    const std::optional<Ur10Joints> q_pre = Ur10IkNearest(p.X_BF_pre, *q_grasp, {}, cell.robot.dh);
    if (!q_pre) {
      s.reason = "pre-grasp has no IK solution";
      continue;
    }
    if (std::string c = ck.At(*q_pre, p.opening, false, false, true); !c.empty()) {
      s.reason = "at the pre-grasp: " + c;
      continue;
    }
    s.cell_clearance = std::min({kCellCap,
                                 CheckConfiguration(cell.robot, cell.geometry, *q_grasp, p.opening, 0).clearance,
                                 CheckConfiguration(cell.robot, cell.geometry, *q_pre, p.opening, 0).clearance});
    s.scene_clearance = kSceneCap;
    if (scene.obstacles) {
      std::vector<PlacedPart> parts;
      for (const PlacedPart& part : PlaceRobot(cell.robot, *q_grasp, p.opening))
        if (std::find(gripper_parts.begin(), gripper_parts.end(), part.name) != gripper_parts.end())
          parts.push_back(part);
      s.scene_clearance = scene.obstacles->Clearance(parts, kSceneCap);
    }
    // The planner's order counts most; clearance breaks its near-ties and lifts a clear
    // handle over a crowded one a few places ahead.
    s.rank = 1.0 - static_cast<double>(i) / std::max(1, n) + 0.6 * s.scene_clearance / kSceneCap +
             0.3 * s.cell_clearance / kCellCap;
  }
  return out;
}

HandlePlan PlanHandle(const GraspHandle& h, const Ur10Joints& q_now, const PickCell& cell, const PickConfig& cfg,
                      const PlanScene& scene) {
  HandlePlan p;
  if (p.reason = WidthProblem(h, cell); !p.reason.empty()) return p;
  const Poses poses = MakePoses(h, cell, cfg);
  p.opening = poses.opening;
  const Eigen::Isometry3d& X_BF = poses.X_BF;
  if (!Ur10IkNearest(X_BF, q_now, {}, cell.robot.dh)) {
    p.reason = "grasp pose has no IK solution";
    return p;
  }
  const auto exclusion = Exclude(h, cell, cfg, scene);
  Checker ck{cell, cfg, scene, cell.robot, h.width};
  {
    RobotPart held;
    held.name = kHeld;
    held.mount = RobotPartMount::kDhFrame;
    held.dh_frame = 6;
    held.geometry = PayloadInFlange(h, X_BF, scene, cell.gripper);
    ck.holding.parts.push_back(held);
  }
  const TrajectoryLimits jl = JointLimitsFor(cfg);
  const Eigen::Vector3d up_B = cell.X_BN.linear().col(2);
  const Eigen::Vector3d out_B = -cell.X_BN.linear().col(0);
  const Eigen::Isometry3d X_NB = cell.X_BN.inverse();
  const double lip_front_x = FrontOfRack(cell);

  const HandlePlan base = p;
  auto plan_from = [&](const Poses::Entry& entry, const Ur10Joints& q_stage) -> HandlePlan {
    HandlePlan p = base;
    p.entry = entry.name;
    p.to_pregrasp = PlanJointMove(q_now, q_stage, jl);
    if (auto c = ck.Along(p.to_pregrasp, p.opening, false, false, "move to staging"); !c.empty()) {
      p.reason = c;
      return p;
    }
    for (const Eigen::Isometry3d* goal : {&entry.X_BF_entry, &poses.X_BF_pre}) {
      CartesianPlan in = PlanCartesianLine(p.to_pregrasp.end(), *goal, jl, LineLimits(cfg.lift_speed), cell.robot.dh);
      if (!in.ok) {
        p.reason = "to pre-grasp: " + in.reason;
        return p;
      }
      if (auto c = ck.Along(in.trajectory, p.opening, false, false, "to pre-grasp"); !c.empty()) {
        p.reason = c;
        return p;
      }
      p.to_pregrasp.Append(in.trajectory);
    }
    CartesianPlan approach = PlanCartesianLine(p.to_pregrasp.end(), X_BF, jl, LineLimits(cfg.approach_speed), cell.robot.dh);
    if (!approach.ok) {
      p.reason = "approach: " + approach.reason;
      return p;
    }
    p.approach = approach.trajectory;
    if (auto c = ck.Along(p.approach, p.opening, false, false, "approach"); !c.empty()) {
      p.reason = c;
      return p;
    }
    // Close: the fingers sweep from the opening to the span; the target's own region is left
    // out of the map, its known shape is what they close on.
    const Ur10Joints q_grasp = p.approach.end();
    for (int k = 1; k <= 3; ++k) {
      const double o = p.opening - (p.opening - h.width) * k / 3.0;
      if (auto c = ck.At(q_grasp, std::clamp(o, 0.0, cell.gripper.max_opening), false, true, true); !c.empty()) {
        p.reason = "close: " + c;
        return p;
      }
    }
    // Lift straight up as far as the bin above allows (down to min_lift), retreat until the
    // held object has left the bin, then rise outside to the planned lift.
    std::string lift_reason;
    // A straight line with the target held, at the lift speed, checked with the held object;
    // empty (lift_reason says why) when it cannot be planned or is not clear.
    auto held_line = [&](const Ur10Joints& from, const Eigen::Isometry3d& X_BF_goal,
                         const char* what) -> std::optional<JointTrajectory> {
      CartesianPlan m = PlanCartesianLine(from, X_BF_goal, jl, LineLimits(cfg.lift_speed), cell.robot.dh);
      if (!m.ok) {
        lift_reason = std::string(what) + ": " + m.reason;
        return std::nullopt;
      }
      if (auto c = ck.Along(m.trajectory, h.width, true, true, what); !c.empty()) {
        lift_reason = c;
        return std::nullopt;
      }
      return std::move(m.trajectory);
    };
    for (double lift = cfg.lift_height; lift >= cfg.min_lift - 1e-9; lift -= 0.01) {
      Eigen::Isometry3d X_BF_lift = X_BF;
      X_BF_lift.translation() += lift * up_B;
      const std::optional<JointTrajectory> l = held_line(q_grasp, X_BF_lift, "lift");
      if (!l) continue;
      // How far out: the held object's far end past the lip's front by retreat_margin.
      const CollisionPrimitive held_B = ck.holding.parts.back().geometry.Transformed(X_BF_lift);
      double far_x = -1e9;
      if (held_B.shape != CollisionShape::kBox) {
        for (const Eigen::Vector3d& e : {held_B.p0, held_B.p1}) far_x = std::max(far_x, (X_NB * e).x() + held_B.radius);
      } else {
        for (int c = 0; c < 8; ++c) {
          const Eigen::Vector3d corner((c & 1 ? 1 : -1) * held_B.half_extents.x(), (c & 2 ? 1 : -1) * held_B.half_extents.y(),
                                       (c & 4 ? 1 : -1) * held_B.half_extents.z());
          far_x = std::max(far_x, (X_NB * (held_B.X_AP * corner)).x());
        }
      }
      const double retreat = std::max(cfg.retreat_distance, far_x - lip_front_x + cfg.retreat_margin);
      Eigen::Isometry3d X_BF_out = X_BF_lift;
      X_BF_out.translation() += retreat * out_B;
      std::optional<JointTrajectory> retreat_traj = held_line(l->end(), X_BF_out, "retreat");
      if (!retreat_traj) continue;
      if (cfg.lift_height - lift > 1e-4) {
        Eigen::Isometry3d X_BF_up = X_BF_out;
        X_BF_up.translation() += (cfg.lift_height - lift) * up_B;
        const std::optional<JointTrajectory> u = held_line(retreat_traj->end(), X_BF_up, "rise after the retreat");
        if (!u) continue;
        retreat_traj->Append(*u);
      }
      p.lift = *l;
      p.retreat = *retreat_traj;
      p.lift_height = cfg.lift_height;
      p.bin_lift = lift;
      return p;
    }
    p.reason = lift_reason.empty() ? "no lift fits" : lift_reason;
    return p;
  };
  std::string first_reason;
  for (const Poses::Entry& entry : poses.entries) {
    const std::vector<Ur10Joints> branches = BranchesNear(entry.X_BF_stage, q_now, cell.robot.dh);
    if (branches.empty()) {
      if (first_reason.empty()) first_reason = "pre-grasp has no IK solution (staging pose, " + entry.name + " entry)";
      continue;
    }
    const int n_branches = std::min<int>(cfg.max_branches, static_cast<int>(branches.size()));
    for (int b = 0; b < n_branches; ++b) {
      HandlePlan r = plan_from(entry, branches[b]);
      if (r.reason.empty()) return r;
      if (first_reason.empty()) first_reason = r.reason;
    }
  }
  p.reason = first_reason;
  return p;
}

}  // namespace pb
