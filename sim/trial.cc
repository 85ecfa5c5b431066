#include "sim/trial.h"


#include "pipeline/check.h"
#include "pipeline/random.h"
#include "sim/cell_geometry.h"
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
  j["seed"] = seed;
  j["planner"] = planner;
  j["target"] = target;
  j["target_shape"] = target_shape;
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

TrialResult RunTrial(const std::shared_ptr<const SimScene>& scene, std::uint64_t seed,
                     const TrialConfig& cfg, Renderer& renderer, int trial_index) {
  const double wall0 = WallSeconds();
  TrialResult out;
  const Scenario& sc = scene->scenario();
  out.scenario = sc.name;
  out.trial = trial_index;
  out.seed = seed;
  out.planner = cfg.planner;
  if (!cfg.make_planner && cfg.planner != "oracle")
    throw InputError("unknown planner '" + cfg.planner + "' (available: oracle)");
  const DepthNoiseProfile noise = ParseDepthNoiseProfile(cfg.noise ? *cfg.noise : sc.camera.noise);

  SimState state(scene);
  const SettleReport settle = PlaceAndSettle(state, seed);
  out.settle_wall_s = WallSeconds() - wall0;
  out.target = settle.target;
  const int target = scene->ObjectIndex(settle.target);
  out.target_shape = ToString(scene->objects()[target].shape);

  SimWorld world(state, target);
  SimArm arm(world);
  SimGripper gripper(world);
  SimCamera camera(world, renderer, scene->wrist_camera_id(), noise, seed);
  std::unique_ptr<GraspPlanner> planner =
      cfg.make_planner ? cfg.make_planner(state) : std::make_unique<OraclePlanner>(state);
  out.planner = planner->name();
  const PickCell cell = MakePickCell(*scene);
  std::mt19937_64 rng = DeriveRng(seed, RngStream::kPlanner);

  const double exec_wall0 = WallSeconds();
  const double sim0 = state.time();
  PickCycleResult cycle;
  try {
    cycle = RunPickCycle(arm, gripper, camera, *planner, settle.target, cell, cfg.pick, rng);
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
  out.capture_wall_s = cycle.capture_wall_s;
  out.perception_wall_s = cycle.perception_wall_s;
  out.planning_wall_s = cycle.selection_wall_s;
  out.frame = cycle.frame;
  out.outcome = ScoreOutcome(cycle, world, cfg.score, out);
  out.sim_time_s = state.time();
  out.total_wall_s = WallSeconds() - wall0;
  return out;
}

}  // namespace pb
