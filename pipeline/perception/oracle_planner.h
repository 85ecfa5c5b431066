// Planner `oracle`: grasp handles computed from the ground truth (the target's pose, shape and
// size), so it needs a backend with truth (the simulator). It proves the execution and the
// physics before perception is blamed.
#pragma once

#include "pipeline/core/truth.h"
#include "pipeline/perception/planner.h"
#include "pipeline/robot/cell.h"

namespace pb {

class OraclePlanner : public GraspPlanner {
 public:
  // Reads the truth at Plan() time (the frame is not used); the cell gives the bin's frame.
  OraclePlanner(const Truth& truth, const PickCell& cell) : truth_(truth), cell_(cell) {}
  std::string name() const override { return "oracle"; }
  PlanResult Plan(const RgbdFrame& frame, const std::string& target, const GripperSpec& gripper,
                  std::mt19937_64& rng) override;

  // Preferred approach in the bin frame: into the bin (+x), tilted down by this angle.
  double preferred_tilt = 0.35;  // rad
  double width_clearance = 0.015;  // m, a handle must be this much narrower than the opening

 private:
  const Truth& truth_;
  const PickCell& cell_;
};

}  // namespace pb
