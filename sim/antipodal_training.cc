#include "sim/antipodal_training.h"

#include <cstdio>

#include "pipeline/core/check.h"
#include "pipeline/perception/antipodal_segments_planner.h"
#include "pipeline/perception/truth_box_detector.h"
#include "pipeline/pick/pick_cycle.h"
#include "pipeline/core/random.h"
#include "sim/perception_eval.h"

namespace pb {

namespace {

struct LabelledSegment {
  std::array<float, kSegmentFeatureCount> features;
  int label;
  bool validation;
};

nlohmann::json Confusion(const SegmentClassifier& c, const std::vector<LabelledSegment>& set, bool validation) {
  int tp = 0, fp = 0, tn = 0, fn = 0;
  for (const auto& s : set) {
    if (s.validation != validation) continue;
    const bool g = c.Graspable(s.features);
    if (s.label == 1) (g ? tp : fn)++;
    else (g ? fp : tn)++;
  }
  const int n = tp + fp + tn + fn;
  return {{"n", n}, {"true_positive", tp}, {"false_positive", fp}, {"true_negative", tn}, {"false_negative", fn},
          {"accuracy", n ? static_cast<double>(tp + tn) / n : 0.0},
          {"precision", tp + fp ? static_cast<double>(tp) / (tp + fp) : 0.0},
          {"recall", tp + fn ? static_cast<double>(tp) / (tp + fn) : 0.0}};
}

SegmentClassifier TrainImpl(const std::vector<std::filesystem::path>& files, const AntipodalTrainOptions& c,
                            nlohmann::json* report_out) {
  const double t0 = WallSeconds();
  const AntipodalSegmentsConfig planner_cfg;  // the crop and segmentation the planner uses
  std::vector<LabelledSegment> set;
  int frames = 0;
  nlohmann::json suites = nlohmann::json::array();
  for (const auto& file : files) {
    const PerceptionSuite suite = LoadPerceptionSuite(file);
    suites.push_back(suite.name);
    ForEachSuiteFrame(suite, FramePurpose::kTrain, c.frames_per_object, [&](const EvalFrame& f) {
      const bool validation = c.validation_every > 0 && frames % c.validation_every == c.validation_every - 1;
      ++frames;
      // The degraded truth box, as the planner's detector gives it at run time.
      TruthBoxDetector detector(f.instance_ids);
      for (std::size_t k = 0; k < f.targets.size(); ++k) {
        std::mt19937_64 rng = DeriveRng(f.seed, RngStream::kDetector, k);
        const DetectResult det = detector.Detect(f.frame, f.targets[k].name, rng);
        if (!det.detection) continue;
        const cv::Rect crop = AntipodalCrop(det.detection->box, planner_cfg, f.frame.depth.cols, f.frame.depth.rows);
        const DepthSegmentation seg = SegmentRgbdCrop(f.frame, crop, planner_cfg.hole_fill, planner_cfg.segmentation);
        if (!seg.ok()) continue;
        const std::vector<int> labels = LabelSegmentsFromTruth(seg, f.frame.instance_mask);
        for (std::size_t i = 0; i < seg.segments.size(); ++i)
          set.push_back({seg.segments[i].features, labels[i], validation});
      }
      if (c.progress && frames % 25 == 0)
        std::fprintf(stderr, "train-antipodal: %d frames, %zu segments (%.0f s)\n", frames, set.size(),
                     WallSeconds() - t0);
    });
  }
  std::vector<std::array<float, kSegmentFeatureCount>> x;
  std::vector<int> y;
  for (const auto& s : set)
    if (!s.validation) {
      x.push_back(s.features);
      y.push_back(s.label);
    }
  // Grid search (OpenCV's k-fold trainAuto) on the training frames, scored on the held-out
  // ones, then the final model on every frame with the chosen C and gamma.
  const SegmentClassifier tuned = SegmentClassifier::Train(x, y);
  nlohmann::json report = {{"suites", suites}, {"frames", frames}, {"frames_per_object", c.frames_per_object},
                           {"segments", set.size()}, {"C", tuned.c()}, {"gamma", tuned.gamma()},
                           {"training", Confusion(tuned, set, false)},
                           {"validation", Confusion(tuned, set, true)}};
  for (const auto& s : set)
    if (s.validation) {
      x.push_back(s.features);
      y.push_back(s.label);
    }
  SvmTrainParams fixed;
  fixed.auto_tune = false;
  fixed.c = tuned.c();
  fixed.gamma = tuned.gamma();
  const SegmentClassifier final_model = SegmentClassifier::Train(x, y, fixed);
  int pos = 0;
  for (int l : y) pos += l == 1;
  report["graspable"] = pos;
  report["ungraspable"] = static_cast<int>(y.size()) - pos;
  report["wall_s"] = WallSeconds() - t0;
  *report_out = report;
  return final_model;
}

}  // namespace

SegmentClassifier TrainAntipodalClassifier(const std::vector<std::filesystem::path>& suites,
                                           const AntipodalTrainOptions& options, nlohmann::json* report) {
  PB_CHECK(options.frames_per_object >= 1 && options.validation_every >= 0,
           "train-antipodal: frames per object " << options.frames_per_object << ", validation every "
                                                 << options.validation_every);
  if (suites.empty()) throw InputError("train-antipodal: no perception suite given");
  nlohmann::json r;
  SegmentClassifier c = TrainImpl(suites, options, &r);
  if (report) *report = r;
  return c;
}

}  // namespace pb
