// The planners eval-perception --planner runs on a perception suite's frames: the perception
// planners of pipeline/perception/seed_planners.h, built per frame with that frame's instance
// ids (the truth_box detector's), the suite's GMM and histogram models and the segment SVM.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "sim/perception_eval.h"

namespace pb {

// gmm_handles, gmm_handles_nogmm, quadric_handles, antipodal_segments, NAME+refine. The GMM
// and SVM files are loaded once. Throws InputError for an unknown name or a missing model.
std::vector<EvalPlanner> MakeEvalPlanners(const std::vector<std::string>& names, const PerceptionSuite& suite,
                                          const std::string& detector, const std::filesystem::path& svm_model);

// The SVM model file shipped with the project (models/perception/antipodal_svm.yaml).
std::filesystem::path ShippedSvmModel();

}  // namespace pb
