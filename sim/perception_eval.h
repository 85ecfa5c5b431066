// Perception evaluation without the arm: a perception suite renders frames of single objects
// in several poses and of cluttered bins, with the truth, so that a perception planner can be
// scored on shape (P) and handle (H) detection and timed stage by stage (the layout of the
// GMM grasp-handle paper's Tables I-III). `pickbench train-gmm` and `pickbench
// eval-perception` are built on it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "pipeline/perception/planner.h"
#include "pipeline/robot/rg2_geometry.h"
#include "pipeline/campaign/scenario.h"
#include "sim/truth.h"

namespace pb {

// scenarios/perception_suite.yaml; keys documented in scenarios/README.md.
struct PerceptionSuite {
  std::filesystem::path file;
  std::string name;
  std::filesystem::path library;  // scenario whose objects are evaluated (resolved path)
  std::uint64_t seed = 0;
  std::string noise = "kinect_v1";
  int single_poses = 6;      // frames per object alone: even poses upright, odd lying (dropped)
  int clutter_frames = 12;   // frames of cluttered bins
  int clutter_objects = 5;   // objects per cluttered bin, chosen by the seed (0: all)
  int min_visible_pixels = 300;  // a target must show at least this many pixels to count
  std::filesystem::path gmm_model;  // model file that train-gmm writes (resolved path)
  std::filesystem::path histogram_model;  // histogram detector templates, written beside it
  int train_frames = 150;           // train-gmm: frames per object (the paper's 150)
  std::string description;
  std::map<std::string, int> lines;  // key -> line, for errors

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("name", name);
    v("description", description);
    v("library", library);
    v("seed", seed);
    v("noise", noise, OneOf{{"ideal", "kinect_v1", "realsense_d435"}});
    v("single_poses", single_poses, AtLeast(0));
    v("clutter_frames", clutter_frames, AtLeast(0));
    v("clutter_objects", clutter_objects, AtLeast(0));
    v("min_visible_pixels", min_visible_pixels, AtLeast(1));
    v("gmm_model", gmm_model);
    v("train_frames", train_frames, AtLeast(1));
    v("histogram_model", histogram_model);
  }
  void Validate(const ConfigCheck& c) const {
    c.Require(c.Has("library"), "library", "required: the scenario whose objects are evaluated");
    c.Require(c.Has("gmm_model"), "gmm_model", "required: the GMM model file");
  }
};

PerceptionSuite LoadPerceptionSuite(const std::filesystem::path& file);
// A perception suite for a scenario file itself (train-gmm SCENARIO, --train-missing): the
// scenario is the library, its models go to gmm_model (default: models/<stem>_gmm.json beside
// the scenario, where planner gmm_handles finds them), the other keys keep their defaults.
PerceptionSuite PerceptionSuiteForScenario(const std::filesystem::path& scenario,
                                           const std::filesystem::path& gmm_model = {});
// Whether a file is a perception suite (a top-level `library:`) rather than a scenario.
bool IsPerceptionSuiteFile(const std::filesystem::path& file);

// Frames are drawn from disjoint seed streams for training and evaluation.
enum class FramePurpose { kEvaluate = 0, kTrain = 1 };

struct EvalTarget {
  std::string name;
  Shape shape = Shape::kUnknown;
  int instance_id = 0;     // value in the frame's instance mask
  int visible_pixels = 0;
};

struct EvalFrame {
  std::string kind;        // "single" or "clutter"
  std::string pose;        // single: "upright" or "lying"; clutter: "pile"
  int index = 0;           // frame index within its kind
  std::uint64_t seed = 0;
  RgbdFrame frame;         // with the suite's depth noise applied
  std::vector<ObjectTruth> truth;  // every object of the scene
  std::map<std::string, int> instance_ids;  // object name -> instance mask value
  std::vector<EvalTarget> targets;  // objects that show at least min_visible_pixels
};

// Renders the suite's frames one at a time and hands each to `visit` (frames are large, so
// they are not kept). Evaluation: single_poses frames per object, then clutter_frames.
// Training: `frames_per_object` frames per object, half alone, half in clutter, counting
// each visible object of a cluttered frame. Deterministic in the suite seed.
// Every object the library scenario can show is rendered (its library draws' entries included,
// drawn per frame); `only` restricts that to some of them. Training frames count meshes as
// targets too (evaluation scores primitive shapes and leaves them out).
void ForEachSuiteFrame(const PerceptionSuite& suite, FramePurpose purpose, int frames_per_object,
                       const std::function<void(const EvalFrame&)>& visit,
                       const std::set<std::string>* only = nullptr);

// Checks a grasp handle against the truth of the scene: the tool centre inside the target
// (within `tolerance` of its surface), the target's span along the closing axis below the
// gripper's opening, and the open fingers clear of every other object. Returns the reason it
// is not valid, or nullopt when it is.
std::optional<std::string> CheckHandleAgainstTruth(const GraspHandle& handle,
                                                   const std::string& target,
                                                   const std::vector<ObjectTruth>& truth,
                                                   const GripperSpec& gripper,
                                                   double tolerance = 0.015);

// One target of one frame run through a planner.
struct PerceptionSample {
  std::string kind, pose, object;
  int frame = 0;
  Shape true_shape = Shape::kUnknown;
  Shape detected_shape = Shape::kUnknown;
  bool detected = false;      // the detector found the target
  bool primitive_ok = false;  // P: the detected shape is the true one
  bool handle_ok = false;     // H: the best handle is valid against the truth
  int handles = 0;
  std::string reason;         // no handle / invalid handle reason
  // m, distance of the target's true centre from the best handle's approach axis (the line
  // through the tool centre along z; NaN without a handle): how far off the centre the pads
  // hold the object, what the refine stage's rescoring is about (gravity's lever arm).
  double centroid_offset = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::pair<std::string, double>> stage_seconds;
  double total_seconds = 0;
};

// Aggregates: confusion matrix and accuracy per object (Tables I/II), P and H per shape for
// single and cluttered scenes (Table III), latency per stage (median, 95th percentile).
nlohmann::json SummarizePerception(const std::vector<PerceptionSample>& samples,
                                   const std::string& variant);
// Markdown tables of one or more summaries (one per planner variant).
std::string PerceptionMarkdown(const std::vector<nlohmann::json>& summaries);

// pickbench train-gmm: renders the suite's training frames, takes each visible object's box
// from the degraded truth_box detector (as the planner sees it at run time) and its truth
// mask as labels, trains the target and background GMMs of every object and the histogram
// detector's templates, and writes suite.gmm_model and suite.histogram_model (or the paths
// given). Returns a JSON report (frames, pixels, components per object).
struct TrainOptions {
  int frames_per_object = 150;
  std::filesystem::path gmm_out, histogram_out;  // empty: the suite's paths
  bool progress = false;                         // a line per 25 frames on stderr
  std::set<std::string> only;                    // train these objects only (empty: all)
};
nlohmann::json TrainPerceptionModels(const PerceptionSuite& suite, const TrainOptions& options);

// pickbench eval-perception: runs planner gmm_handles on every target of every evaluation
// frame, with the GMM stage on and off (variants "gmm_handles", "gmm_handles_nogmm"), and
// writes perception.json, perception.md and images of the first frames into out_dir.
// Another planner to evaluate on the same frames: built once per frame (the frame's instance
// ids are what the truth_box detector needs), named by the planner it makes.
struct EvalPlanner {
  std::string name;
  std::function<std::unique_ptr<GraspPlanner>(const EvalFrame&)> make;
};

struct EvalOptions {
  std::string detector = "truth_box";
  std::vector<bool> use_gmm = {true, false};
  // When not empty, these planners run instead of the use_gmm variants.
  std::vector<EvalPlanner> planners;
  std::filesystem::path out_dir;
  int images = 6;          // frames whose segments / GMM / handles images are written
  bool progress = false;
  std::vector<std::filesystem::path> model_dirs;  // --models: folders instead of the suite's model file
};
// Returns the summaries (one per variant).
std::vector<nlohmann::json> EvaluatePerception(const PerceptionSuite& suite, const EvalOptions& options);

// The sample's percentile (0-100) by linear interpolation; NaN for no values.
double Percentile(std::vector<double> values, double percent);

}  // namespace pb
