// pickbench train-antipodal: renders perception suites' training frames and fits the segment
// SVM of planner antipodal_segments (sim/antipodal_training.h).
#include <cstdio>
#include <memory>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/perception/depth_segmentation.h"
#include "sim/antipodal_training.h"
#include "tools/commands.h"
#include "tools/eval_planners.h"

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
  return kExitOk;
}

}  // namespace

CommandRunner AddTrainAntipodalCommand(CLI::App& app) {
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
    if (!t->parsed()) return -1;
    return RunTrainAntipodal(*train);
  };
}

}  // namespace pb
