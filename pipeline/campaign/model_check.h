// Trained models that follow the objects: where planner gmm_handles finds the models of a
// scenario's objects, and the check a campaign makes before its first trial that every object
// that can be a target has a model trained on that very object (same name and appearance).
//
// Model folders of a scenario, searched in this order (the first model whose appearance matches
// serves; a model of the same name trained on another object never does):
//   1. models trained by the run itself (--train-missing, <out>/models),
//   2. the --models folders, in the order given,
//   3. the folder `models/` beside the scenario file (where `pickbench train-gmm SCENARIO` writes),
//   4. the shipped models/perception.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/campaign/scenario.h"

namespace pb {

// The folder beside a scenario that holds its models: <scenario dir>/models.
std::filesystem::path ScenarioModelsDir(const std::filesystem::path& scenario_file);

// The search order above (folders that do not exist are kept: they are skipped when searched).
std::vector<std::filesystem::path> ModelDirsFor(const Scenario& scenario,
                                                const std::vector<std::filesystem::path>& trained_dirs,
                                                const std::vector<std::filesystem::path>& user_dirs);

// An object that may be a target of a scenario and has no model trained on it.
struct MissingModel {
  std::string scenario;
  ObjectConfig object;   // nominal (a library draw: its entry)
  std::string reason;    // "no model" or which files hold a model of another object of that name
  std::filesystem::path scenario_file;
};

// Whether planner `planner` (with detector `detector`; backend_has_truth decides what auto is)
// needs trained GMM models.
bool PlannerNeedsGmmModels(const std::string& planner);

// Every object of the scenarios that can be a target (a named target, else all of them, every
// entry a draw can pick included) without a GMM model trained on it in ModelDirsFor's folders.
std::vector<MissingModel> FindMissingModels(const std::vector<Scenario>& scenarios,
                                            const std::vector<std::filesystem::path>& trained_dirs,
                                            const std::vector<std::filesystem::path>& user_dirs);

// One message for all of them, with what to do.
std::string DescribeMissingModels(const std::vector<MissingModel>& missing, const std::string& planner);

}  // namespace pb
