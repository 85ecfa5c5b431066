// `pickbench validate`: go or no-go for a cell (and a pipeline) before the real arm moves. The
// results of each check (reachability maps, simulated picks, safety envelope, calibration,
// the suite's thresholds), the go/no-go table made from them, and the report: heat maps (PNG),
// report.md, a self-contained report.html and report.json.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/validation/camera_check.h"
#include "pipeline/validation/reachability.h"
#include "pipeline/validation/safety_envelope.h"

namespace pb {

// One simulated pick at a grid point (heading 0) and what the map said there.
struct SimPickRow {
  std::string object, pose;
  Placement at;
  bool map_feasible = false;
  std::string outcome, message;
  std::filesystem::path scenario;
};

struct CalibrationRow {
  std::filesystem::path frame;
  CameraCheck check;
  Eigen::Isometry3d X_FC_corrected = Eigen::Isometry3d::Identity();  // the mount it implies
  std::filesystem::path residual_png;  // |recorded - rendered| image
};

struct SuiteRow {
  std::string backend;  // sim (in process) or twin (the network path)
  std::string planner, scenario;
  int successes = 0, trials = 0;
  double rate = 0, min_success = 0;
  bool passed = false;
  std::string note;  // the twin's: agreement with the in-process outcomes, seed by seed
};

// One line of the go/no-go table.
struct GoRow {
  std::string check, figure, threshold;
  std::string status;  // pass | fail | not run
  std::string note;
};

struct ValidationResult {
  std::string cell_name;
  std::filesystem::path cell_file;
  std::vector<ReachMap> maps;
  std::vector<std::filesystem::path> map_pngs;  // one per map, relative to the report
  std::vector<SimPickRow> sim_picks;
  SafetyEnvelope safety;
  std::optional<Ur10Joints> max_torque;  // N m, from the simulator's inverse dynamics
  std::vector<CalibrationRow> calibration;
  std::string suite_note;                // why the suite did not run, or what ran
  std::vector<SuiteRow> suite;
  std::string twin_status;               // "" (ran, rows in `suite`), "not run" or "fail" (did not start)
  std::string twin_note;                 // how the network path ran, or why not
  std::vector<GoRow> table;
  double wall_s = 0;
  double cpu_s = 0;  // user + system of this process and its waited-for children (the workers)
  std::vector<std::pair<std::string, double>> stage_wall_s;
  std::vector<std::pair<std::string, double>> stage_cpu_s;
  bool Go() const;  // no row failed
};

// The go/no-go table from the results and the cell's thresholds.
std::vector<GoRow> MakeGoTable(const ValidationResult& r, const CellConfig& cell);

// The heat map of one reachability map: the bin floor seen from above, the back of the bin at
// the top and the robot's side at the bottom; each grid cell coloured by the fraction of
// headings with a feasible grasp (red 0, yellow 1/2, green 1), lettered by the cause where
// none is feasible, and the simulated picks marked (a ring: success; a cross: a failure in the
// physics; a dot: the pick cycle found no feasible handle either).
// Returns the BGR image.
cv::Mat DrawReachMap(const ReachMap& map, const PickCell& cell, const std::vector<SimPickRow>& sim);
// The letter of each cause in the map's legend (A, B, ... in the order of Causes()).
std::vector<std::pair<std::string, std::string>> CauseLegend(const ReachMap& map);

// Writes report.md, report.html (images embedded) and report.json into `out`; the PNGs named
// in the result must already be there.
void WriteValidationReport(const ValidationResult& r, const CellConfig& cell, const std::filesystem::path& out);

}  // namespace pb
