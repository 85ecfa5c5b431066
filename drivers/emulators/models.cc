#include "drivers/emulators/models.h"

#include <algorithm>
#include <cmath>

#include "pipeline/core/check.h"

namespace pb {

KinematicArmModel::KinematicArmModel(const Ur10Joints& q0, KinematicArmLimits limits)
    : limits_(std::move(limits)), last_command_(q0) {
  PB_CHECK(q0.allFinite(), "initial joint positions must be finite");
  PB_CHECK((limits_.max_velocity.array() > 0).all() && (limits_.max_acceleration.array() > 0).all(),
           "limits must be positive");
  state_.q = q0;
}

EmulatedArmState KinematicArmModel::Step(double dt, const Ur10Joints& q_command) {
  PB_CHECK(dt > 0.0 && std::isfinite(dt), "dt = " << dt);
  PB_CHECK(q_command.allFinite(), "non-finite joint command");
  if (!have_command_) {
    last_command_ = q_command;
    have_command_ = true;
  }
  for (int j = 0; j < 6; ++j) {
    const double vmax = limits_.max_velocity[j];
    const double amax = limits_.max_acceleration[j];
    const double v = state_.qd[j];
    // Velocity the command moves at, and what is left to close once we move with it.
    const double v_target = std::clamp((q_command[j] - last_command_[j]) / dt, -vmax, vmax);
    const double gap = q_command[j] - (state_.q[j] + v_target * dt);
    // Close the gap within this step if possible, else no faster than we can brake from.
    const double v_close = std::copysign(std::min(std::abs(gap) / dt, std::sqrt(2.0 * amax * std::abs(gap))), gap);
    double v_new = std::clamp(v_target + v_close, v - amax * dt, v + amax * dt);
    v_new = std::clamp(v_new, -vmax, vmax);
    state_.q[j] += v_new * dt;
    state_.qd[j] = v_new;
  }
  last_command_ = q_command;
  return state_;
}

KinematicGripperModel::KinematicGripperModel(double width0, double speed, std::optional<double> object)
    : speed_(speed), object_(object) {
  PB_CHECK(width0 >= 0.0 && std::isfinite(width0), "initial width " << width0);
  PB_CHECK(speed > 0.0 && std::isfinite(speed), "finger speed " << speed);
  state_.width_m = width0;
  target_ = width0;
}

void KinematicGripperModel::Command(double target, double force) {
  PB_CHECK(std::isfinite(target) && std::isfinite(force), "gripper command must be finite");
  target_ = target;
  force_ = force;
  state_.moving = std::abs(target_ - state_.width_m) > 1e-9;
  state_.grip_detected = false;
}

void KinematicGripperModel::Stop() {
  target_ = state_.width_m;
  state_.moving = false;
}

EmulatedGripperState KinematicGripperModel::Step(double dt) {
  if (!state_.moving) {
    // Still holding an object that is there.
    if (state_.grip_detected && (!object_ || std::abs(state_.width_m - *object_) > 1e-4)) {
      state_.grip_detected = false;
    }
    return state_;
  }
  const double dir = target_ > state_.width_m ? 1.0 : -1.0;
  double next = state_.width_m + dir * speed_ * dt;
  if ((dir > 0 && next >= target_) || (dir < 0 && next <= target_)) next = target_;
  // Closing onto an object: the fingers stop at its width.
  if (dir < 0 && object_ && state_.width_m >= *object_ && next <= *object_ && target_ < *object_) {
    state_.width_m = *object_;
    state_.moving = false;
    state_.grip_detected = force_ > 0.0;
    return state_;
  }
  state_.width_m = next;
  if (next == target_) state_.moving = false;
  return state_;
}

}  // namespace pb
