#include "tools/eval_planners.h"

#include <memory>

#include "pipeline/core/check.h"
#include "pipeline/perception/exec_planner.h"
#include "pipeline/perception/planner_registry.h"
#include "pipeline/perception/seed_planners.h"

namespace pb {

std::filesystem::path ShippedSvmModel() { return ShippedModelsDir() / kSegmentSvmFile; }

std::vector<EvalPlanner> MakeEvalPlanners(const std::vector<std::string>& names, const PerceptionSuite& suite,
                                          const std::string& detector, const std::filesystem::path& svm_model) {
  auto base_of = [](std::string n) {
    while (n.size() > 7 && n.ends_with("+refine")) n.resize(n.size() - 7);
    return n;
  };
  std::shared_ptr<const GmmModelSet> gmm;
  std::shared_ptr<const SegmentClassifier> svm;
  for (const auto& n : names) {
    if (n.starts_with(kExecPlannerPrefix)) {
      CheckPlannerName(n, false);
      continue;
    }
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
                     if (n.starts_with(kExecPlannerPrefix)) {
                       ExecPlannerConfig cfg;
                       cfg.command = n.substr(std::string(kExecPlannerPrefix).size());
                       return std::unique_ptr<GraspPlanner>(std::make_unique<ExecPlanner>(cfg));
                     }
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

}  // namespace pb
