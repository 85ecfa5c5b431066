// The simulated cell behind the twin's emulated controllers: one MuJoCo state of the scene,
// shared under one mutex by the UR controller's step thread (MujocoArmModel: the arm's servo
// with its torque limits, stepped for each controller period), the RG2 server's thread
// (MujocoGripperModel: the simulated RG2 firmware moving the fingers), the camera's render
// thread and the twin's control port (placing each trial's seeded scene, the pick monitors).
//
// Lock order: an emulator's own lock, then TwinWorld::mutex(); never the other way.
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "drivers/emulators/models.h"
#include "sim/sim_robot.h"
#include "sim/sim_state.h"

namespace pb {

class TwinWorld {
 public:
  // Starts with the scene's objects as compiled and the arm at its observe pose.
  explicit TwinWorld(std::shared_ptr<const SimScene> scene);
  const SimScene& scene() const { return *scene_; }
  std::shared_ptr<const SimScene> scene_ptr() const { return scene_; }
  std::mutex& mutex() const { return mutex_; }

  // Everything below under mutex().
  SimState& state() { return *state_; }
  SimWorld& world() { return *world_; }
  // A new scene (placed and settled elsewhere): replaces the state; the monitors start for
  // `target` (object index).
  void Install(std::unique_ptr<SimState> state, int target);
  // A pick of object `target` begins: fresh monitors (contacts, the target's rise, the scene
  // when the fingers close), as the simulator's SimWorld of a pick.
  void BeginPick(int target);
  // Why the twin stopped the arm itself in this pick (it hit the cell, or pushed on an object
  // it was blocked by), "" if it did not; and why the simulation became invalid ("" while
  // valid). Both cleared by BeginPick / Install.
  std::string contact_stop;
  std::string unstable;
  int picks = 0;    // BeginPick calls
  int scenes = 0;   // Install calls

 private:
  std::shared_ptr<const SimScene> scene_;
  std::unique_ptr<SimState> state_;
  std::unique_ptr<SimWorld> world_;
  mutable std::mutex mutex_;
};

// The UR10 of the simulated cell for UrEmulator: each controller step moves the servo's
// set-point linearly from the last command to this one across the step's physics steps, with
// the command's velocity fed forward (SimState::Step: the UR10's torque limits, gravity
// compensation, the held payload), and steps the world with its monitors. Asks the emulator
// for a protective stop, as SimArm stops, when the robot hits the cell (deeper than the world's
// collision depth) or stays more than settle_tolerance from a command at rest for
// blocked_time while touching an object.
class MujocoArmModel : public EmulatedArmModel {
 public:
  explicit MujocoArmModel(TwinWorld& world);
  EmulatedArmState Step(double dt, const Ur10Joints& q_command) override;
  EmulatedArmState State() const override;
  std::optional<std::string> TakeProtectiveStop() override;
  // After a scene reset (under the world's lock): the arm rests at q and the last command is q.
  void Reset(const Ur10Joints& q);

  double settle_tolerance = 2e-3;  // rad, as SimArm
  double blocked_time = 0.5;       // s, as SimArm's settle timeout

 private:
  TwinWorld& world_;
  Ur10Joints last_command_ = Ur10Joints::Zero();
  bool have_command_ = false;
  EmulatedArmState state_;
  double blocked_for_ = 0;
  std::optional<std::string> pending_stop_;
};

// The RG2 of the simulated cell for Rg2Emulator: widths at the emulator's interface are
// between the aluminium fingers, the simulated opening is between the pads, the fingertip
// offset between them (the twin uses 0: the simulated pads are the fingertips). Commands go
// to the simulated firmware (sim/rg2_model.h); Step() only reads it (the arm model steps the
// physics).
class MujocoGripperModel : public EmulatedGripperModel {
 public:
  MujocoGripperModel(TwinWorld& world, double fingertip_offset_m = 0.0);
  void Command(double target_width_m, double force_n) override;
  void Stop() override;
  EmulatedGripperState Step(double dt) override;
  EmulatedGripperState State() const override { return state_; }

 private:
  EmulatedGripperState Read();
  TwinWorld& world_;
  double offset_;
  EmulatedGripperState state_;
};

}  // namespace pb
