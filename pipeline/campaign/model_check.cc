#include "pipeline/campaign/model_check.h"

#include <set>

#include "pipeline/campaign/object_library.h"
#include "pipeline/perception/planner_registry.h"

namespace pb {

std::filesystem::path ScenarioModelsDir(const std::filesystem::path& scenario_file) {
  return (scenario_file.parent_path() / "models").lexically_normal();
}

std::vector<std::filesystem::path> ModelDirsFor(const Scenario& sc, const std::vector<std::filesystem::path>& trained,
                                                const std::vector<std::filesystem::path>& user) {
  std::vector<std::filesystem::path> dirs = trained;
  dirs.insert(dirs.end(), user.begin(), user.end());
  if (!sc.file.empty()) dirs.push_back(ScenarioModelsDir(sc.file));
  dirs.push_back(ShippedModelsDir());
  // The same folder twice (a scenario in models/.., --models pointing at the shipped) once.
  std::vector<std::filesystem::path> out;
  std::set<std::string> seen;
  for (const auto& d : dirs)
    if (seen.insert(d.lexically_normal().string()).second) out.push_back(d);
  return out;
}

bool PlannerNeedsGmmModels(const std::string& planner) { return planner == "gmm_handles"; }

std::vector<MissingModel> FindMissingModels(const std::vector<Scenario>& scenarios,
                                            const std::vector<std::filesystem::path>& trained,
                                            const std::vector<std::filesystem::path>& user) {
  std::vector<MissingModel> out;
  for (const Scenario& sc : scenarios) {
    const auto files = GmmModelFiles(ModelDirsFor(sc, trained, user));
    for (const ObjectConfig& o : CandidateObjects(sc)) {
      if (!sc.target.random() && o.name != sc.target.name && !sc.campaign.declutter) continue;
      const GmmModelChoice c = ChooseGmmModel(files, o.name, o.appearance);
      if (c.model) continue;
      MissingModel m{sc.name, o, "", sc.file};
      if (c.mismatched.empty()) {
        m.reason = "no model of that name";
      } else if (c.unrecorded) {
        m.reason = "the model of that name in " + c.mismatched.front().lexically_normal().string() +
                   " does not record the object it was trained on (written before pickbench recorded it), so it "
                   "cannot be told to be this one";
      } else {
        m.reason = "the model of that name in " + c.mismatched.front().lexically_normal().string() +
                   " was trained on another object (its shape, size, colour, texture or mesh differ)";
      }
      out.push_back(std::move(m));
    }
  }
  return out;
}

std::string DescribeMissingModels(const std::vector<MissingModel>& missing, const std::string& planner) {
  std::string s = "planner '" + planner + "' has no model trained on " + std::to_string(missing.size()) +
                  " object(s) that can be a target:";
  std::set<std::string> files;
  for (const auto& m : missing) {
    s += "\n  " + m.scenario + ": " + m.object.name + " (" + ToString(m.object.shape) + "): " + m.reason;
    files.insert(m.scenario_file.string());
  }
  s += "\ntrain them once with";
  for (const auto& f : files) s += "\n  pickbench train-gmm " + f + "   (writes " + ScenarioModelsDir(f).string() + "/)";
  s += "\nor let the run train them first with --train-missing (into <out>/models)";
  return s;
}

}  // namespace pb
