#include "sim/sim_robot.h"

#include <cmath>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/core/random.h"

namespace pb {

SimWorld::SimWorld(SimState& state, int target_index) : state_(state), target_(target_index) {
  const mjModel* m = state.model();
  const int robot_root = mj_name2id(m, mjOBJ_BODY, "robot_mount");
  const int rack = mj_name2id(m, mjOBJ_BODY, "rack");
  PB_CHECK(robot_root >= 0 && rack >= 0, "scene has no robot_mount or rack body");
  geom_robot_.assign(m->ngeom, false);
  geom_cell_.assign(m->ngeom, false);
  for (int g = 0; g < m->ngeom; ++g) {
    const int b = m->geom_bodyid[g];
    // Only geoms that collide count (visual geoms have contype = conaffinity = 0).
    if (m->geom_contype[g] == 0 && m->geom_conaffinity[g] == 0) continue;
    if (m->body_rootid[b] == robot_root) geom_robot_[g] = true;
    else if (b == 0 || m->body_rootid[b] == rack) geom_cell_[g] = true;
  }
  left_pad_ = mj_name2id(m, mjOBJ_GEOM, "rg2_left_pad_col");
  right_pad_ = mj_name2id(m, mjOBJ_GEOM, "rg2_right_pad_col");
  PB_CHECK(left_pad_ >= 0 && right_pad_ >= 0, "scene has no RG2 pad geoms");
  for (int i = 0; i < static_cast<int>(state.scene().objects().size()); ++i)
    settled.push_back(state.ObjectPose(i));
  gripped.assign(settled.size(), 0);
}

bool SimWorld::HeldBetweenPads(int object_index) const {
  // Any geom of the object (a mesh object collides through several convex parts).
  const auto& inst = state_.scene().geom_instance();
  const int id = object_index + 1;
  bool left = false, right = false;
  const mjData* d = state_.data();
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    const int other = inst[con.geom1] == id ? con.geom2 : inst[con.geom2] == id ? con.geom1 : -1;
    if (other == left_pad_) left = true;
    if (other == right_pad_) right = true;
  }
  return left && right;
}

std::string SimWorld::RobotContactWithObject() const {
  const mjModel* m = state_.model();
  const mjData* d = state_.data();
  const auto& inst = state_.scene().geom_instance();
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    // An object held between both pads is payload, not an obstacle.
    for (auto [a, b] : {std::pair{con.geom1, con.geom2}, std::pair{con.geom2, con.geom1}})
      if (geom_robot_[a] && inst[b] > 0 && !HeldBetweenPads(inst[b] - 1)) {
        const char* n = mj_id2name(m, mjOBJ_GEOM, b);
        return n ? n : "an object";
      }
  }
  return "";
}

void SimWorld::Step() {
  state_.Step(1);
  const mjModel* m = state_.model();
  const mjData* d = state_.data();
  if (!collision) {
    for (int c = 0; c < d->ncon; ++c) {
      const mjContact& con = d->contact[c];
      const bool hit = (geom_robot_[con.geom1] && geom_cell_[con.geom2]) ||
                       (geom_robot_[con.geom2] && geom_cell_[con.geom1]);
      if (hit && -con.dist > collision_depth) {
        auto name = [&](int g) {
          const char* n = mj_id2name(m, mjOBJ_GEOM, g);
          return std::string(n ? n : "geom " + std::to_string(g));
        };
        collision = name(geom_robot_[con.geom1] ? con.geom1 : con.geom2) + " hit " +
                    name(geom_robot_[con.geom1] ? con.geom2 : con.geom1);
        break;
      }
    }
  }
  if (at_close) {
    // Which objects touch both pads now (one pass over the contacts).
    const auto& inst = state_.scene().geom_instance();
    touch_.assign(gripped.size() + 1, 0);
    for (int c = 0; c < d->ncon; ++c) {
      const mjContact& con = d->contact[c];
      for (auto [pad, other] : {std::pair{con.geom1, con.geom2}, std::pair{con.geom2, con.geom1}}) {
        if (pad == left_pad_) touch_[inst[other]] |= 1;
        if (pad == right_pad_) touch_[inst[other]] |= 2;
      }
    }
    for (std::size_t i = 0; i < gripped.size(); ++i)
      if (touch_[i + 1] == 3) gripped[i] = 1;
  }
  const double rise = state_.ObjectPose(target_).translation().z() - settled[target_].translation().z();
  target_max_rise_any = std::max(target_max_rise_any, rise);
  if (HeldBetweenPads(target_)) target_max_rise = std::max(target_max_rise, rise);
  if (observer) observer(nullptr);
}

namespace {
// One step of the world; false (and r set to a protective stop) when the robot hit the cell.
bool StepUnlessCollided(SimWorld& world, MotionResult& r) {
  world.Step();
  if (!world.collision) return true;
  r.status = MotionStatus::kStopped;
  r.cause = StopCause::kContact;
  r.message = "protective stop: " + *world.collision;
  return false;
}
}  // namespace

Ur10Joints SimArm::JointPositions() const { return world_.state().ArmPositions(); }

Eigen::Isometry3d SimArm::FlangePose() const { return Ur10Fk(JointPositions()); }

MotionResult SimArm::Execute(const JointTrajectory& traj, double timeout_s) {
  MotionResult r = ExecuteMotion(traj, timeout_s);
  if (world_.observer) world_.observer("arm");
  return r;
}

MotionResult SimArm::ExecuteMotion(const JointTrajectory& traj, double timeout_s) {
  MotionResult r;
  SimState& s = world_.state();
  const double dt = s.model()->opt.timestep;
  const double t0 = s.time();
  if (traj.empty()) return r;
  const double start_error = (traj.start() - s.ArmPositions()).cwiseAbs().maxCoeff();
  if (start_error > start_tolerance) {
    r.status = MotionStatus::kFault;
    r.cause = StopCause::kStartMismatch;
    r.message = "trajectory starts " + std::to_string(start_error) + " rad from the arm";
    return r;
  }
  const double T = traj.duration();
  for (double t = 0; t < T; t += dt) {
    if (s.time() - t0 > timeout_s) {
      r.status = MotionStatus::kTimeout;
      r.message = "trajectory of " + std::to_string(T) + " s exceeds the timeout of " +
                  std::to_string(timeout_s) + " s";
      Stop();
      r.duration = s.time() - t0;
      return r;
    }
    s.SetArmTarget(traj.Position(t + dt), traj.Velocity(t + dt));
    if (!StepUnlessCollided(world_, r)) {
      Stop();
      r.duration = s.time() - t0;
      return r;
    }
  }
  // Let the servo settle on the end point.
  s.SetArmTarget(traj.end());
  const double t_end = s.time();
  while ((s.ArmPositions() - traj.end()).cwiseAbs().maxCoeff() > settle_tolerance) {
    if (s.time() - t_end > settle_timeout) {
      // A real UR10 stops on the force it would need to push on: blocked by an object is a
      // protective stop, anything else a timeout.
      const std::string blocker = world_.RobotContactWithObject();
      r.status = blocker.empty() ? MotionStatus::kTimeout : MotionStatus::kStopped;
      r.cause = blocker.empty() ? StopCause::kNone : StopCause::kContact;
      r.message = blocker.empty() ? "the arm did not settle on the end of the trajectory"
                                  : "protective stop: the arm is blocked by " + blocker;
      break;
    }
    if (!StepUnlessCollided(world_, r)) break;
  }
  r.duration = s.time() - t0;
  return r;
}

MotionResult SimArm::Hold(double seconds) {
  MotionResult r;
  SimState& s = world_.state();
  const double t0 = s.time();
  s.SetArmTarget(s.arm_target());
  while (s.time() - t0 < seconds - 1e-9)
    if (!StepUnlessCollided(world_, r)) break;
  r.duration = s.time() - t0;
  if (world_.observer) world_.observer("hold");
  return r;
}

void SimArm::Stop() {
  // Hold where the arm is now (the simulated arm stops within one step).
  world_.state().SetArmTarget(world_.state().ArmPositions());
}

MotionResult SimGripper::Move(double width_m, double force_n, double timeout_s) {
  MotionResult r;
  SimState& s = world_.state();
  const bool close = width_m < SimWorld::kCloseBelow && width_m < s.gripper().Opening(s.data()) - 0.005;
  if (close && !world_.at_close) {
    std::vector<Eigen::Isometry3d> poses;
    for (int i = 0; i < static_cast<int>(s.scene().objects().size()); ++i) poses.push_back(s.ObjectPose(i));
    world_.at_close = poses;
  }
  s.gripper().Command(width_m, force_n);
  const double t0 = s.time();
  // The firmware needs a few steps to notice it is moving.
  for (int k = 0; k < 5; ++k) world_.Step();
  while (s.gripper().Busy()) {
    if (s.time() - t0 > timeout_s) {
      r.status = MotionStatus::kTimeout;
      r.message = "gripper still busy after " + std::to_string(timeout_s) + " s";
      break;
    }
    world_.Step();
  }
  r.duration = s.time() - t0;
  if (world_.observer) world_.observer(close ? "close" : "gripper");
  return r;
}

double SimGripper::Width() const { return world_.state().gripper().Opening(world_.state().data()); }
bool SimGripper::Busy() const { return world_.state().gripper().Busy(); }
bool SimGripper::GripDetected() const { return world_.state().gripper().GripDetected(); }
void SimGripper::Stop() {
  SimState& s = world_.state();
  s.gripper().Command(Width(), s.gripper().target_force());
}

SimCamera::SimCamera(SimWorld& world, Renderer& renderer, int camera_id, DepthNoiseProfile noise,
                     const KinectV1NoiseConfig& noise_config,
                     std::uint64_t seed)
    : world_(world), renderer_(renderer), camera_id_(camera_id), noise_(noise), noise_config_(noise_config),
      noise_rng_(DeriveRng(seed, RngStream::kDepthNoise)) {
  std::mt19937_64 light_rng = DeriveRng(seed, RngStream::kLights);
  lights_ = VaryLights(world.state().scene().scenario(), light_rng);
}

RgbdFrame SimCamera::Capture(double /*timeout_s: rendering cannot stall*/) {
  RgbdFrame f = renderer_.Render(world_.state(), camera_id_, lights_);
  ApplyDepthNoise(noise_, noise_config_, f.intrinsics, f.rgb, f.depth, noise_rng_);
  return f;
}

}  // namespace pb
