// --train-missing: the models a campaign lacks, trained with the simulator before its first trial.
#include <cstdio>
#include <map>
#include <set>

#include "pipeline/core/file_io.h"
#include "sim/perception_eval.h"
#include "tools/commands.h"

namespace pb {

std::function<void(const std::vector<MissingModel>&, const std::filesystem::path&)> MakeModelTrainer(int frames) {
  return [frames](const std::vector<MissingModel>& missing, const std::filesystem::path& dir) {
    std::map<std::filesystem::path, std::set<std::string>> by_file;
    for (const auto& m : missing) by_file[m.scenario_file].insert(m.object.name);
    CreateDirectories(dir);
    for (const auto& [file, names] : by_file) {
      const PerceptionSuite suite = PerceptionSuiteForScenario(file, dir / (file.stem().string() + "_gmm.json"));
      std::string list;
      for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
      std::fprintf(stderr, "train-missing: %s: training %s (%d frames each) into %s\n", file.string().c_str(),
                   list.c_str(), frames, suite.gmm_model.string().c_str());
      TrainOptions o;
      o.frames_per_object = frames;
      o.only = names;
      o.progress = true;
      TrainPerceptionModels(suite, o);
    }
  };
}

}  // namespace pb
