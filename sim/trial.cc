#include "sim/trial.h"

#include <algorithm>
#include <filesystem>
#include <mutex>

#include "pipeline/check.h"
#include "pipeline/random.h"
#include "sim/cell_geometry.h"
#include "pipeline/perception/gmm_handles_planner.h"
#include "pipeline/perception/seed_planners.h"
#include "sim/oracle_planner.h"

namespace pb {
namespace {

nlohmann::json PoseJson(const Eigen::Isometry3d& X) {
  const Eigen::Quaterniond q(X.linear());
  return {{"position", {X.translation().x(), X.translation().y(), X.translation().z()}},
          {"quaternion", {q.w(), q.x(), q.y(), q.z()}}};
}

}  // namespace

nlohmann::json TrialResult::ToJson() const {
  nlohmann::json j;
  j["scenario"] = scenario;
  j["trial"] = trial;
  j["pick"] = pick;
  j["seed"] = seed;
  j["planner"] = planner;
  j["target"] = target;
  j["target_shape"] = target_shape;
  j["detected_shape"] = detected_shape;
  j["objects_presented"] = objects_presented;
  j["objects_in_bin"] = objects_in_bin;
  j["round_end"] = round_end.empty() ? nlohmann::json(nullptr) : nlohmann::json(round_end);
  j["outcome"] = outcome;
  j["stage"] = stage;
  j["message"] = message;
  j["lift_height_m"] = lift_height;
  j["final_rise_m"] = final_rise;
  j["target_out_of_bin"] = target_out_of_bin;
  j["held_at_end"] = held_at_end;
  nlohmann::json d = nlohmann::json::object();
  for (const auto& [name, m] : displacement) d[name] = m;
  j["nontarget_displacement_m"] = d;
  if (handle) {
    nlohmann::json h = PoseJson(handle->X_BT);
    h["frame"] = "tool T in the robot base: z approach, y closing";
    h["approach"] = {handle->approach().x(), handle->approach().y(), handle->approach().z()};
    h["closing"] = {handle->closing().x(), handle->closing().y(), handle->closing().z()};
    h["width_m"] = handle->width;
    h["score"] = handle->score;
    h["shape"] = ToString(handle->shape);
    h["planner"] = handle->planner;
    j["handle"] = h;
  } else {
    j["handle"] = nullptr;
  }
  j["handles_planned"] = handles;
  j["handle_index"] = handle_index;
  j["rejections"] = rejections;
  j["timings"] = {{"settle_wall_s", settle_wall_s},       {"capture_wall_s", capture_wall_s},
                  {"perception_wall_s", perception_wall_s}, {"planning_wall_s", planning_wall_s},
                  {"execution_sim_s", execution_sim_s},   {"execution_wall_s", execution_wall_s},
                  {"total_wall_s", total_wall_s},         {"sim_time_s", sim_time_s}};
  nlohmann::json stages = nlohmann::json::object();
  for (const auto& [name, sec] : stage_seconds) stages[name] = sec;
  j["timings"]["stages"] = stages;
  return j;
}

TrialConfig TrialConfigFor(const Scenario& scenario) {
  TrialConfig c;
  c.pick = scenario.pick;
  c.score = scenario.scoring;
  return c;
}

PickCell MakePickCell(const SimScene& scene) {
  PickCell cell;
  cell.geometry = CellGeometryFromScene(scene);
  cell.robot = RobotCollisionModel::Ur10Rg2(scene.X_FC());
  cell.X_BN = scene.X_WB().inverse() * scene.bin().X_WN;
  cell.bin_interior = scene.bin().interior;
  cell.observe_q = scene.observe_q();
  return cell;
}

std::string ScoreOutcome(const PickCycleResult& cycle, const SimWorld& world,
                         const ScoreConfig& cfg, TrialResult& out) {
  const SimState& s = world.state();
  const SimScene& scene = s.scene();
  const int target = world.target_index();
  const int n = static_cast<int>(scene.objects().size());
  const double z0 = world.settled[target].translation().z();
  out.final_rise = s.ObjectPose(target).translation().z() - z0;
  out.lift_height = world.target_max_rise;
  out.held_at_end = world.HeldBetweenPads(target);
  out.target_out_of_bin = !scene.bin().Contains(s.ObjectPose(target).translation(), 0.0);
  out.displacement.clear();
  // How far the scene was pushed before the fingers closed (or by the end, when they never did).
  double pushed = 0;
  std::string pushed_name;
  for (int i = 0; i < n; ++i) {
    if (i == target) continue;
    const Eigen::Vector3d now = s.ObjectPose(i).translation();
    const double d = (now - world.settled[i].translation()).norm();
    out.displacement.emplace_back(scene.objects()[i].name, d);
    const double before =
        world.at_close ? ((*world.at_close)[i].translation() - world.settled[i].translation()).norm() : d;
    if (before > pushed) pushed = before, pushed_name = scene.objects()[i].name;
  }
  // Failures decided before anything touched the objects.
  for (const char* early : {"no_detection", "no_grasp", "unreachable"})
    if (cycle.failure == early) return early;
  if (cycle.failure == "fault") return "sim_unstable";
  if (cycle.failure == "collision" || world.collision) return "collision";
  if (pushed > cfg.push_limit) {
    out.message += (out.message.empty() ? "" : "; ") + pushed_name + " was pushed " +
                   std::to_string(pushed) + " m before the fingers closed";
    return "collision";
  }
  if (cycle.failure == "timeout") return "timeout";
  const bool success = out.final_rise >= cfg.min_lift && out.target_out_of_bin && out.held_at_end;
  if (success && cycle.failure.empty()) return "success";
  // Something else between the pads and lifted?
  for (int i = 0; i < n; ++i) {
    if (i == target || !world.HeldBetweenPads(i)) continue;
    if (s.ObjectPose(i).translation().z() - world.settled[i].translation().z() >= cfg.min_lift ||
        cycle.failure == "missed")
      return "wrong_object";
  }
  // Held and rising at some point, but not at the end: it slipped.
  if (world.target_max_rise >= 0.01 || cycle.grip_after_close) return "slipped";
  return "missed";
}

std::vector<std::string> BuiltInPlannerNames() {
  return {"gmm_handles", "gmm_handles_nogmm", "oracle", "quadric_handles", "antipodal_segments"};
}

std::filesystem::path PerceptionModelsDir() {
  return std::filesystem::path(PICKBENCH_MODELS_DIR) / "perception";
}

std::shared_ptr<const GmmModelSet> ShippedGmmModels() {
  static std::mutex mutex;
  static std::shared_ptr<const GmmModelSet> models;
  std::lock_guard<std::mutex> lock(mutex);
  if (models) return models;
  auto merged = std::make_shared<GmmModelSet>();
  std::vector<std::filesystem::path> files;
  if (std::filesystem::is_directory(PerceptionModelsDir()))
    for (const auto& e : std::filesystem::directory_iterator(PerceptionModelsDir()))
      if (e.path().filename().string().ends_with("_gmm.json")) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (files.empty())
    throw InputError(PerceptionModelsDir().string() +
                     ": no *_gmm.json model file (train one with pickbench train-gmm)");
  for (const auto& f : files) {
    GmmModelSet set = GmmModelSet::Load(f);
    merged->features = set.features;
    for (auto& [name, m] : set.objects)
      if (!merged->objects.count(name)) merged->objects.emplace(name, std::move(m));
  }
  models = merged;
  return models;
}

bool IsBuiltInPlanner(const std::string& name) {
  const auto names = BuiltInPlannerNames();
  return std::find(names.begin(), names.end(), name) != names.end() || IsSeedPlanner(name);
}

namespace {

InputError UnknownPlanner(const std::string& name) {
  std::string list;
  for (const auto& n : BuiltInPlannerNames()) list += (list.empty() ? "" : ", ") + n;
  return InputError("unknown planner '" + name + "' (available: " + list + ")");
}

}  // namespace

namespace {

// models/perception/antipodal_svm.yaml (pickbench train-antipodal), loaded once.
std::shared_ptr<const SegmentClassifier> ShippedSegmentClassifier() {
  static std::mutex mutex;
  static std::shared_ptr<const SegmentClassifier> svm;
  std::lock_guard<std::mutex> lock(mutex);
  if (!svm)
    svm = std::make_shared<const SegmentClassifier>(SegmentClassifier::Load(PerceptionModelsDir() / "antipodal_svm.yaml"));
  return svm;
}

}  // namespace

std::unique_ptr<GraspPlanner> MakeBuiltInPlanner(const std::string& name, const SimState& state) {
  if (name == "oracle") return std::make_unique<OraclePlanner>(state);
  if (name == "gmm_handles" || name == "gmm_handles_nogmm") {
    // The degraded truth box stands in for the paper's weakly trained detector; everything
    // after it sees only the frame.
    GmmHandlesConfig cfg;
    cfg.detector = "truth_box";
    const auto& objects = state.scene().objects();
    for (std::size_t k = 0; k < objects.size(); ++k)
      cfg.detector_options.instance_ids[objects[k].name] = static_cast<int>(k) + 1;
    cfg.use_gmm = name == "gmm_handles";
    cfg.gmm_model = PerceptionModelsDir();
    return std::make_unique<GmmHandlesPlanner>(cfg, cfg.use_gmm ? ShippedGmmModels() : nullptr);
  }
  if (IsSeedPlanner(name)) {
    // quadric_handles, antipodal_segments and NAME+refine, with the same degraded truth box.
    SeedPlannerContext ctx;
    ctx.detector = "truth_box";
    const auto& objects = state.scene().objects();
    for (std::size_t k = 0; k < objects.size(); ++k)
      ctx.detector_options.instance_ids[objects[k].name] = static_cast<int>(k) + 1;
    std::string base = name;
    while (base.ends_with("+refine")) base.resize(base.size() - 7);
    if (base == "gmm_handles") ctx.gmm_models = ShippedGmmModels();
    ctx.gmm_model = PerceptionModelsDir();
    if (base == "antipodal_segments") ctx.svm = ShippedSegmentClassifier();
    return MakeSeedPlanner(name, ctx);
  }
  throw UnknownPlanner(name);
}

namespace {

void CheckPlanner(const TrialConfig& cfg) {
  if (!cfg.make_planner && !IsBuiltInPlanner(cfg.planner)) throw UnknownPlanner(cfg.planner);
}

// One pick from the current, settled state: `out` arrives with the trial's identity and the
// settle time filled in; `wall0` is when the pick's own clock started.
TrialResult PickOnce(SimState& state, int target, std::uint64_t seed, const TrialConfig& cfg,
                     Renderer& renderer, TrialResult out, double wall0) {
  const SimScene& scene = state.scene();
  const Scenario& sc = scene.scenario();
  const DepthNoiseProfile noise = ParseDepthNoiseProfile(cfg.noise ? *cfg.noise : sc.camera.noise);
  out.target = scene.objects()[target].name;
  out.target_shape = ToString(scene.objects()[target].shape);

  SimWorld world(state, target);
  SimArm arm(world);
  SimGripper gripper(world);
  SimCamera camera(world, renderer, scene.wrist_camera_id(), noise, seed);
  std::unique_ptr<GraspPlanner> planner =
      cfg.make_planner ? cfg.make_planner(state) : MakeBuiltInPlanner(cfg.planner, state);
  out.planner = planner->name();
  const PickCell cell = MakePickCell(scene);
  std::mt19937_64 rng = DeriveRng(seed, RngStream::kPlanner);

  const double exec_wall0 = WallSeconds();
  const double sim0 = state.time();
  PickCycleResult cycle;
  try {
    cycle = RunPickCycle(arm, gripper, camera, *planner, out.target, cell, cfg.pick, rng);
  } catch (const SimUnstableError& e) {
    out.outcome = "sim_unstable";
    out.message = e.what();
    out.stage = cycle.stage;
    out.total_wall_s = WallSeconds() - wall0;
    out.sim_time_s = state.time();
    return out;
  }
  out.execution_wall_s = WallSeconds() - exec_wall0 - cycle.capture_wall_s - cycle.perception_wall_s -
                         cycle.selection_wall_s;
  out.execution_sim_s = state.time() - sim0;
  out.stage = cycle.stage;
  out.message = cycle.message;
  out.handle = cycle.chosen;
  out.handles = static_cast<int>(cycle.plan.handles.size());
  out.handle_index = cycle.chosen_index;
  out.rejections = cycle.rejections;
  out.detected_shape = ToString(cycle.plan.detected_shape);
  out.stage_seconds = cycle.plan.stage_seconds;
  out.capture_wall_s = cycle.capture_wall_s;
  out.perception_wall_s = cycle.perception_wall_s;
  out.planning_wall_s = cycle.selection_wall_s;
  out.frame = cycle.frame;
  out.outcome = ScoreOutcome(cycle, world, cfg.score, out);
  out.sim_time_s = state.time();
  out.total_wall_s = WallSeconds() - wall0;
  return out;
}

TrialResult Identity(const Scenario& sc, const TrialConfig& cfg, std::uint64_t seed, int trial) {
  TrialResult out;
  out.scenario = sc.name;
  out.trial = trial;
  out.seed = seed;
  out.planner = cfg.planner;
  out.objects_presented = static_cast<int>(sc.objects.size());
  out.objects_in_bin = out.objects_presented;
  return out;
}

// Removes object i from the scene: at rest on the floor far behind the robot, where neither
// the arm nor the wrist camera reaches, each at its own place.
void ParkObject(SimState& state, int i) {
  const SceneObject& o = state.scene().objects()[i];
  double lowest = 0;
  for (const auto& p : o.hull_points) lowest = std::min(lowest, p.z());
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(-3.0, -3.0 + 0.4 * i, -lowest + 0.001);
  state.SetObjectPose(i, state.scene().X_WB() * X);
  mj_forward(state.model(), state.data());
}

// Between two picks of a round: the robot back at its observe pose with the gripper open,
// then the objects left in the bin settle (until at rest, at most placement.settle_time; a
// scene that does not rest in time is picked from as it is).
void SettleBetweenPicks(SimState& state, const std::vector<bool>& in_bin) {
  const Scenario& sc = state.scene().scenario();
  const PlacementConfig& pl = sc.placement;
  state.TeleportArm(state.scene().observe_q());
  state.gripper().Command(kRg2MaxOpening, kRg2MinForce);
  const double t0 = state.time();
  double rest_since = -1;
  while (state.time() - t0 < pl.settle_time) {
    state.Step(1);
    bool rest = true;
    for (std::size_t i = 0; i < in_bin.size() && rest; ++i)
      rest = !in_bin[i] || (state.ObjectSpeed(static_cast<int>(i)) < pl.rest_speed &&
                            state.ObjectAngularSpeed(static_cast<int>(i)) < pl.rest_angular);
    if (!rest) rest_since = -1;
    else if (rest_since < 0) rest_since = state.time();
    if (rest_since >= 0 && state.time() - rest_since >= pl.rest_duration - 1e-9) break;
  }
}

}  // namespace

TrialResult RunTrial(const std::shared_ptr<const SimScene>& scene, std::uint64_t seed,
                     const TrialConfig& cfg, Renderer& renderer, int trial_index) {
  const double wall0 = WallSeconds();
  CheckPlanner(cfg);
  TrialResult out = Identity(scene->scenario(), cfg, seed, trial_index);
  SimState state(scene);
  const SettleReport settle = PlaceAndSettle(state, seed);
  out.settle_wall_s = WallSeconds() - wall0;
  return PickOnce(state, scene->ObjectIndex(settle.target), seed, cfg, renderer, std::move(out), wall0);
}

std::vector<TrialResult> RunDeclutterRound(const std::shared_ptr<const SimScene>& scene,
                                           std::uint64_t seed, const TrialConfig& cfg,
                                           Renderer& renderer, int round_index) {
  double wall0 = WallSeconds();
  CheckPlanner(cfg);
  const Scenario& sc = scene->scenario();
  const int n = static_cast<int>(scene->objects().size());
  const int max_picks = sc.campaign.max_picks > 0 ? sc.campaign.max_picks : 2 * n + 1;
  SimState state(scene);
  const SettleReport settle = PlaceAndSettle(state, seed);
  double settle_wall = WallSeconds() - wall0;
  std::vector<bool> in_bin(n, true);
  std::vector<TrialResult> picks;
  int failures_in_a_row = 0;
  for (int k = 0;; ++k) {
    const int remaining = static_cast<int>(std::count(in_bin.begin(), in_bin.end(), true));
    int target = scene->ObjectIndex(settle.target);
    if (k > 0) {
      std::vector<int> candidates;
      for (int i = 0; i < n; ++i)
        if (in_bin[i]) candidates.push_back(i);
      std::mt19937_64 trng = DeriveRng(seed, RngStream::kTarget, static_cast<std::uint64_t>(k));
      target = candidates[std::uniform_int_distribution<std::size_t>(0, candidates.size() - 1)(trng)];
    }
    // Pick 0 uses the trial's seed itself, so that it is the plain trial of the same seed.
    const std::uint64_t pick_seed =
        k == 0 ? seed : MixSeed(MixSeed(seed) ^ (0xdec1u + static_cast<std::uint64_t>(k)));
    TrialResult r = Identity(sc, cfg, seed, round_index);
    r.pick = k;
    r.objects_in_bin = remaining;
    r.settle_wall_s = settle_wall;
    r = PickOnce(state, target, pick_seed, cfg, renderer, std::move(r), wall0);
    const bool unstable = r.outcome == "sim_unstable";
    if (r.outcome == "success") {
      ParkObject(state, target);
      in_bin[target] = false;
      failures_in_a_row = 0;
    } else {
      ++failures_in_a_row;
    }
    wall0 = WallSeconds();
    if (!unstable) {
      try {
        SettleBetweenPicks(state, in_bin);
        // Objects pushed or dropped out of the bin are gone from the round (not cleared).
        for (int i = 0; i < n; ++i)
          if (in_bin[i] && !scene->bin().Contains(state.ObjectPose(i).translation(), 0.01)) {
            in_bin[i] = false;
            ParkObject(state, i);
          }
      } catch (const SimUnstableError& e) {
        r.round_end = "sim_unstable";
        r.message += (r.message.empty() ? "" : "; ") + std::string("settling after the pick: ") + e.what();
      }
    }
    settle_wall = WallSeconds() - wall0;
    const bool no_grasp =
        r.outcome == "no_detection" || r.outcome == "no_grasp" || r.outcome == "unreachable";
    if (!r.round_end.empty()) {
    } else if (unstable) r.round_end = "sim_unstable";
    else if (std::count(in_bin.begin(), in_bin.end(), true) == 0) r.round_end = "clear";
    else if (no_grasp) r.round_end = "no_grasp";
    else if (failures_in_a_row >= 2) r.round_end = "two_failures";
    else if (k + 1 >= max_picks) r.round_end = "max_picks";
    const bool end = !r.round_end.empty();
    picks.push_back(std::move(r));
    if (end) break;
  }
  return picks;
}

}  // namespace pb
