// Backend `sim`: the MuJoCo cell behind the backend seam (pipeline/campaign/backend.h). Opening
// it for a scenario assembles and compiles the scene and makes an OSMesa renderer; each scene is
// placed and settled from its seed; each pick runs through the simulated Arm, Gripper and Camera,
// with the truth of every object and the physical scorer.
#pragma once

#include <memory>
#include <string>

#include "pipeline/campaign/backend.h"
#include "sim/sim_robot.h"

namespace pb {

std::shared_ptr<const Backend> MakeSimBackend();

// MuJoCo's version, e.g. "2.2.2", as written into the records.
std::string MujocoVersion();

// The physical verdict from the world's state after the cycle (exposed for tests): success
// when the target rose at least config.min_lift, left the bin and is held between both pads;
// else exactly one failure class.
std::string ScoreOutcome(const PickCycleResult& cycle, const SimWorld& world, const ScoreConfig& config,
                         TrialResult& out);

// The truth of a simulated state (every object's pose in the base frame, shape, size).
class SimTruth : public Truth {
 public:
  explicit SimTruth(const SimState& state) : state_(state) {}
  std::vector<TrueObject> Objects() const override;
  const SimState& state() const { return state_; }

 private:
  const SimState& state_;
};

}  // namespace pb
