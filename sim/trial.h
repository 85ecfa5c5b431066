// One simulated pick trial, end to end: settle the seeded scene, run the pick cycle through
// the simulated Arm, Gripper and Camera with the chosen planner, and score the physical
// outcome: success, or exactly one failure class.
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "pipeline/pick_cycle.h"
#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/sim_robot.h"

namespace pb {

// The outcomes a trial can have.
inline constexpr const char* kOutcomes[] = {
    "success", "no_detection", "no_grasp", "unreachable", "collision", "missed",
    "slipped", "wrong_object", "sim_unstable", "timeout"};

// Makes a user's own planner for a trial (it may read the truth from the state, as the
// oracle does, or only the frame it is given).
using PlannerFactory = std::function<std::unique_ptr<GraspPlanner>(const SimState&)>;

// Starts from the scenario's `pick` and `scoring` sections (TrialConfigFor), so that command
// line overrides apply on top of the scenario.
struct TrialConfig {
  std::string planner = "oracle";  // a built-in planner, used when make_planner is empty
  PlannerFactory make_planner;
  std::optional<std::string> noise;  // depth noise profile; default: the scenario's
  PickConfig pick;
  ScoreConfig score;
};

struct TrialResult {
  std::string scenario;
  int trial = 0;
  std::uint64_t seed = 0;
  std::string planner;
  std::string target, target_shape;
  std::string outcome;   // one of kOutcomes
  std::string stage;     // where the cycle ended
  std::string message;
  double lift_height = 0;     // m, highest rise of the target while held between the pads
  double final_rise = 0;      // m, rise of the target at the end
  bool target_out_of_bin = false;
  bool held_at_end = false;
  std::vector<std::pair<std::string, double>> displacement;  // non-targets, m, end vs settled
  std::optional<GraspHandle> handle;
  int handles = 0, handle_index = -1;
  std::vector<std::string> rejections;
  // Timings: wall clock (s) and simulated time (s).
  double settle_wall_s = 0, capture_wall_s = 0, perception_wall_s = 0, planning_wall_s = 0;
  double execution_sim_s = 0, execution_wall_s = 0, total_wall_s = 0, sim_time_s = 0;
  RgbdFrame frame;  // the captured frame (not in the JSON)

  nlohmann::json ToJson() const;
};

TrialConfig TrialConfigFor(const Scenario& scenario);

// The physical verdict from the world's state after the cycle (exposed for tests).
std::string ScoreOutcome(const PickCycleResult& cycle, const SimWorld& world,
                         const ScoreConfig& config, TrialResult& out);

// The cell as the pick cycle sees it, taken from the scene (the real backend loads the
// same struct from its configuration).
PickCell MakePickCell(const SimScene& scene);

// Runs one trial of `scene` with `seed`. Never throws for a failed pick or an unstable
// simulation (those are outcomes); throws InputError for an unknown planner or a scene that
// cannot be settled.
TrialResult RunTrial(const std::shared_ptr<const SimScene>& scene, std::uint64_t seed,
                     const TrialConfig& config, Renderer& renderer, int trial_index = 0);

}  // namespace pb
