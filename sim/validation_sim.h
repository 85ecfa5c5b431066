// The simulator's part of `pickbench validate`: simulated picks of the test objects at chosen
// placements (each one a scenario file, run as a campaign with the oracle so that the
// physics, the gripper and the scorer decide), and the joint torques the planned motions need
// (MuJoCo's inverse dynamics of the arm with the RG2 and the camera housing).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/validation/reachability.h"

namespace pb {

struct SimPickRequest {
  const ValidationObject* object = nullptr;
  std::string pose;
  Placement at;
  bool map_feasible = false;  // what the reachability map says here
};

struct SimPickResult {
  SimPickRequest request;
  std::filesystem::path scenario;  // the scenario file written for it (re-run with `pickbench pick`)
  std::string outcome, message;
};

// Writes one scenario per request into `dir` (on `cell_file`) and runs them, one trial each,
// with the oracle in `jobs` worker processes. Call before anything renders in this process.
std::vector<SimPickResult> RunSimulatedPicks(const std::filesystem::path& cell_file,
                                             const std::vector<SimPickRequest>& requests,
                                             const std::filesystem::path& dir, int jobs);

// Highest |torque| per joint (N m) that the trajectories need, by MuJoCo's inverse dynamics of
// the cell's arm (no contacts, no passive servo damping; the payload is not included), sampled
// every dt seconds.
Ur10Joints MaxInverseDynamicsTorque(const std::filesystem::path& cell_file,
                                    const std::vector<const JointTrajectory*>& trajectories, double dt);

}  // namespace pb
