#include "pipeline/perception/seed_planners.h"

#include "pipeline/core/check.h"
#include "pipeline/perception/antipodal_segments_planner.h"
#include "pipeline/perception/gmm_handles_planner.h"
#include "pipeline/perception/quadric_handles_planner.h"
#include "pipeline/perception/refine_stage.h"

namespace pb {

namespace {

constexpr const char* kRefine = "+refine";

}  // namespace

std::vector<std::string> SeedPlannerNames() {
  return {"gmm_handles", "gmm_handles_nogmm", "quadric_handles", "antipodal_segments"};
}

bool IsSeedPlanner(const std::string& name) {
  std::string base = name;
  const std::string suffix = kRefine;
  while (base.size() > suffix.size() && base.ends_with(suffix)) base.resize(base.size() - suffix.size());
  for (const auto& n : SeedPlannerNames())
    if (n == base) return true;
  return false;
}

std::unique_ptr<GraspPlanner> MakeSeedPlanner(const std::string& name, const SeedPlannerContext& ctx) {
  const std::string suffix = kRefine;
  if (name.size() > suffix.size() && name.ends_with(suffix)) {
    auto inner = MakeSeedPlanner(name.substr(0, name.size() - suffix.size()), ctx);
    return std::make_unique<RefinePlanner>(std::move(inner));
  }
  if (name == "gmm_handles" || name == "gmm_handles_nogmm") {
    GmmHandlesConfig cfg;
    cfg.detector = ctx.detector;
    cfg.detector_options = ctx.detector_options;
    cfg.use_gmm = name == "gmm_handles";
    cfg.gmm_model = ctx.gmm_model;
    if (cfg.use_gmm && !ctx.gmm_models) {
      if (ctx.gmm_model.empty())
        throw InputError("planner gmm_handles: no GMM models given (train them with pickbench train-gmm)");
      return std::make_unique<GmmHandlesPlanner>(cfg);
    }
    return std::make_unique<GmmHandlesPlanner>(cfg, cfg.use_gmm ? ctx.gmm_models : nullptr);
  }
  if (name == "quadric_handles") {
    QuadricHandlesConfig cfg;
    cfg.detector = ctx.detector;
    cfg.detector_options = ctx.detector_options;
    return std::make_unique<QuadricHandlesPlanner>(cfg);
  }
  if (name == "antipodal_segments") {
    AntipodalSegmentsConfig cfg;
    cfg.detector = ctx.detector;
    cfg.detector_options = ctx.detector_options;
    cfg.svm_model = ctx.svm_model;
    if (ctx.svm) return std::make_unique<AntipodalSegmentsPlanner>(cfg, ctx.svm);
    return std::make_unique<AntipodalSegmentsPlanner>(cfg);
  }
  std::string list;
  for (const auto& n : SeedPlannerNames()) list += (list.empty() ? "" : ", ") + n;
  throw InputError("unknown perception planner '" + name + "' (known: " + list + ", each also as NAME+refine)");
}

}  // namespace pb
