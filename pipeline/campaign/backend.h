// The backend seam: what the trial runner needs from whatever executes the picks - the
// simulator (sim/sim_backend.h) or the real UR10, RG2 and camera (drivers/). It gives the pick
// cycle its Arm, Gripper and Camera, the cell, and only where the backend knows them, the
// truth and a physical scorer. Nothing above this header knows which backend runs.
//
// The levels, each owning the next:
//   Backend          chosen by name (--backend sim|real); stateless, shared by the workers
//   BackendInstance  the backend opened for one scenario in one process (sim: the compiled
//                    scene and a renderer; real: the connections to the controllers)
//   SceneSession     one scene to pick from (sim: a seeded, settled bin; real: the bin as it is)
//   PickSession      one pick from that scene (its Arm, Gripper, Camera, truth and scorer)
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipeline/campaign/scenario.h"
#include "pipeline/campaign/trial_result.h"
#include "pipeline/core/truth.h"
#include "pipeline/pick/pick_cycle.h"
#include "pipeline/robot/cell.h"
#include "pipeline/robot/robot.h"

namespace pb {

class PickSession {
 public:
  virtual ~PickSession() = default;
  virtual Arm& arm() = 0;
  virtual Gripper& gripper() = 0;
  virtual Camera& camera() = 0;
  // The scene's truth, or nullptr on a backend without it.
  virtual const Truth* truth() const = 0;
  // The verdict after the cycle, into out.outcome (pipeline/core/outcome.h) with the fields
  // the backend can measure (lift height, held, displacements) and out.scored_by naming the
  // checks it used. Called once, after RunPickCycle returned.
  virtual void Score(const PickCycleResult& cycle, const ScoreConfig& config, TrialResult& out) = 0;
  // Asks the backend to record the pick for people (TrialResult::strip, after_lift, view), where
  // it can; called before the cycle. The default records nothing.
  virtual void EnableRecording() {}
};

class SceneSession {
 public:
  virtual ~SceneSession() = default;
  // The target of the first pick: the scenario's target, or one drawn by the seed.
  virtual std::string FirstTarget() const = 0;
  // Names of the objects still in the bin, in scenario order.
  virtual std::vector<std::string> ObjectsInBin() const = 0;
  // Those of them a random target may be drawn from: the ones the camera sees well enough
  // (the simulator: at least the scenario's target.min_visible of their surface). A backend
  // that cannot tell offers every object in the bin.
  virtual std::vector<std::string> VisibleObjects() const { return ObjectsInBin(); }
  // Wall time the scene took to prepare (settling), s.
  virtual double prepare_wall_s() const = 0;
  virtual std::unique_ptr<PickSession> BeginPick(const std::string& target, std::uint64_t seed) = 0;
  // After a pick of a declutter round: a lifted target leaves the scene, the robot goes back
  // to where it observes, and what is left comes to rest. Returns a problem that ends the
  // round (e.g. the simulation became unstable while settling), or "".
  virtual std::string EndPick(const TrialResult& pick) = 0;
};

class BackendInstance {
 public:
  virtual ~BackendInstance() = default;
  virtual const PickCell& cell() const = 0;
  // Prepares a scene with `seed`. Throws SceneNotSettledError when the scene cannot be brought
  // to rest (that trial's outcome is `unsettled`), InputError for a scenario that cannot work.
  virtual std::unique_ptr<SceneSession> StartScene(std::uint64_t seed) = 0;
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;
  virtual bool has_truth() const = 0;
  // How many worker processes may run trials at once (the real cell has one arm: 1).
  virtual int max_parallel() const = 0;
  // Versions that go into every record, e.g. {"mujoco_version": "2.2.2"}.
  virtual nlohmann::json Versions() const = 0;
  // Opens the backend for `scenario` in this process.
  virtual std::unique_ptr<BackendInstance> Open(const Scenario& scenario) const = 0;
};

}  // namespace pb
