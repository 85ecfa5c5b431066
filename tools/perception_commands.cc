// pickbench train-gmm and eval-perception.
#include "tools/commands.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "pipeline/core/file_io.h"
#include "sim/perception_eval.h"
#include "tools/eval_planners.h"

namespace pb {

namespace {

struct TrainCommand {
  std::filesystem::path suite;
  int frames = 0;  // 0: the suite's train_frames
  std::filesystem::path out, histogram_out;
};

struct EvalCommand {
  std::filesystem::path suite;
  std::filesystem::path out = "out/perception";
  std::string detector = "truth_box";
  std::string gmm = "both";  // on | off | both
  std::filesystem::path model;
  std::vector<std::filesystem::path> models;
  int images = 6;
  std::vector<std::string> planners;  // empty: gmm_handles with the GMM stage per --gmm
  std::filesystem::path svm;          // antipodal_segments' SVM (default: the shipped one)
};

int RunTrain(const TrainCommand& c) {
  // A perception suite, or a scenario itself (its models then go beside it, models/<stem>_gmm.json).
  const PerceptionSuite suite =
      IsPerceptionSuiteFile(c.suite) ? LoadPerceptionSuite(c.suite) : PerceptionSuiteForScenario(c.suite);
  TrainOptions o;
  o.frames_per_object = c.frames > 0 ? c.frames : suite.train_frames;
  o.gmm_out = c.out;
  o.histogram_out = c.histogram_out;
  // --out alone: the histogram templates beside it, as the suite's are beside its model.
  if (!c.out.empty() && c.histogram_out.empty()) {
    o.histogram_out = c.out;
    o.histogram_out.replace_filename(c.out.stem().string() + "_histogram.json");
  }
  o.progress = true;
  const nlohmann::json report = TrainPerceptionModels(suite, o);
  std::printf("%s\n", report.dump(2).c_str());
  return 0;
}

int RunEval(const EvalCommand& c) {
  PerceptionSuite suite = LoadPerceptionSuite(c.suite);
  if (!c.model.empty()) suite.gmm_model = c.model;
  EvalOptions o;
  o.detector = c.detector;
  o.out_dir = c.out;
  o.images = c.images;
  o.model_dirs = c.models;
  o.progress = true;
  o.use_gmm = c.gmm == "on" ? std::vector<bool>{true}
              : c.gmm == "off" ? std::vector<bool>{false}
                               : std::vector<bool>{true, false};
  if (!c.planners.empty())
    o.planners = MakeEvalPlanners(c.planners, suite, c.detector, c.svm.empty() ? ShippedSvmModel() : c.svm);
  const auto summaries = EvaluatePerception(suite, o);
  std::printf("%s", ReadInputFile(c.out / "perception.md", "perception report").c_str());
  std::printf("wrote %s and %s\n", (c.out / "perception.json").string().c_str(),
              (c.out / "perception.md").string().c_str());
  return summaries.empty() ? 1 : 0;
}

}  // namespace

CommandRunner AddPerceptionCommands(CLI::App& app) {
  auto train = std::make_shared<TrainCommand>();
  CLI::App* t = app.add_subcommand(
      "train-gmm", "render a perception suite's training frames and fit the GMM and histogram models");
  t->add_option("suite", train->suite,
                "perception suite YAML (e.g. scenarios/perception_suite.yaml), or a scenario: its models then go to "
                "models/<name>_gmm.json beside it, where planner gmm_handles finds them")
      ->required();
  t->add_option("--frames", train->frames, "frames per object (default: the suite's train_frames, 150)")
      ->check(CLI::Range(1, 100000));
  t->add_option("--out", train->out,
                "GMM model file (default: the suite's gmm_model); the histogram templates go beside it");
  t->add_option("--histogram-out", train->histogram_out, "histogram model file (default: the suite's)");

  auto eval = std::make_shared<EvalCommand>();
  CLI::App* e = app.add_subcommand(
      "eval-perception", "run gmm_handles on a perception suite's frames and score shapes and handles");
  e->add_option("suite", eval->suite, "perception suite YAML")->required();
  e->add_option("--out", eval->out, "output folder (default: out/perception)");
  e->add_option("--detector", eval->detector, "truth_box | histogram")
      ->check(CLI::IsMember({"truth_box", "histogram"}));
  e->add_option("--gmm", eval->gmm, "GMM stage: on | off | both (default both)")
      ->check(CLI::IsMember({"on", "off", "both"}));
  e->add_option("--model", eval->model, "GMM model file (default: the suite's gmm_model)");
  e->add_option("--models", eval->models,
                "folders of trained models (*_gmm.json) instead of the suite's model file, searched in order")
      ->excludes("--model");
  e->add_option("--images", eval->images, "frames to draw segments, GMM mask and handles for")
      ->check(CLI::Range(0, 10000));
  e->add_option("--planner", eval->planners,
                "planner(s) to run instead of gmm_handles per --gmm: gmm_handles, gmm_handles_nogmm, "
                "quadric_handles, antipodal_segments, each also as NAME+refine, or exec:COMMAND (repeatable)");
  e->add_option("--svm", eval->svm, "antipodal_segments' SVM model (default: models/perception/antipodal_svm.yaml)");

  return [t, e, train, eval]() -> int {
    if (t->parsed()) return RunTrain(*train);
    if (e->parsed()) return RunEval(*eval);
    return -1;
  };
}

}  // namespace pb
