// One pick trial, end to end, on any backend: prepare the seeded scene, make the planner from
// the registry, run the pick cycle through the backend's Arm, Gripper and Camera, and let the
// backend's scorer decide: success, or exactly one failure class (pipeline/core/outcome.h).
// Also one declutter round (VGN protocol): picks from the same scene until it is clear.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/campaign/backend.h"
#include "pipeline/campaign/trial_result.h"
#include "pipeline/perception/planner_registry.h"

namespace pb {

// Makes a user's own planner for a pick (it may read ctx.truth where the backend has it).
using PlannerFactory = std::function<std::unique_ptr<GraspPlanner>(const PlannerContext& ctx)>;

// Starts from the scenario's `pick` and `scoring` sections (TrialConfigFor), so that command
// line overrides apply on top of the scenario.
struct TrialConfig {
  std::string planner = "oracle";  // a registered planner, used when make_planner is empty
  PlannerFactory make_planner;
  PickConfig pick;
  ScoreConfig score;
  std::string detector = "auto";   // for the detector-based planners (PlannerContext::detector)
  std::filesystem::path box_file;  // detector box_file
  std::vector<std::filesystem::path> model_dirs;  // PlannerContext::model_dirs
  bool record = false;  // PickSession::EnableRecording: the grasp strip and the 3D view's data
};

TrialConfig TrialConfigFor(const Scenario& scenario);

// Runs one trial with `seed`. Never throws for a failed pick, an unstable simulation or a scene
// that does not settle (those are outcomes); throws InputError for an unknown planner or a
// planner that cannot work on this target (e.g. no trained model).
TrialResult RunTrial(BackendInstance& backend, const Scenario& scenario, std::uint64_t seed,
                     const TrialConfig& config, int trial_index = 0);

// Why a declutter round ends (VGN protocol), on its last pick's round_end.
inline constexpr const char* kRoundEnds[] = {"clear", "no_grasp", "two_failures", "sim_unstable",
                                             "max_picks", "unsettled", "error"};

// One declutter round: prepares the seeded scene once, then picks repeatedly from it. Pick 0 is
// exactly RunTrial(..., seed, ...); each later pick's target is drawn by the seed among the
// objects still in the bin. After each pick the backend's EndPick removes a lifted object and
// lets the rest come to rest. The round ends when the bin is clear, no grasp is found
// (no_detection, no_grasp, unreachable), two picks in a row fail, the simulation becomes
// unstable, or `max_picks` (default 2 x objects + 1) were made; the last record carries the
// reason in round_end. Throws like RunTrial.
std::vector<TrialResult> RunDeclutterRound(BackendInstance& backend, const Scenario& scenario,
                                           std::uint64_t seed, const TrialConfig& config,
                                           int round_index = 0);

}  // namespace pb
