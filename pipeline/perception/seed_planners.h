// Perception planners by name, from what every one of them may need: the detector choice, the
// detector's options (instance ids for truth_box, the histogram model file), the GMM models
// (gmm_handles) and the segment SVM (antipodal_segments). Names:
//   gmm_handles, gmm_handles_nogmm   (gmm_handles_planner.h)
//   quadric_handles                  (quadric_handles_planner.h)
//   antipodal_segments               (antipodal_segments_planner.h)
//   NAME+refine                      (refine_stage.h) over any of these, e.g. gmm_handles+refine
// The planner registry (planner_registry.h) builds the context from a PlannerContext and calls
// MakeSeedPlanner; eval-perception builds it per frame.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/perception/depth_segmentation.h"
#include "pipeline/perception/detector_factory.h"
#include "pipeline/perception/gmm.h"
#include "pipeline/perception/planner.h"

namespace pb {

struct SeedPlannerContext {
  std::string detector = "truth_box";  // for every planner built (truth_box | histogram)
  DetectorOptions detector_options;
  std::shared_ptr<const GmmModelSet> gmm_models;     // gmm_handles
  std::filesystem::path gmm_model;                   // its file, for messages
  std::shared_ptr<const SegmentClassifier> svm;      // antipodal_segments
  std::filesystem::path svm_model;                   // its file, loaded when svm is null
};

// The base names (without +refine), sorted as listed above.
std::vector<std::string> SeedPlannerNames();
// A base name, or base names joined with any number of "+refine".
bool IsSeedPlanner(const std::string& name);

// Builds the planner `name`. Throws InputError naming an unknown planner (and the known ones)
// or what the context lacks for it (the GMM models, the SVM model file).
std::unique_ptr<GraspPlanner> MakeSeedPlanner(const std::string& name, const SeedPlannerContext& context);

}  // namespace pb
