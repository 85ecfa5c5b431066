// The planner registry: every grasp planner is made here by name from a PlannerContext (the
// gripper, the cell, the model folders, the detector choice and, only where the backend knows
// it, the truth). Nothing here knows which backend runs; planners that need the truth (the
// oracle, the truth_box detector) say so, and asking for them without truth is bad input.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/core/truth.h"
#include "pipeline/perception/depth_segmentation.h"
#include "pipeline/perception/gmm.h"
#include "pipeline/perception/histogram_detector.h"
#include "pipeline/perception/planner.h"
#include "pipeline/robot/cell.h"

namespace pb {

struct PlannerContext {
  GripperSpec gripper;              // the cell's gripper
  const PickCell* cell = nullptr;   // the cell (the oracle needs the bin's frame)
  const Truth* truth = nullptr;     // nullptr on a backend without truth (the real cell)
  // The detector of the detector-based planners: "auto" (truth_box where there is truth,
  // else histogram), "truth_box", "histogram", or "box_file" (boxes written by another
  // program into `box_file`, see pipeline/perception/README.md).
  std::string detector = "auto";
  std::filesystem::path box_file;
  // Folders with trained models (*_gmm.json and their *_gmm_histogram.json), searched in
  // order: the first folder that has an object's model wins. Empty: the shipped models/perception.
  std::vector<std::filesystem::path> model_dirs;
  // What each object of the scene looks like (ObjectAppearance of pipeline/campaign/
  // object_library.h, by name): a trained model serves an object only when the appearance it was
  // trained on is this one, so that two objects of the same name in different scenarios never
  // share a model. Empty: the first model of the name (in model_dirs order) serves.
  std::map<std::string, std::string> appearances;
};

struct PlannerInfo {
  std::string name;
  std::string description;
  bool needs_truth = false;  // only on a backend with truth (the simulator)
};

// The registered planners, in the order `pickbench planners` lists them.
const std::vector<PlannerInfo>& RegisteredPlanners();
std::vector<std::string> PlannerNames();

// Checks a planner name before any trial runs: throws InputError for an unknown name (listing
// the registered ones) or a planner that needs truth on a backend without it.
void CheckPlannerName(const std::string& name, bool backend_has_truth);
// Checks a detector name the same way ("auto" and the names of DetectorNames()).
void CheckDetectorName(const std::string& name, bool backend_has_truth);

// Besides the registered names: NAME+refine (the shape-matching refine stage, refine_stage.h)
// over any perception planner, e.g. gmm_handles+refine.
// Makes planner `name`. Throws InputError like CheckPlannerName, or naming a missing model.
std::unique_ptr<GraspPlanner> MakePlanner(const std::string& name, const PlannerContext& context);

// The shipped model folder, models/perception of this source tree.
std::filesystem::path ShippedModelsDir();
// Every *_gmm.json of the folders (empty: the shipped folder), in search order (the folders in
// order, each folder's files in name order), loaded once per process.
std::vector<std::pair<std::filesystem::path, std::shared_ptr<const GmmModelSet>>> GmmModelFiles(
    const std::vector<std::filesystem::path>& dirs);
// The model that serves object `name` of appearance `appearance` ("": any): the first in search
// order whose recorded appearance is that one; `mismatched` lists the files that hold a model of
// the name trained on another object (or on one they did not record).
struct GmmModelChoice {
  const GmmObjectModel* model = nullptr;
  std::filesystem::path file;
  std::vector<std::filesystem::path> mismatched;
  bool unrecorded = false;  // one of them records no appearance (written before pickbench recorded it)
};
GmmModelChoice ChooseGmmModel(const std::vector<std::pair<std::filesystem::path, std::shared_ptr<const GmmModelSet>>>& files,
                              const std::string& name, const std::string& appearance);
// The models of the folders merged into one set: per object the one ChooseGmmModel picks for
// its appearance in `appearances` (absent there: the first of its name). Loaded once per
// process, folder list and appearances. Throws InputError when no folder holds a model file.
std::shared_ptr<const GmmModelSet> LoadGmmModels(const std::vector<std::filesystem::path>& dirs,
                                                 const std::map<std::string, std::string>& appearances = {});
// The same for the histogram detector's templates (*_histogram.json).
std::shared_ptr<const HistogramDetectorModel> LoadHistogramModels(const std::vector<std::filesystem::path>& dirs);

// The segment SVM of antipodal_segments: antipodal_svm.yaml of the first folder that has one
// (empty: the shipped models/perception), loaded once per process and folder list. Throws
// InputError when none has it.
inline constexpr const char* kSegmentSvmFile = "antipodal_svm.yaml";
std::shared_ptr<const SegmentClassifier> LoadSegmentSvm(const std::vector<std::filesystem::path>& dirs);

}  // namespace pb
