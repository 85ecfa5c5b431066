#include "pipeline/perception/planner_registry.h"

#include <algorithm>
#include <map>
#include <mutex>
#include <string_view>

#include "pipeline/core/check.h"
#include "pipeline/perception/detector_factory.h"
#include "pipeline/perception/exec_planner.h"
#include "pipeline/perception/gmm_handles_planner.h"
#include "pipeline/perception/oracle_planner.h"
#include "pipeline/perception/refine_stage.h"
#include "pipeline/perception/seed_planners.h"

namespace pb {

namespace {

std::string List(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

std::vector<std::filesystem::path> DirsOrShipped(const std::vector<std::filesystem::path>& dirs) {
  return dirs.empty() ? std::vector<std::filesystem::path>{ShippedModelsDir()} : dirs;
}

std::string Key(const std::vector<std::filesystem::path>& dirs) {
  std::string k;
  for (const auto& d : dirs) k += d.lexically_normal().string() + "\n";
  return k;
}

// Files of `dirs` whose names end with `suffix`: each folder's in name order, folders in order.
std::vector<std::filesystem::path> ModelFiles(const std::vector<std::filesystem::path>& dirs,
                                              const std::string& suffix) {
  std::vector<std::filesystem::path> out;
  for (const auto& dir : dirs) {
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) continue;
    std::vector<std::filesystem::path> here;
    for (const auto& e : std::filesystem::directory_iterator(dir, ec))
      if (e.path().filename().string().ends_with(suffix)) here.push_back(e.path());
    std::sort(here.begin(), here.end());
    out.insert(out.end(), here.begin(), here.end());
  }
  return out;
}

// The detector a detector-based planner uses in this context.
DetectorOptions DetectorFor(const PlannerContext& ctx, std::string* name) {
  std::string det = ctx.detector.empty() ? "auto" : ctx.detector;
  if (det == "auto") det = ctx.truth ? "truth_box" : "histogram";
  CheckDetectorName(det, ctx.truth != nullptr);
  DetectorOptions o;
  if (det == "truth_box")
    for (const TrueObject& t : ctx.truth->Objects()) o.instance_ids[t.name] = t.instance_id;
  if (det == "histogram") o.histogram_models = LoadHistogramModels(ctx.model_dirs);
  if (det == "box_file") o.box_file = ctx.box_file;
  *name = det;
  return o;
}

constexpr std::string_view kRefine = "+refine";

// `name` without its trailing "+refine"s, and how many there were.
std::string BaseName(const std::string& name, int* refines = nullptr) {
  std::string base = name;
  int n = 0;
  while (base.size() > kRefine.size() && base.ends_with(kRefine)) {
    base.resize(base.size() - kRefine.size());
    ++n;
  }
  if (refines) *refines = n;
  return base;
}

// What the seed planners (pipeline/perception/seed_planners.h) need, from the planner context:
// the detector, and only the models the planner `base` uses (loaded once per process).
SeedPlannerContext SeedContextFor(const std::string& base, const PlannerContext& ctx) {
  SeedPlannerContext s;
  s.detector_options = DetectorFor(ctx, &s.detector);
  s.gmm_model = DirsOrShipped(ctx.model_dirs).front();
  if (base == "gmm_handles") s.gmm_models = LoadGmmModels(ctx.model_dirs, ctx.appearances);
  if (base == "antipodal_segments") {
    s.svm = LoadSegmentSvm(ctx.model_dirs);
    s.svm_model = s.gmm_model / kSegmentSvmFile;
  }
  return s;
}

}  // namespace

const std::vector<PlannerInfo>& RegisteredPlanners() {
  static const std::vector<PlannerInfo> planners = {
      {"gmm_handles",
       "Kundu et al. 2021: detector box, region growing, colour + curvature GMM, primitive shape rules, "
       "two-finger handles (the detector: --detector, auto = truth_box with truth, histogram without)",
       false},
      {"gmm_handles_nogmm", "gmm_handles without the GMM stage (the paper's ablation)", false},
      {"oracle", "grasps from the true pose, shape and size of the target", true},
      {"quadric_handles",
       "ten Pas & Platt 2014 (the main paper's Table IV baseline): Taubin quadrics, cylindrical shells "
       "where the RG2 fits, clearance and occlusion tests, inside the detector box (--detector)",
       false},
      {"antipodal_segments",
       "Rao et al. 2010: SOR hole filling, graph segmentation on colour and depth, RBF SVM on segment "
       "features (models/perception/antipodal_svm.yaml, pickbench train-antipodal), antipodal pairs "
       "ranked by distance to the segment centroid (--detector)",
       false},
  };
  return planners;
}

std::vector<std::string> PlannerNames() {
  std::vector<std::string> names;
  for (const auto& p : RegisteredPlanners()) names.push_back(p.name);
  return names;
}

void CheckPlannerName(const std::string& name, bool backend_has_truth) {
  if (name.starts_with(kExecPlannerPrefix)) {
    if (name.size() == std::string_view(kExecPlannerPrefix).size())
      throw InputError("planner 'exec:': no command after 'exec:' (e.g. exec:\"python3 my_planner.py\")");
    return;
  }
  int refines = 0;
  const std::string base = BaseName(name, &refines);
  if (refines > 0) {
    // NAME+refine: the shape-matching stage over a perception planner's handles.
    if (!IsSeedPlanner(base)) {
      CheckPlannerName(base, backend_has_truth);  // unknown names fail here, listing the known
      throw InputError("planner '" + name + "': +refine refines a perception planner's handles (" +
                       List(SeedPlannerNames()) + "), not '" + base + "'");
    }
    return;
  }
  for (const auto& p : RegisteredPlanners()) {
    if (p.name != name) continue;
    if (p.needs_truth && !backend_has_truth)
      throw InputError("planner '" + name + "' needs a backend with ground truth (the simulator, --backend sim)");
    return;
  }
  throw InputError("unknown planner '" + name + "' (available: " + List(PlannerNames()) +
                   ", and NAME+refine over a perception planner)");
}

void CheckDetectorName(const std::string& name, bool backend_has_truth) {
  if (name == "auto") return;
  const auto names = DetectorNames();
  if (std::find(names.begin(), names.end(), name) == names.end())
    throw InputError("unknown detector '" + name + "' (available: auto, " + List(names) + ")");
  if (name == "truth_box" && !backend_has_truth)
    throw InputError("detector 'truth_box' reads the simulator's instance mask and needs a backend with "
                     "ground truth (--backend sim); use histogram or box_file");
}

std::unique_ptr<GraspPlanner> MakePlanner(const std::string& name, const PlannerContext& ctx) {
  CheckPlannerName(name, ctx.truth != nullptr);
  if (name.starts_with(kExecPlannerPrefix)) {
    ExecPlannerConfig cfg;
    cfg.command = name.substr(std::string_view(kExecPlannerPrefix).size());
    return std::make_unique<ExecPlanner>(cfg);
  }
  if (name == "oracle") {
    PB_CHECK(ctx.cell, "planner 'oracle' needs the cell in its context");
    return std::make_unique<OraclePlanner>(*ctx.truth, *ctx.cell);
  }
  int refines = 0;
  const std::string base = BaseName(name, &refines);
  if (refines > 0) {
    std::unique_ptr<GraspPlanner> planner = MakePlanner(base, ctx);
    for (int i = 0; i < refines; ++i) planner = std::make_unique<RefinePlanner>(std::move(planner));
    return planner;
  }
  if (IsSeedPlanner(name)) return MakeSeedPlanner(name, SeedContextFor(name, ctx));
  throw InputError("planner '" + name + "' is registered but has no factory");  // unreachable
}

std::filesystem::path ShippedModelsDir() {
  return std::filesystem::path(PICKBENCH_MODELS_DIR) / "perception";
}

std::vector<std::pair<std::filesystem::path, std::shared_ptr<const GmmModelSet>>> GmmModelFiles(
    const std::vector<std::filesystem::path>& dirs_in) {
  static std::mutex mutex;
  static std::map<std::string, std::shared_ptr<const GmmModelSet>> cache;  // by file
  std::vector<std::pair<std::filesystem::path, std::shared_ptr<const GmmModelSet>>> out;
  for (const auto& f : ModelFiles(DirsOrShipped(dirs_in), "_gmm.json")) {
    std::lock_guard<std::mutex> lock(mutex);
    std::error_code ec;
    const std::string key = f.lexically_normal().string() + "|" +
                            std::to_string(std::filesystem::last_write_time(f, ec).time_since_epoch().count());
    auto it = cache.find(key);
    if (it == cache.end()) it = cache.emplace(key, std::make_shared<const GmmModelSet>(GmmModelSet::Load(f))).first;
    out.emplace_back(f, it->second);
  }
  return out;
}

GmmModelChoice ChooseGmmModel(const std::vector<std::pair<std::filesystem::path, std::shared_ptr<const GmmModelSet>>>& files,
                              const std::string& name, const std::string& appearance) {
  GmmModelChoice c;
  for (const auto& [file, set] : files) {
    auto it = set->objects.find(name);
    if (it == set->objects.end()) continue;
    if (appearance.empty() || it->second.appearance == appearance) {
      if (!c.model) c.model = &it->second, c.file = file;
    } else {
      c.mismatched.push_back(file);
      c.unrecorded = c.unrecorded || it->second.appearance.empty();
    }
  }
  return c;
}

std::shared_ptr<const GmmModelSet> LoadGmmModels(const std::vector<std::filesystem::path>& dirs_in,
                                                 const std::map<std::string, std::string>& appearances) {
  static std::mutex mutex;
  static std::map<std::string, std::shared_ptr<const GmmModelSet>> cache;
  const auto dirs = DirsOrShipped(dirs_in);
  std::string key = Key(dirs);
  for (const auto& [n, a] : appearances) key += n + "=" + a + "\n";
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (auto it = cache.find(key); it != cache.end()) return it->second;
  }
  const auto files = GmmModelFiles(dirs);
  if (files.empty())
    throw InputError(dirs.front().string() + ": no *_gmm.json model file (train one with pickbench train-gmm)");
  auto merged = std::make_shared<GmmModelSet>();
  for (const auto& [f, set] : files) {
    merged->features = set->features;
    for (const auto& [name, m] : set->objects) {
      if (merged->objects.count(name)) continue;
      const auto a = appearances.find(name);
      const GmmModelChoice c = ChooseGmmModel(files, name, a == appearances.end() ? "" : a->second);
      if (c.model) merged->objects.emplace(name, *c.model);
    }
  }
  std::lock_guard<std::mutex> lock(mutex);
  return cache[key] = merged;
}

std::shared_ptr<const HistogramDetectorModel> LoadHistogramModels(const std::vector<std::filesystem::path>& dirs_in) {
  static std::mutex mutex;
  static std::map<std::string, std::shared_ptr<const HistogramDetectorModel>> cache;
  const auto dirs = DirsOrShipped(dirs_in);
  std::lock_guard<std::mutex> lock(mutex);
  if (auto it = cache.find(Key(dirs)); it != cache.end()) return it->second;
  const auto files = ModelFiles(dirs, "_histogram.json");
  if (files.empty())
    throw InputError(dirs.front().string() + ": no *_histogram.json detector model (train one with pickbench train-gmm)");
  auto merged = std::make_shared<HistogramDetectorModel>(HistogramDetectorModel::Load(files.front()));
  for (std::size_t i = 1; i < files.size(); ++i) merged->Merge(HistogramDetectorModel::Load(files[i]));
  return cache[Key(dirs)] = merged;
}

std::shared_ptr<const SegmentClassifier> LoadSegmentSvm(const std::vector<std::filesystem::path>& dirs_in) {
  static std::mutex mutex;
  static std::map<std::string, std::shared_ptr<const SegmentClassifier>> cache;
  const auto dirs = DirsOrShipped(dirs_in);
  std::lock_guard<std::mutex> lock(mutex);
  if (auto it = cache.find(Key(dirs)); it != cache.end()) return it->second;
  for (const auto& dir : dirs) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(dir / kSegmentSvmFile, ec))
      return cache[Key(dirs)] = std::make_shared<const SegmentClassifier>(SegmentClassifier::Load(dir / kSegmentSvmFile));
  }
  throw InputError((dirs.front() / kSegmentSvmFile).string() +
                   ": no segment SVM of planner antipodal_segments (train one with pickbench train-antipodal)");
}

}  // namespace pb
