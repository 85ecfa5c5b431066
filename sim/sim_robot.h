// The simulator behind the Arm, Gripper and Camera interfaces. All three share one
// SimWorld: the SimState being stepped, the renderer, and the monitors the scorer reads
// (robot-to-cell contacts, how high the target rose, the scene when the fingers closed).
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "pipeline/robot/robot.h"
#include "sim/depth_noise.h"
#include "sim/renderer.h"
#include "sim/sim_state.h"

namespace pb {

class SimWorld {
 public:
  SimWorld(SimState& state, int target_index);
  SimState& state() { return state_; }
  const SimState& state() const { return state_; }
  int target_index() const { return target_; }

  // One physics step plus the monitors. A contact of the robot with the cell deeper than
  // collision_depth marks a collision (the arm then stops).
  void Step();

  // Robot geoms (arm, gripper, camera housing) and cell geoms (rack, floor, pedestal).
  bool IsRobotGeom(int g) const { return geom_robot_[g]; }
  bool IsCellGeom(int g) const { return geom_cell_[g]; }
  // The name of an object geom the robot touches now, or "" (objects held between both pads
  // are payload and do not count).
  std::string RobotContactWithObject() const;
  // Whether object i touches both finger pads.
  bool HeldBetweenPads(int object_index) const;

  // Called after every physics step with nullptr and at the end of each arm motion ("arm"), hold
  // ("hold") and gripper move ("close" for the close, else "gripper"): the trial recorder
  // (sim/trial_recorder.h) samples there.
  std::function<void(const char* event)> observer;

  double collision_depth = 0.003;  // m
  std::optional<std::string> collision;  // first robot-to-cell contact: "part vs obstacle"
  double target_max_rise = 0;      // m, above its settled height, while held between the pads
  double target_max_rise_any = 0;  // m, above its settled height, at any moment
  std::vector<Eigen::Isometry3d> settled;  // object poses when the world was made
  // Object poses when closing began: the first gripper command to a width below kCloseBelow
  // (the pick cycle closes to 0; pre-shaping to a handle's opening before the approach is no close).
  std::optional<std::vector<Eigen::Isometry3d>> at_close;
  // Per object: between both pads at some step after closing began (the target's entry says
  // whether the fingers ever took it, another's that they took that one).
  std::vector<char> gripped;
  static constexpr double kCloseBelow = 0.01;  // m, the smallest object the RG2 can hold (scenarios/README.md)

 private:
  SimState& state_;
  int target_;
  std::vector<bool> geom_robot_, geom_cell_;
  int left_pad_ = -1, right_pad_ = -1;
  std::vector<int> touch_;  // scratch: pad contact bits per instance (0 = no object)
};

class SimArm : public Arm {
 public:
  explicit SimArm(SimWorld& world) : world_(world) {}
  Ur10Joints JointPositions() const override;
  Eigen::Isometry3d FlangePose() const override;
  MotionResult Execute(const JointTrajectory& trajectory, double timeout_s) override;
  MotionResult Hold(double seconds) override;
  void Stop() override;
  double Now() const override { return world_.state().time(); }

  double start_tolerance = 0.01;   // rad, trajectory start vs measured configuration
  double settle_tolerance = 2e-3;  // rad, after the trajectory
  double settle_timeout = 0.5;     // s

 private:
  MotionResult ExecuteMotion(const JointTrajectory& trajectory, double timeout_s);
  SimWorld& world_;
};

class SimGripper : public Gripper {
 public:
  explicit SimGripper(SimWorld& world) : world_(world) {}
  MotionResult Move(double width_m, double force_n, double timeout_s) override;
  double Width() const override;
  bool Busy() const override;
  bool GripDetected() const override;
  void Stop() override;

 private:
  SimWorld& world_;
};

class SimCamera : public Camera {
 public:
  // Renders `camera_id` with the scenario's (seeded) lights and the given depth noise.
  SimCamera(SimWorld& world, Renderer& renderer, int camera_id, DepthNoiseProfile noise,
            const KinectV1NoiseConfig& noise_config,
            std::uint64_t seed);
  RgbdFrame Capture(double timeout_s) override;

 private:
  SimWorld& world_;
  Renderer& renderer_;
  int camera_id_;
  DepthNoiseProfile noise_;
  KinectV1NoiseConfig noise_config_;
  std::vector<RenderLight> lights_;
  std::mt19937_64 noise_rng_;
};

}  // namespace pb
