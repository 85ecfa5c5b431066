#include "sim/twin/twin_models.h"

#include <cmath>

#include "pipeline/core/check.h"

namespace pb {

TwinWorld::TwinWorld(std::shared_ptr<const SimScene> scene)
    : scene_(std::move(scene)), state_(std::make_unique<SimState>(scene_)) {
  mj_forward(state_->model(), state_->data());
  world_ = std::make_unique<SimWorld>(*state_, 0);
}

void TwinWorld::Install(std::unique_ptr<SimState> state, int target) {
  PB_CHECK(state && &state->scene() == scene_.get(), "TwinWorld::Install: a state of another scene");
  world_.reset();  // refers to the old state
  state_ = std::move(state);
  world_ = std::make_unique<SimWorld>(*state_, target);
  contact_stop.clear();
  unstable.clear();
  ++scenes;
}

void TwinWorld::BeginPick(int target) {
  world_ = std::make_unique<SimWorld>(*state_, target);
  contact_stop.clear();
  ++picks;
}

MujocoArmModel::MujocoArmModel(TwinWorld& world) : world_(world) {
  std::lock_guard<std::mutex> lock(world_.mutex());
  state_.q = world_.state().ArmPositions();
  state_.qd = world_.state().ArmVelocities();
}

void MujocoArmModel::Reset(const Ur10Joints& q) {
  last_command_ = q;
  have_command_ = true;
  blocked_for_ = 0;
  pending_stop_.reset();
  state_.q = world_.state().ArmPositions();
  state_.qd = world_.state().ArmVelocities();
}

EmulatedArmState MujocoArmModel::State() const { return state_; }

std::optional<std::string> MujocoArmModel::TakeProtectiveStop() {
  std::optional<std::string> s;
  s.swap(pending_stop_);
  return s;
}

EmulatedArmState MujocoArmModel::Step(double dt, const Ur10Joints& q_command) {
  std::lock_guard<std::mutex> lock(world_.mutex());
  SimState& s = world_.state();
  SimWorld& w = world_.world();
  if (!have_command_) {
    last_command_ = q_command;
    have_command_ = true;
  }
  if (!world_.unstable.empty()) return state_;  // frozen until the next scene
  const double h = s.model()->opt.timestep;
  const int n = std::max(1, static_cast<int>(std::lround(dt / h)));
  const Ur10Joints qd_ref = (q_command - last_command_) / dt;
  try {
    for (int k = 1; k <= n; ++k) {
      s.SetArmTarget(last_command_ + (q_command - last_command_) * (static_cast<double>(k) / n), qd_ref);
      w.Step();
    }
  } catch (const SimUnstableError& e) {
    world_.unstable = e.what();
    pending_stop_ = std::string("simulation unstable: ") + e.what();
  }
  const bool at_rest_command = (q_command - last_command_).cwiseAbs().maxCoeff() < 1e-12;
  last_command_ = q_command;
  state_.q = s.ArmPositions();
  state_.qd = s.ArmVelocities();
  if (!world_.unstable.empty()) return state_;
  // The twin's own protective stops, as the simulated arm stops (sim/sim_robot.cc).
  if (w.collision && world_.contact_stop.empty()) {
    world_.contact_stop = "collision: " + *w.collision;
    pending_stop_ = world_.contact_stop;
  }
  const double error = (q_command - state_.q).cwiseAbs().maxCoeff();
  blocked_for_ = at_rest_command && error > settle_tolerance ? blocked_for_ + n * h : 0.0;
  if (blocked_for_ >= blocked_time - 1e-9 && world_.contact_stop.empty()) {
    const std::string blocker = w.RobotContactWithObject();
    if (!blocker.empty()) {
      world_.contact_stop = "the arm is blocked by " + blocker;
      pending_stop_ = world_.contact_stop;
    }
  }
  return state_;
}

MujocoGripperModel::MujocoGripperModel(TwinWorld& world, double fingertip_offset_m)
    : world_(world), offset_(fingertip_offset_m) {
  std::lock_guard<std::mutex> lock(world_.mutex());
  state_ = Read();
}

EmulatedGripperState MujocoGripperModel::Read() {
  SimState& s = world_.state();
  EmulatedGripperState st;
  st.width_m = s.gripper().Opening(s.data()) + 2 * offset_;
  st.moving = s.gripper().Busy();
  st.grip_detected = s.gripper().GripDetected();
  return st;
}

void MujocoGripperModel::Command(double target_width_m, double force_n) {
  std::lock_guard<std::mutex> lock(world_.mutex());
  SimState& s = world_.state();
  SimWorld& w = world_.world();
  const double opening = target_width_m - 2 * offset_;
  // The scene when the fingers start to close, as SimGripper records it for the scorer.
  if (opening < s.gripper().Opening(s.data()) - 0.005 && !w.at_close) {
    std::vector<Eigen::Isometry3d> poses;
    for (int i = 0; i < static_cast<int>(s.scene().objects().size()); ++i) poses.push_back(s.ObjectPose(i));
    w.at_close = poses;
  }
  s.gripper().Command(opening, force_n);
  state_ = Read();
}

void MujocoGripperModel::Stop() {
  std::lock_guard<std::mutex> lock(world_.mutex());
  SimState& s = world_.state();
  s.gripper().Command(s.gripper().Opening(s.data()), s.gripper().target_force());
  state_ = Read();
}

EmulatedGripperState MujocoGripperModel::Step(double /*dt: the arm model steps the physics*/) {
  std::lock_guard<std::mutex> lock(world_.mutex());
  state_ = Read();
  return state_;
}

}  // namespace pb
