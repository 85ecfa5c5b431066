#include "tools/planner_commands.h"

#include <cstdio>
#include <memory>

#include "pipeline/check.h"
#include "pipeline/perception/antipodal_segments_planner.h"
#include "pipeline/perception/seed_planners.h"
#include "sim/antipodal_training.h"
#include "sim/trial.h"

namespace pb {

namespace {

struct TrainAntipodalCommand {
  std::vector<std::filesystem::path> suites;
  AntipodalTrainOptions options;
  std::filesystem::path out;
};

int RunTrainAntipodal(const TrainAntipodalCommand& c) {
  nlohmann::json report;
  const SegmentClassifier svm = TrainAntipodalClassifier(c.suites, c.options, &report);
  const auto out = c.out.empty() ? ShippedSvmModel() : c.out;
  if (!out.parent_path().empty()) std::filesystem::create_directories(out.parent_path());
  svm.Save(out);
  report["out"] = out.string();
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
  train->options.progress = true;
  t->add_option("--frames", train->options.frames_per_object, "training frames per object and suite (default 40)")
      ->check(CLI::Range(1, 100000));
  t->add_option("--out", train->out, "SVM model file (default: models/perception/antipodal_svm.yaml)");
  t->add_option("--validation-every", train->options.validation_every,
                "hold out every n-th frame for the reported accuracy (0: none; default 5)")
      ->check(CLI::Range(0, 1000));
  return [t, train]() -> int {
    if (t->parsed()) return RunTrainAntipodal(*train);
    return -1;
  };
}

}  // namespace pb
