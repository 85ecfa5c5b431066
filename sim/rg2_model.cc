#include "sim/rg2_model.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "pipeline/core/check.h"

namespace pb {
namespace {

int Id(const mjModel* m, mjtObj type, const char* name) {
  const int id = mj_name2id(m, type, name);
  if (id < 0) {
    std::ostringstream os;
    os << "RG2 model: no " << (type == mjOBJ_JOINT ? "joint" : "actuator") << " named '"
       << name << "' (is models/rg2.xml in the scene?)";
    throw InputError(os.str());
  }
  return id;
}

}  // namespace

Rg2Controller::Rg2Controller(const mjModel* m, Rg2ControllerConfig cfg) : config(cfg) {
  PB_CHECK(m != nullptr, "null mjModel");
  const int jl = Id(m, mjOBJ_JOINT, "rg2_left_finger_joint");
  const int jr = Id(m, mjOBJ_JOINT, "rg2_right_finger_joint");
  const int jlp = Id(m, mjOBJ_JOINT, "rg2_left_pad_joint");
  const int jrp = Id(m, mjOBJ_JOINT, "rg2_right_pad_joint");
  qpos_left_ = m->jnt_qposadr[jl];
  qpos_right_ = m->jnt_qposadr[jr];
  dof_left_ = m->jnt_dofadr[jl];
  dof_right_ = m->jnt_dofadr[jr];
  dof_left_pad_ = m->jnt_dofadr[jlp];
  dof_right_pad_ = m->jnt_dofadr[jrp];
  act_left_ = Id(m, mjOBJ_ACTUATOR, "rg2_left");
  act_right_ = Id(m, mjOBJ_ACTUATOR, "rg2_right");
  PB_CHECK(config.max_speed > 0 && config.position_gain > 0 && config.damping > 0 &&
               config.integral_time > 0 && config.stall_time >= 0,
           "bad Rg2ControllerConfig");
}

void Rg2Controller::Command(double opening_m, double force_n) {
  PB_CHECK(std::isfinite(opening_m) && std::isfinite(force_n),
           "opening_m = " << opening_m << ", force_n = " << force_n);
  target_opening_ = std::clamp(opening_m, 0.0, kRg2MaxOpening);
  target_force_ = std::clamp(force_n, kRg2MinForce, kRg2MaxForce);
  integral_ = 0;
  stall_timer_ = 0;
  grip_detected_ = false;
  busy_ = true;
}

double Rg2Controller::Opening(const mjData* d) const {
  return Rg2OpeningFromAngle(0.5 * (d->qpos[qpos_left_] + d->qpos[qpos_right_]));
}

double Rg2Controller::OpeningRate(const mjData* d) const {
  const double theta = 0.5 * (d->qpos[qpos_left_] + d->qpos[qpos_right_]);
  const double omega = 0.5 * (d->qvel[dof_left_] + d->qvel[dof_right_]);
  return 2 * kRg2LinkLength * std::cos(theta) * omega;
}

void Rg2Controller::Step(const mjModel* m, mjData* d) {
  const double dt = m->opt.timestep;
  const double theta = 0.5 * (d->qpos[qpos_left_] + d->qpos[qpos_right_]);
  const double opening = Opening(d);
  const double rate = OpeningRate(d);
  const double error = target_opening_ - opening;
  const double force = target_force_;

  // PI velocity loop in opening space; both the integral and the sum saturate at the grip
  // force, which is what limits the pad force once an object stops the fingers.
  const double rate_wanted =
      std::clamp(config.position_gain * error, -config.max_speed, config.max_speed);
  const double rate_error = rate_wanted - rate;
  integral_ = std::clamp(integral_ + config.damping / config.integral_time * rate_error * dt,
                         -force, force);
  pad_force_ = std::clamp(config.damping * rate_error + integral_, -force, force);

  // Moment arm of the pad force about the hinge (see the header), plus feed-forward of the
  // finger's own bias forces along the parallelogram's one degree of freedom (finger angle
  // up, pad angle down), so that gravity does not change the grip force.
  const double arm = kRg2LinkLength * std::cos(theta);
  const double ff_left = d->qfrc_bias[dof_left_] - d->qfrc_bias[dof_left_pad_];
  const double ff_right = d->qfrc_bias[dof_right_] - d->qfrc_bias[dof_right_pad_];
  d->ctrl[act_left_] = pad_force_ * arm + ff_left;
  d->ctrl[act_right_] = pad_force_ * arm + ff_right;

  // Grip detection as on the real gripper: stopped short of the target, pushing with the
  // full force towards it.
  const bool short_of_target = std::abs(error) > config.grip_tolerance;
  const bool stalled = std::abs(rate) < config.stall_speed;
  const bool pushing = pad_force_ * error > 0 && std::abs(pad_force_) >= 0.9 * force;
  if (!short_of_target) {
    stall_timer_ = 0;
    grip_detected_ = false;
  } else if (stalled && pushing) {
    stall_timer_ += dt;
    if (stall_timer_ >= config.stall_time) grip_detected_ = true;
  } else if (!grip_detected_) {
    stall_timer_ = 0;
  }
  const bool at_target = std::abs(error) <= config.target_tolerance && stalled;
  busy_ = !(at_target || grip_detected_);
}

}  // namespace pb
