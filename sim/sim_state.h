// Per-trial simulation state over a shared SimScene: the mjData, the arm's joint targets
// and the stepping loop (arm servo with gravity feed-forward, instability checks), plus
// placing the objects (explicit or seeded drop) and settling them until at rest.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "sim/rg2_model.h"
#include "sim/scene.h"

namespace pb {

class SimState;

// A copy of a SimState's whole state: the mjData (mj_copyData: positions, velocities, the
// solver's warm start and every quantity the last step left, which the next step reads) and
// the servo and gripper firmware state. A state restored from it steps exactly as the saved
// one would have, bit for bit (sim/sim_backend.cc reuses a settled scene for every planner).
class SimSnapshot {
 public:
  explicit SimSnapshot(const SimState& state);
  ~SimSnapshot();
  SimSnapshot(const SimSnapshot&) = delete;
  SimSnapshot& operator=(const SimSnapshot&) = delete;

 private:
  friend class SimState;
  std::shared_ptr<const SimScene> scene_;
  mjData* data_ = nullptr;
  Ur10Joints arm_target_, arm_target_velocity_, arm_torque_, arm_torque_demand_;
  Rg2Controller gripper_;
};

class SimState {
 public:
  explicit SimState(std::shared_ptr<const SimScene> scene);
  ~SimState();
  SimState(const SimState&) = delete;
  SimState& operator=(const SimState&) = delete;

  const SimScene& scene() const { return *scene_; }
  const mjModel* model() const { return scene_->model(); }
  mjData* data() { return data_; }
  const mjData* data() const { return data_; }

  // Puts the arm at q at rest (positions, targets), and recomputes kinematics.
  void TeleportArm(const Ur10Joints& q);
  // Servo set-point: position and the velocity it moves with (rad/s, feed-forward through
  // the joint damping, so that a moving joint does not lag).
  void SetArmTarget(const Ur10Joints& q, const Ur10Joints& qd = Ur10Joints::Zero()) {
    arm_target_ = q;
    arm_target_velocity_ = qd;
  }
  const Ur10Joints& arm_target() const { return arm_target_; }
  Ur10Joints ArmPositions() const;
  Ur10Joints ArmVelocities() const;

  // Advances n physics steps with the arm servoing to its target. Throws
  // SimUnstableError when the state becomes non-finite or MuJoCo reports instability.
  //
  // The servo, per joint: tau = clamp(kp (q_ref - q) + b (qd_ref - qd) + bias + payload,
  // +-limit), the whole motor torque (P, D and feed-forward) within the UR10's limits (the
  // actuators' forcerange, 330, 330, 150, 56, 56, 56 N m), as on the real arm. bias is
  // MuJoCo's gravity and Coriolis term of the arm itself; payload the weight of the objects
  // held between both pads, as a UR program declares its payload (set_payload) after a grip.
  // kp is the position actuator's gain, b the joint damping (the D term, integrated
  // implicitly by MuJoCo).
  void Step(int n = 1);
  // The servo's torque of the last step (N m, after the clamp) and what it asked for before
  // the clamp; the applied torque stays within the limits, the demand may exceed them.
  const Ur10Joints& arm_torque() const { return arm_torque_; }
  const Ur10Joints& arm_torque_demand() const { return arm_torque_demand_; }
  const Ur10Joints& arm_torque_limit() const { return arm_torque_limit_; }
  double time() const { return data_->time; }
  // Puts this state back to a snapshot of a state of the same scene.
  void Restore(const SimSnapshot& snapshot);

  // The simulated RG2 firmware; Step() runs it every physics step. Starts fully open.
  Rg2Controller& gripper() { return gripper_; }
  const Rg2Controller& gripper() const { return gripper_; }

  // Pose of object i (scene order) in the world, and its linear / angular speed.
  Eigen::Isometry3d ObjectPose(int i) const;
  double ObjectSpeed(int i) const;
  double ObjectAngularSpeed(int i) const;
  // Places object i at X_WO, at rest.
  void SetObjectPose(int i, const Eigen::Isometry3d& X_WO);

 private:
  friend class SimSnapshot;
  void CheckFinite(const char* where) const;
  // Generalized force (arm joints) that holds the payload's weight against gravity.
  Ur10Joints PayloadFeedForward();
  // touch[instance] = bit 0 if the object touches the left pad, bit 1 the right one.
  void MarkHeld(std::vector<int>& touch) const;
  std::shared_ptr<const SimScene> scene_;
  mjData* data_ = nullptr;
  Ur10Joints arm_target_ = Ur10Joints::Zero();
  Ur10Joints arm_target_velocity_ = Ur10Joints::Zero();
  Ur10Joints arm_torque_ = Ur10Joints::Zero();
  Ur10Joints arm_torque_demand_ = Ur10Joints::Zero();
  Ur10Joints arm_torque_limit_ = Ur10Joints::Zero();
  int pad_geom_[2] = {-1, -1};
  int flange_body_ = -1;
  std::vector<mjtNum> payload_qfrc_;  // nv, scratch for mj_applyFT
  std::vector<int> held_touch_;       // objects + 1, scratch for MarkHeld
  Rg2Controller gripper_;
};

// Whether object i is at rest by the scenario's rest speeds (the angular one scaled to the
// object, see PlacementConfig::rest_angular).
bool ObjectAtRest(const SimState& state, int i, const PlacementConfig& placement);
// One step of settling's sleep: damps the velocity of every object of `active` (all when
// empty) that moves slower than placement.sleep_speed at any point (PlacementConfig).
void DampSlowObjects(SimState& state, const PlacementConfig& placement, const std::vector<bool>& active = {});

struct SettleReport {
  double settle_time = 0;   // s of simulated time until every object was at rest
  bool slept = false;       // sleep damping acted on some object
  int spawn_attempts = 0;   // drop placement: poses sampled in all
};

// Places the scenario's objects (explicit poses, or dropped at random), checks that nothing
// interpenetrates deeply and settles the scene until every object is at rest and inside the
// bin (the target is chosen afterwards from what the camera sees, sim/target_choice.h). The
// random stream comes from `seed` (RngStream::kPlacement). Throws InputError naming the scenario file, line and
// key when the scenario cannot be placed, SceneNotSettledError (naming the objects and the key)
// when the seeded scene does not come to rest inside the bin.
SettleReport PlaceAndSettle(SimState& state, std::uint64_t seed);

}  // namespace pb
