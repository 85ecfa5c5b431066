// The seed planners' subcommands of pickbench: train-antipodal (the segment SVM of
// antipodal_segments), and the planner factories that eval-perception --planner uses.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "sim/perception_eval.h"

namespace pb {

// Adds train-antipodal to `app`; the returned function runs it when it was parsed and returns
// its exit code, or -1 when it was not.
std::function<int()> AddPlannerCommands(CLI::App& app);

// Planners for EvaluatePerception by name (pipeline/perception/seed_planners.h: gmm_handles,
// gmm_handles_nogmm, quadric_handles, antipodal_segments, NAME+refine), each built per frame
// with that frame's instance ids, the detector, the suite's GMM and histogram models and the
// SVM model file (loaded once). Throws InputError for an unknown name or a missing model.
std::vector<EvalPlanner> MakeEvalPlanners(const std::vector<std::string>& names, const PerceptionSuite& suite,
                                          const std::string& detector, const std::filesystem::path& svm_model);

// The SVM model file shipped with the project (models/perception/antipodal_svm.yaml).
std::filesystem::path ShippedSvmModel();

}  // namespace pb
