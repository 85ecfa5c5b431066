// --train-missing: the models a campaign lacks, trained with the simulator before its first trial.
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>

#include "pipeline/core/check.h"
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
      // In a child process: rendering starts OSMesa's threads, and a campaign forks its workers
      // after this; a fork of a process with those threads deadlocks in the child's first render.
      std::fflush(nullptr);
      const pid_t pid = fork();
      if (pid < 0) throw IoError(std::string("train-missing: fork failed: ") + std::strerror(errno));
      if (pid == 0) {
        int code = 0;
        try {
          TrainPerceptionModels(suite, o);
        } catch (const std::exception& e) {
          std::fprintf(stderr, "train-missing: %s\n", e.what());
          code = dynamic_cast<const InputError*>(&e) ? kExitBadInput : kExitFailure;
        }
        std::fflush(nullptr);
        _exit(code);
      }
      int status = 0;
      while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
        throw IoError("train-missing: training the models of " + file.string() + " into " + suite.gmm_model.string() +
                      " failed (see above)");
    }
  };
}

}  // namespace pb
