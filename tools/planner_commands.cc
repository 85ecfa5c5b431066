#include "tools/planner_commands.h"

#include <cstdio>
#include <memory>

#include "pipeline/check.h"
#include "pipeline/perception/antipodal_segments_planner.h"
#include "pipeline/perception/seed_planners.h"
#include "pipeline/perception/truth_box_detector.h"
#include "pipeline/pick_cycle.h"
#include "pipeline/random.h"
#include "sim/trial.h"

namespace pb {

namespace {

struct TrainAntipodalCommand {
  std::vector<std::filesystem::path> suites;
  int frames = 40;  // training frames per object and suite
  std::filesystem::path out;
  int validation_every = 5;  // every n-th frame is held out for the reported accuracy
};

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

int RunTrainAntipodal(const TrainAntipodalCommand& c) {
  const double t0 = WallSeconds();
  const AntipodalSegmentsConfig planner_cfg;  // the crop and segmentation the planner uses
  std::vector<LabelledSegment> set;
  int frames = 0;
  nlohmann::json suites = nlohmann::json::array();
  for (const auto& file : c.suites) {
    const PerceptionSuite suite = LoadPerceptionSuite(file);
    suites.push_back(suite.name);
    ForEachSuiteFrame(suite, FramePurpose::kTrain, c.frames, [&](const EvalFrame& f) {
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
      if (frames % 25 == 0)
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
  nlohmann::json report = {{"suites", suites}, {"frames", frames}, {"frames_per_object", c.frames},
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
  const auto out = c.out.empty() ? ShippedSvmModel() : c.out;
  if (!out.parent_path().empty()) std::filesystem::create_directories(out.parent_path());
  final_model.Save(out);
  report["out"] = out.string();
  report["wall_s"] = WallSeconds() - t0;
  std::printf("%s\n", report.dump(2).c_str());
  return 0;
}

}  // namespace

std::filesystem::path ShippedSvmModel() { return PerceptionModelsDir() / "antipodal_svm.yaml"; }

std::vector<EvalPlanner> MakeEvalPlanners(const std::vector<std::string>& names, const PerceptionSuite& suite,
                                          const std::string& detector, const std::filesystem::path& svm_model) {
  auto base_of = [](std::string n) {
    while (n.ends_with("+refine")) n.resize(n.size() - 7);
    return n;
  };
  std::shared_ptr<const GmmModelSet> gmm;
  std::shared_ptr<const SegmentClassifier> svm;
  for (const auto& n : names) {
    if (!IsSeedPlanner(n)) {
      std::string list;
      for (const auto& k : SeedPlannerNames()) list += (list.empty() ? "" : ", ") + k;
      throw InputError("eval-perception: unknown planner '" + n + "' (known: " + list + ", each also as NAME+refine)");
    }
    if (base_of(n) == "gmm_handles" && !gmm) {
      if (!std::filesystem::exists(suite.gmm_model))
        throw InputError(suite.gmm_model.string() + ": no GMM model file; run pickbench train-gmm " +
                         suite.file.string() + " first");
      gmm = std::make_shared<const GmmModelSet>(GmmModelSet::Load(suite.gmm_model));
    }
    if (base_of(n) == "antipodal_segments" && !svm)
      svm = std::make_shared<const SegmentClassifier>(SegmentClassifier::Load(svm_model));
  }
  std::vector<EvalPlanner> out;
  for (const auto& n : names)
    out.push_back({n, [n, gmm, svm, detector, histogram = suite.histogram_model,
                       gmm_file = suite.gmm_model](const EvalFrame& f) {
                     SeedPlannerContext ctx;
                     ctx.detector = detector;
                     ctx.detector_options.instance_ids = f.instance_ids;
                     ctx.detector_options.histogram_model = histogram;
                     ctx.gmm_models = gmm;
                     ctx.gmm_model = gmm_file;
                     ctx.svm = svm;
                     return MakeSeedPlanner(n, ctx);
                   }});
  return out;
}

std::function<int()> AddPlannerCommands(CLI::App& app) {
  auto train = std::make_shared<TrainAntipodalCommand>();
  CLI::App* t = app.add_subcommand(
      "train-antipodal",
      "render perception suites' training frames and fit the segment SVM of planner antipodal_segments");
  t->add_option("suite", train->suites, "perception suite YAML file(s)")->required();
  t->add_option("--frames", train->frames, "training frames per object and suite (default 40)")
      ->check(CLI::Range(1, 100000));
  t->add_option("--out", train->out, "SVM model file (default: models/perception/antipodal_svm.yaml)");
  t->add_option("--validation-every", train->validation_every,
                "hold out every n-th frame for the reported accuracy (0: none; default 5)")
      ->check(CLI::Range(0, 1000));
  return [t, train]() -> int {
    if (t->parsed()) return RunTrainAntipodal(*train);
    return -1;
  };
}

}  // namespace pb
