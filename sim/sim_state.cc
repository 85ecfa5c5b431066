#include "sim/sim_state.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/core/pose.h"
#include "pipeline/core/random.h"
#include "sim/contact_material.h"

namespace pb {

namespace {

// The mjData of the last SimState this thread destroyed, kept for the next SimState of the
// same scene: a fresh mjData costs its whole buffer in new pages (most of it the
// njmax x njmax matrix), a reused one only mj_resetData's clearing of pages already mapped,
// which leaves it exactly as mj_makeData does. The scene is held weakly, so a spare never
// outlives its model's use.
struct SpareData {
  std::weak_ptr<const SimScene> scene;
  mjData* data = nullptr;
  void Clear() {
    if (data) mj_deleteData(data);
    data = nullptr;
    scene.reset();
  }
  ~SpareData() { Clear(); }
};
thread_local SpareData t_spare;

}  // namespace

SimState::SimState(std::shared_ptr<const SimScene> scene)
    : scene_(std::move(scene)), gripper_(scene_->model()) {
  if (t_spare.data && t_spare.scene.lock() == scene_) {
    data_ = t_spare.data;
    t_spare.data = nullptr;
    t_spare.scene.reset();
    mj_resetData(scene_->model(), data_);
  } else {
    t_spare.Clear();
    data_ = mj_makeData(scene_->model());
  }
  PB_CHECK(data_ != nullptr, "mj_makeData failed (out of memory?)");
  const mjModel* m = scene_->model();
  for (int j = 0; j < 6; ++j) {
    const int a = scene_->arm_actuator()[j];
    PB_CHECK(m->actuator_forcelimited[a] && m->actuator_forcerange[2 * a + 1] > 0,
             "arm actuator " << j << " has no force limit (models/ur10.xml forcerange)");
    arm_torque_limit_[j] = m->actuator_forcerange[2 * a + 1];
  }
  for (int k = 0; k < 2; ++k) {
    pad_geom_[k] = mj_name2id(m, mjOBJ_GEOM, kRg2PadGeoms[k]);
    PB_CHECK(pad_geom_[k] >= 0, "scene has no RG2 pad geom " << kRg2PadGeoms[k]);
  }
  flange_body_ = scene_->flange_body_id();
  PB_CHECK(flange_body_ >= 0, "scene has no flange body");
  payload_qfrc_.assign(m->nv, 0.0);
  held_touch_.assign(scene_->objects().size() + 1, 0);
  TeleportArm(scene_->observe_q());
  gripper_.Command(kRg2MaxOpening, kRg2MinForce);
}

SimState::~SimState() {
  if (!data_) return;
  t_spare.Clear();
  t_spare.data = data_;
  t_spare.scene = scene_;
}

SimSnapshot::SimSnapshot(const SimState& state)
    : scene_(state.scene_), data_(mj_makeData(state.model())), arm_target_(state.arm_target_),
      arm_target_velocity_(state.arm_target_velocity_), arm_torque_(state.arm_torque_),
      arm_torque_demand_(state.arm_torque_demand_), gripper_(state.gripper_) {
  PB_CHECK(data_ != nullptr, "mj_makeData failed (out of memory?)");
  mj_copyData(data_, state.model(), state.data_);
}

SimSnapshot::~SimSnapshot() {
  if (data_) mj_deleteData(data_);
}

void SimState::Restore(const SimSnapshot& snapshot) {
  PB_CHECK(snapshot.scene_ == scene_, "a snapshot of another scene");
  mj_copyData(data_, model(), snapshot.data_);
  arm_target_ = snapshot.arm_target_;
  arm_target_velocity_ = snapshot.arm_target_velocity_;
  arm_torque_ = snapshot.arm_torque_;
  arm_torque_demand_ = snapshot.arm_torque_demand_;
  gripper_ = snapshot.gripper_;
}

void SimState::TeleportArm(const Ur10Joints& q) {
  const mjModel* m = model();
  for (int j = 0; j < 6; ++j) {
    data_->qpos[scene_->arm_qpos_adr()[j]] = q[j];
    data_->qvel[scene_->arm_dof_adr()[j]] = 0;
    data_->ctrl[scene_->arm_actuator()[j]] = q[j];
  }
  arm_target_ = q;
  arm_target_velocity_.setZero();
  mj_forward(m, data_);
}

Ur10Joints SimState::ArmVelocities() const {
  Ur10Joints qd;
  for (int j = 0; j < 6; ++j) qd[j] = data_->qvel[scene_->arm_dof_adr()[j]];
  return qd;
}

Ur10Joints SimState::ArmPositions() const {
  Ur10Joints q;
  for (int j = 0; j < 6; ++j) q[j] = data_->qpos[scene_->arm_qpos_adr()[j]];
  return q;
}

void SimState::CheckFinite(const char* where) const {
  const mjModel* m = model();
  for (int i = 0; i < m->nq; ++i)
    if (!std::isfinite(data_->qpos[i]))
      throw SimUnstableError(std::string(where) + ": qpos[" + std::to_string(i) +
                             "] is not finite at t = " + std::to_string(data_->time) + " s");
  for (int i = 0; i < m->nv; ++i)
    if (!std::isfinite(data_->qvel[i]) || std::abs(data_->qvel[i]) > 1e3)
      throw SimUnstableError(std::string(where) + ": qvel[" + std::to_string(i) + "] = " +
                             std::to_string(data_->qvel[i]) + " at t = " +
                             std::to_string(data_->time) + " s (blow-up)");
}

void SimState::MarkHeld(std::vector<int>& touch) const {
  const auto& inst = scene_->geom_instance();
  std::fill(touch.begin(), touch.end(), 0);
  for (int c = 0; c < data_->ncon; ++c) {
    const mjContact& con = data_->contact[c];
    for (int k = 0; k < 2; ++k) {
      if (con.geom1 == pad_geom_[k]) touch[inst[con.geom2]] |= 1 << k;
      if (con.geom2 == pad_geom_[k]) touch[inst[con.geom1]] |= 1 << k;
    }
  }
}

Ur10Joints SimState::PayloadFeedForward() {
  const mjModel* m = model();
  MarkHeld(held_touch_);
  Ur10Joints ff = Ur10Joints::Zero();
  bool any = false;
  for (std::size_t i = 1; i < held_touch_.size(); ++i) {
    if (held_touch_[i] != 3) continue;  // touches both pads (instance 0 is "no object")
    // The weight of a held object, as a load fixed to the flange at the object's centre of
    // mass: the motors must give J^T (-m g).
    if (!any) std::fill(payload_qfrc_.begin(), payload_qfrc_.end(), 0.0);
    any = true;
    const int body = scene_->objects()[i - 1].body_id;
    mjtNum force[3], torque[3] = {0, 0, 0}, point[3];
    for (int a = 0; a < 3; ++a) {
      force[a] = -m->body_mass[body] * m->opt.gravity[a];
      point[a] = data_->xipos[3 * body + a];
    }
    mj_applyFT(m, data_, force, torque, point, flange_body_, payload_qfrc_.data());
  }
  if (any)
    for (int j = 0; j < 6; ++j) ff[j] = payload_qfrc_[scene_->arm_dof_adr()[j]];
  return ff;
}

void SimState::Step(int n) {
  const mjModel* m = model();
  const auto& act = scene_->arm_actuator();
  const auto& dof = scene_->arm_dof_adr();
  const auto& qadr = scene_->arm_qpos_adr();
  for (int k = 0; k < n; ++k) {
    // The UR controller compensates gravity and Coriolis itself (and the declared payload);
    // the position servo corrects tracking errors, and the set-point velocity is fed forward
    // through the D term. qfrc_bias and the contacts are from the previous step (one step of
    // lag). The whole torque is clamped to the joint's limit; MuJoCo's actuator applies the P
    // part (clamped by its forcerange too) and its passive damping -b qd the D part, so
    // qfrc_applied carries the rest: P + applied - b qd = tau.
    const Ur10Joints payload = PayloadFeedForward();
    for (int j = 0; j < 6; ++j) {
      const int a = act[j], v = dof[j];
      const double q = data_->qpos[qadr[j]], qd = data_->qvel[v];
      const double kp = m->actuator_gainprm[mjNGAIN * a];
      const double b = m->dof_damping[v];
      const double limit = arm_torque_limit_[j];
      const double p_term = kp * (arm_target_[j] - q);
      const double demand =
          p_term + b * (arm_target_velocity_[j] - qd) + data_->qfrc_bias[v] + payload[j];
      const double tau = std::clamp(demand, -limit, limit);
      data_->ctrl[a] = arm_target_[j];
      data_->qfrc_applied[v] = tau - std::clamp(p_term, -limit, limit) + b * qd;
      arm_torque_demand_[j] = demand;
      arm_torque_[j] = tau;
    }
    gripper_.Step(m, data_);
    mj_step(m, data_);
    for (int w : {mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC})
      if (data_->warning[w].number > 0)
        throw SimUnstableError("MuJoCo reported an unstable simulation (warning " +
                               std::to_string(w) + ") at t = " + std::to_string(data_->time) +
                               " s");
    // A full buffer drops contacts or constraint rows: the physics would be wrong.
    if (data_->warning[mjWARN_CONTACTFULL].number > 0 || data_->warning[mjWARN_CNSTRFULL].number > 0)
      throw SimUnstableError("MuJoCo's contact or constraint buffer is full (nconmax " +
                             std::to_string(m->nconmax) + ", njmax " + std::to_string(m->njmax) +
                             ") at t = " + std::to_string(data_->time) +
                             " s; the scene has more contacts than sim/scene.cc sizes for");
  }
  CheckFinite("simulation step");
}

Eigen::Isometry3d SimState::ObjectPose(int i) const {
  const SceneObject& o = scene_->objects().at(i);
  const mjtNum* p = data_->xpos + 3 * o.body_id;
  const mjtNum* q = data_->xquat + 4 * o.body_id;
  return MakeIsometry(Eigen::Vector3d(p[0], p[1], p[2]),
                      Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix());
}

double SimState::ObjectSpeed(int i) const {
  const mjtNum* v = data_->qvel + scene_->objects().at(i).dof_adr;
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

double SimState::ObjectAngularSpeed(int i) const {
  const mjtNum* v = data_->qvel + scene_->objects().at(i).dof_adr + 3;
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

void SimState::SetObjectPose(int i, const Eigen::Isometry3d& X_WO) {
  const SceneObject& o = scene_->objects().at(i);
  mjtNum* q = data_->qpos + o.qpos_adr;
  const Eigen::Quaterniond quat(X_WO.linear());
  q[0] = X_WO.translation().x(), q[1] = X_WO.translation().y(), q[2] = X_WO.translation().z();
  q[3] = quat.w(), q[4] = quat.x(), q[5] = quat.y(), q[6] = quat.z();
  for (int k = 0; k < 6; ++k) data_->qvel[o.dof_adr + k] = 0;
}

bool ObjectAtRest(const SimState& state, int i, const PlacementConfig& pl) {
  const double r = state.scene().objects().at(i).bounding_radius;
  const double angular = r > 0 ? std::max(pl.rest_angular, pl.rest_speed / r) : pl.rest_angular;
  return state.ObjectSpeed(i) < pl.rest_speed && state.ObjectAngularSpeed(i) < angular;
}

void DampSlowObjects(SimState& state, const PlacementConfig& pl, const std::vector<bool>& active) {
  const auto& objects = state.scene().objects();
  const double keep = std::exp(-state.model()->opt.timestep / pl.sleep_damping);
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (!active.empty() && !active[i]) continue;
    const int k = static_cast<int>(i);
    const double point_speed = state.ObjectSpeed(k) + state.ObjectAngularSpeed(k) * objects[i].bounding_radius;
    if (point_speed >= pl.sleep_speed) continue;
    mjtNum* v = state.data()->qvel + objects[i].dof_adr;
    for (int d = 0; d < 6; ++d) v[d] *= keep;
  }
}

namespace {

Eigen::Matrix3d RandomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  return q.toRotationMatrix();
}

// Explicit poses may not interpenetrate more than the limit; name the pair if they do.
// Only contacts of object `only` (instance index) count when only >= 0.
void CheckSpawnPenetration(const SimState& state, const Scenario& sc, bool is_drop, int only = -1) {
  const mjModel* m = state.model();
  const mjData* d = state.data();
  const auto& inst = state.scene().geom_instance();
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    const int a = inst[con.geom1], b = inst[con.geom2];
    if ((a == 0 && b == 0) || -con.dist <= sc.placement.max_penetration) continue;
    if (only >= 0 && a != only + 1 && b != only + 1) continue;
    const int obj = only >= 0 ? only : (a ? a - 1 : b - 1);
    auto name = [&](int g) {
      const char* n = mj_id2name(m, mjOBJ_GEOM, g);
      return std::string(n ? n : "geom " + std::to_string(g));
    };
    std::ostringstream os;
    os << sc.Where("objects[" + std::to_string(obj) + "].pose") << ": '" << name(con.geom1)
       << "' and '" << name(con.geom2) << "' interpenetrate by " << -con.dist * 1000
       << " mm at spawn (limit " << sc.placement.max_penetration * 1000 << " mm)";
    if (is_drop) os << " - drop sampling failed, report this scenario";
    throw InputError(os.str());
  }
}


// Box of the hull points of object i rotated by R: lower and upper corner.
std::pair<Eigen::Vector3d, Eigen::Vector3d> RotatedBox(const SceneObject& o,
                                                        const Eigen::Matrix3d& R) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (const auto& p : o.hull_points) {
    const Eigen::Vector3d q = R * p;
    lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
  }
  return {lo, hi};
}

// Drops the objects one at a time, like a person emptying a bag into the bin: each is
// spawned above the pile at a random position and orientation, and falls for a moment
// before the next one comes. Objects not yet dropped wait frozen outside the cell.
void DropObjects(SimState& state, std::mt19937_64& rng, SettleReport& report) {
  const SimScene& scene = state.scene();
  const Scenario& sc = scene.scenario();
  const PlacementConfig& pl = sc.placement;
  const BinGeometry& bin = scene.bin();
  const auto& objects = scene.objects();
  const int n = static_cast<int>(objects.size());
  std::vector<Eigen::Isometry3d> park(n);
  for (int i = 0; i < n; ++i) {
    park[i] = Eigen::Isometry3d::Identity();
    park[i].translation() = Eigen::Vector3d(-3.0, -2.0 + 0.4 * i, 1.0);
    state.SetObjectPose(i, park[i]);
  }
  const double dt = state.model()->opt.timestep;
  for (int i = 0; i < n; ++i) {
    // Top of the pile so far, in the bin frame.
    double pile_top = 0.0;
    for (int k = 0; k < i; ++k) {
      const Eigen::Isometry3d X = bin.X_WN.inverse() * state.ObjectPose(k);
      for (const auto& p : objects[k].hull_points) pile_top = std::max(pile_top, (X * p).z());
    }
    bool placed = false;
    for (int attempt = 0; attempt < 50 && !placed; ++attempt) {
      ++report.spawn_attempts;
      const Eigen::Matrix3d R = RandomRotation(rng);
      const auto [lo, hi] = RotatedBox(objects[i], R);
      const double room_x = bin.interior.x() - 2 * pl.margin - (hi.x() - lo.x());
      const double room_y = bin.interior.y() - 2 * pl.margin - (hi.y() - lo.y());
      std::uniform_real_distribution<double> u(0.0, 1.0);
      const double ux = u(rng), uy = u(rng);
      const double z = pile_top + pl.drop_height - lo.z();
      if (room_x < 0 || room_y < 0 || z + hi.z() > bin.interior.z() - 0.002) continue;
      const Eigen::Vector3d c(-bin.interior.x() / 2 + pl.margin - lo.x() + ux * room_x,
                              -bin.interior.y() / 2 + pl.margin - lo.y() + uy * room_y, z);
      state.SetObjectPose(i, bin.X_WN * MakeIsometry(c, R));
      placed = true;
    }
    if (!placed)
      throw InputError(sc.Where("placement") + ": cannot drop object '" + objects[i].name +
                       "' into the bin: after " + std::to_string(i) +
                       " objects the pile is too high for the bin above (pile top " +
                       std::to_string(pile_top) + " m, bin height " +
                       std::to_string(bin.interior.z()) +
                       " m); use fewer or smaller objects or a lower placement.drop_height");
    mj_forward(state.model(), state.data());
    CheckSpawnPenetration(state, sc, true, i);
    // Let it fall and come nearly to rest (at most 1 s) before the next one.
    const double t_end = state.time() + 1.0;
    int calm = 0;
    while (state.time() < t_end && calm < static_cast<int>(0.05 / dt)) {
      for (int k = i + 1; k < n; ++k) state.SetObjectPose(k, park[k]);
      state.Step(1);
      bool moving = false;
      for (int k = 0; k <= i && !moving; ++k) moving = state.ObjectSpeed(k) > 5 * pl.rest_speed;
      calm = moving ? 0 : calm + 1;
    }
  }
}


// Stands the objects upright (z up) at random positions and headings without overlap
// (bounding circles in the floor plane), resting on the bin floor.
void PackObjects(SimState& state, std::mt19937_64& rng, SettleReport& report) {
  const SimScene& scene = state.scene();
  const Scenario& sc = scene.scenario();
  const PlacementConfig& pl = sc.placement;
  const BinGeometry& bin = scene.bin();
  const auto& objects = scene.objects();
  std::vector<Eigen::Vector2d> centres;
  std::vector<double> radii;
  for (int i = 0; i < static_cast<int>(objects.size()); ++i) {
    bool placed = false;
    for (int attempt = 0; attempt < 500 && !placed; ++attempt) {
      ++report.spawn_attempts;
      std::uniform_real_distribution<double> u(0.0, 1.0);
      const double yaw = (2 * u(rng) - 1) * M_PI, ux = u(rng), uy = u(rng);
      const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      const auto [lo, hi] = RotatedBox(objects[i], R);
      double r = 0;
      for (const auto& p : objects[i].hull_points) r = std::max(r, std::hypot(p.x(), p.y()));
      const double room_x = bin.interior.x() - 2 * pl.margin - (hi.x() - lo.x());
      const double room_y = bin.interior.y() - 2 * pl.margin - (hi.y() - lo.y());
      if (room_x < 0 || room_y < 0 || hi.z() - lo.z() > bin.interior.z() - 0.002) continue;
      const Eigen::Vector2d c(-bin.interior.x() / 2 + pl.margin - lo.x() + ux * room_x,
                              -bin.interior.y() / 2 + pl.margin - lo.y() + uy * room_y);
      bool free = true;
      for (std::size_t k = 0; k < centres.size() && free; ++k) free = (centres[k] - c).norm() > radii[k] + r + 0.003;
      if (!free) continue;
      centres.push_back(c);
      radii.push_back(r);
      state.SetObjectPose(i, bin.X_WN * MakeIsometry(Eigen::Vector3d(c.x(), c.y(), -lo.z() + 0.0005), R));
      placed = true;
    }
    if (!placed)
      throw InputError(sc.Where("placement") + ": cannot stand object '" + objects[i].name +
                       "' upright in the bin next to the others; use fewer or smaller objects");
  }
  mj_forward(state.model(), state.data());
  CheckSpawnPenetration(state, sc, true);
}

// One placement and settle; throws InputError when the scenario cannot be placed (objects
// interpenetrate at their explicit poses, no room to drop one) and SceneNotSettledError when
// the placed scene does not come to rest inside the bin.
void PlaceAndSettleOnce(SimState& state, std::mt19937_64& rng, SettleReport& report) {
  const SimScene& scene = state.scene();
  const Scenario& sc = scene.scenario();
  const PlacementConfig& pl = sc.placement;
  const BinGeometry& bin = scene.bin();
  const auto& objects = scene.objects();
  const int n = static_cast<int>(objects.size());

  mj_resetData(state.model(), state.data());
  state.TeleportArm(scene.observe_q());
  if (pl.mode == PlacementMode::kExplicit) {
    for (int i = 0; i < n; ++i) {
      const PoseConfig& p = *sc.objects[i].pose;
      state.SetObjectPose(i, bin.X_WN * MakeIsometry(p.xyz, RotationFromRpy(p.rpy)));
    }
    mj_forward(state.model(), state.data());
    CheckSpawnPenetration(state, sc, false);
  } else {
    if (pl.mode == PlacementMode::kDrop) DropObjects(state, rng, report);
    else PackObjects(state, rng, report);
  }

  // Settle: simulate until every object stays below the rest speeds for rest_duration, with
  // sleep damping for slow objects from sleep_after on.
  const double dt = state.model()->opt.timestep;
  const double t0 = state.time();
  double rest_since = -1;
  while (true) {
    state.Step(1);
    if (state.time() - t0 >= pl.sleep_after - 1e-9) {
      DampSlowObjects(state, pl);
      report.slept = true;
    }
    bool rest = true;
    for (int i = 0; i < n && rest; ++i) rest = ObjectAtRest(state, i, pl);
    if (!rest) rest_since = -1;
    else if (rest_since < 0) rest_since = state.time();
    if (rest_since >= 0 && state.time() - rest_since >= pl.rest_duration - 1e-9) break;
    if (state.time() - t0 > pl.settle_time + dt / 2) {
      std::ostringstream os;
      os << sc.Where("placement.settle_time") << ": the scene did not come to rest within "
         << pl.settle_time << " s;";
      bool moving = false;
      for (int i = 0; i < n; ++i)
        if (!ObjectAtRest(state, i, pl)) {
          os << (moving ? ", " : " still moving: ") << objects[i].name << " (" << state.ObjectSpeed(i)
             << " m/s, " << state.ObjectAngularSpeed(i) << " rad/s; rest below " << pl.rest_speed << " m/s, "
             << pl.rest_angular << " rad/s)";
          moving = true;
        }
      if (!moving) {
        os << " every object (";
        for (int i = 0; i < n; ++i) os << (i ? ", " : "") << objects[i].name;
        os << ") was at rest for only " << (rest_since >= 0 ? state.time() - rest_since : 0.0)
           << " s of placement.rest_duration " << pl.rest_duration << " s";
      }
      throw SceneNotSettledError(os.str());
    }
  }
  report.settle_time = state.time() - t0;

  // Every object must have come to rest inside the bin interior.
  for (int i = 0; i < n; ++i) {
    const Eigen::Isometry3d X = state.ObjectPose(i);
    for (const auto& p : objects[i].hull_points) {
      if (bin.Contains(X * p, 0.006)) continue;
      const Eigen::Vector3d c = bin.X_WN.inverse() * X.translation();
      std::ostringstream os;
      os << sc.Where("objects[" + std::to_string(i) + "]") << ": object '" << objects[i].name
         << "' is not inside the bin after settling (centre at " << c.transpose()
         << " m in the bin frame)";
      throw SceneNotSettledError(os.str());
    }
  }

}

}  // namespace

SettleReport PlaceAndSettle(SimState& state, std::uint64_t seed) {
  const SimScene& scene = state.scene();
  const Scenario& sc = scene.scenario();
  SettleReport report;
  std::mt19937_64 rng = DeriveRng(seed, RngStream::kPlacement);
  if (sc.placement.mode == PlacementMode::kExplicit) {
    PlaceAndSettleOnce(state, rng, report);
  } else {  // drop and packed
    // A random drop can end with an object leaning on the front lip or still rocking; such
    // a draw is discarded and the drop repeated with the next draws of the same stream, so
    // the result stays a function of the seed.
    constexpr int kDropAttempts = 8;
    for (int attempt = 1;; ++attempt) {
      try {
        PlaceAndSettleOnce(state, rng, report);
        break;
      } catch (const InputError& e) {
        if (attempt == kDropAttempts)
          throw InputError(std::string(e.what()) + " (in each of " +
                           std::to_string(kDropAttempts) + " drops)");
      } catch (const SceneNotSettledError& e) {
        if (attempt == kDropAttempts)
          throw SceneNotSettledError(std::string(e.what()) + " (in each of " +
                                     std::to_string(kDropAttempts) + " drops)");
      }
    }
  }
  return report;
}

}  // namespace pb
