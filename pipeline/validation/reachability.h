// Reachability map of a cell: for each test object of the cell file's `validation:` section,
// in each of its poses, on a grid of positions and headings over the target bin's floor, is
// there a grasp the arm can execute? The truth planner (`oracle`) gives the handles from the
// object's known pose and shape; each is planned like the pick cycle plans it (PlanHandle: IK
// with the cell's DH, the lines into and out of the bin, joint limits, clearance of the arm,
// the RG2 and the camera housing to the rack, the lift that fits under the bin above), from the
// cell's observe configuration. Nothing moves and no simulator is needed, so the same map is
// made for a real cell before its arm moves. Where no handle is feasible, the cause is the
// most frequent reason among the handles tried (for a collision: which robot part reaches
// which part of the rack).
//
// Frames: N bin (centre of the target bin's floor, x into the bin, z up), B robot base.
#pragma once

#include <string>
#include <vector>

#include "pipeline/pick/cell_file.h"
#include "pipeline/pick/handle_feasibility.h"

namespace pb {

// One placement of a test object: where and how it rests on the bin floor.
struct Placement {
  double x = 0, y = 0;   // m, object centre over the bin floor, bin frame N
  double heading = 0;    // rad, about the bin's z axis
};

// The pose in N of the object's frame resting on the bin floor at `at` in `pose` (standing:
// object z up; lying: object z along N's y at heading 0, resting on a side).
Eigen::Isometry3d RestingPose(const ValidationObject& object, const std::string& pose, const Placement& at);
// Radius of the object's footprint about its centre on the floor (m), for the grid's extent.
double FootprintRadius(const ValidationObject& object, const std::string& pose);

// The outcome at one grid cell and heading.
struct ReachSample {
  Placement at;
  bool feasible = false;
  int handles = 0;         // handles the oracle gave
  int handle_index = -1;   // the first feasible one (in the oracle's order)
  std::string cause;       // infeasible: the most frequent reason, e.g. "wrist_camera_housing vs rack_shelf2"
  std::string detail;      // infeasible: the first handle's full reason
  HandlePlan plan;         // feasible: the motions of the first feasible handle
  double handle_width = 0; // feasible: its closed width (m), the opening of the lift and retreat
};

struct ReachMap {
  std::string object, pose;         // e.g. "box", "standing"
  std::vector<double> xs, ys;       // grid coordinates (m, bin frame)
  int headings = 1;
  // samples[(iy * xs.size() + ix) * headings + k]
  std::vector<ReachSample> samples;
  const ReachSample& At(int ix, int iy, int k) const {
    return samples[(static_cast<std::size_t>(iy) * xs.size() + ix) * headings + k];
  }
  // Fraction of headings feasible at grid cell (ix, iy).
  double CellFraction(int ix, int iy) const;
  // Fraction of all samples that are feasible: the pickable fraction of the floor the object
  // can rest on (its footprint inside the bin), over headings.
  double PickableFraction() const;
  // Causes of the infeasible samples, most frequent first, with their counts.
  std::vector<std::pair<std::string, int>> Causes() const;
};

// The grid over the bin floor for an object: points grid_step apart, centred in the bin,
// where the footprint keeps 5 mm from the walls.
void MakeGrid(const PickCell& cell, const ValidationConfig& v, const ValidationObject& object,
              const std::string& pose, std::vector<double>& xs, std::vector<double>& ys);

// Plans the oracle's handles for the object resting at `at` and returns the first feasible
// one or the cause. `max_handles` caps the handles tried (best first).
ReachSample CheckPlacement(const PickCell& cell, const PickConfig& pick, const ValidationObject& object,
                           const std::string& pose, const Placement& at, int max_handles);

// The map of one object pose; `threads` workers share the grid (the result does not depend on
// their number).
ReachMap MakeReachMap(const PickCell& cell, const CellConfig& config, const ValidationObject& object,
                      const std::string& pose, int threads = 1);

// "wrist_camera_housing vs rack_shelf2" from a PlanHandle reason "...: A reaches B (...)", else
// the reason without its numbers (e.g. "grasp pose has no IK solution").
std::string CauseOf(const std::string& reason);

}  // namespace pb
