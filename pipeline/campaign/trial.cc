#include "pipeline/campaign/trial.h"

#include <algorithm>

#include "pipeline/campaign/object_library.h"
#include "pipeline/core/check.h"
#include "pipeline/core/clock.h"
#include "pipeline/core/outcome.h"
#include "pipeline/core/random.h"

namespace pb {

TrialConfig TrialConfigFor(const Scenario& scenario) {
  TrialConfig c;
  c.pick = scenario.cell.pick;
  c.score = scenario.scoring;
  return c;
}

namespace {

std::string ShapeOf(const Scenario& sc, const std::string& name) {
  for (const auto& o : sc.objects)
    if (o.name == name) return ToString(o.shape);
  return "unknown";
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

// A trial whose scene could not be prepared: `unsettled` (or `sim_unstable`), naming why.
TrialResult NotPrepared(TrialResult out, const std::string& outcome, const std::string& message, double wall0) {
  out.outcome = outcome;
  out.stage = "settle";
  out.message = message;
  out.settle_wall_s = out.total_wall_s = WallSeconds() - wall0;
  return out;
}

// One pick from the scene as it is: `out` arrives with the trial's identity and the settle
// time filled in; `wall0` is when the pick's own clock started.
TrialResult PickOnce(BackendInstance& backend, SceneSession& scene, const Scenario& sc,
                     const std::string& target, std::uint64_t seed, const TrialConfig& cfg,
                     TrialResult out, double wall0) {
  out.target = target;
  out.target_shape = ShapeOf(sc, target);
  std::unique_ptr<PickSession> pick = scene.BeginPick(target, seed);
  if (cfg.record) pick->EnableRecording();
  PlannerContext ctx;
  ctx.gripper = backend.cell().gripper;
  ctx.cell = &backend.cell();
  ctx.truth = pick->truth();
  ctx.detector = cfg.detector;
  ctx.box_file = cfg.box_file;
  ctx.model_dirs = cfg.model_dirs;
  for (const auto& o : sc.objects) ctx.appearances[o.name] = o.appearance;
  std::unique_ptr<GraspPlanner> planner = cfg.make_planner ? cfg.make_planner(ctx) : MakePlanner(cfg.planner, ctx);
  PB_CHECK(planner, "the planner factory returned no planner");
  std::mt19937_64 rng = DeriveRng(seed, RngStream::kPlanner);

  Arm& arm = pick->arm();
  const double exec_wall0 = WallSeconds();
  const double clock0 = arm.Now();
  PickCycleResult cycle;
  try {
    cycle = RunPickCycle(arm, pick->gripper(), pick->camera(), *planner, target, backend.cell(), cfg.pick, rng);
  } catch (const SimUnstableError& e) {
    out.outcome = "sim_unstable";
    out.message = e.what();
    out.stage = cycle.stage;
    out.total_wall_s = WallSeconds() - wall0;
    out.sim_time_s = arm.Now();
    return out;
  }
  out.execution_wall_s = WallSeconds() - exec_wall0 - cycle.capture_wall_s - cycle.perception_wall_s -
                         cycle.selection_wall_s;
  out.execution_sim_s = arm.Now() - clock0;
  out.stage = cycle.stage;
  out.message = cycle.message;
  out.stop_cause = ToString(cycle.stop_cause);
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
  pick->Score(cycle, cfg.score, out);
  PB_CHECK(IsOutcome(out.outcome), "the scorer returned the unknown outcome '" << out.outcome << "'");
  out.sim_time_s = arm.Now();
  out.total_wall_s = WallSeconds() - wall0;
  return out;
}

}  // namespace

TrialResult RunTrial(BackendInstance& backend, const Scenario& scenario, std::uint64_t seed, const TrialConfig& cfg,
                     int trial_index) {
  const double wall0 = WallSeconds();
  // The objects of this seed's scene (library draws differ from scene to scene).
  const Scenario sc = ScenarioForSeed(scenario, seed);
  TrialResult out = Identity(sc, cfg, seed, trial_index);
  std::unique_ptr<SceneSession> scene;
  try {
    scene = backend.StartScene(seed);
  } catch (const SceneNotSettledError& e) {
    return NotPrepared(std::move(out), "unsettled", e.what(), wall0);
  } catch (const TargetHiddenError& e) {
    return NotPrepared(std::move(out), "target_hidden", e.what(), wall0);
  } catch (const SimUnstableError& e) {
    return NotPrepared(std::move(out), "sim_unstable", std::string("settling: ") + e.what(), wall0);
  } catch (const DeviceError& e) {
    // A backend's device failed while preparing the scene (the real cell's twin control).
    return NotPrepared(std::move(out), "fault", std::string("preparing the scene: ") + e.what(), wall0);
  }
  out.settle_wall_s = scene->prepare_wall_s();
  return PickOnce(backend, *scene, sc, scene->FirstTarget(), seed, cfg, std::move(out), wall0);
}

std::vector<TrialResult> RunDeclutterRound(BackendInstance& backend, const Scenario& scenario, std::uint64_t seed,
                                           const TrialConfig& cfg, int round_index) {
  double wall0 = WallSeconds();
  const Scenario sc = ScenarioForSeed(scenario, seed);
  const int n = static_cast<int>(sc.objects.size());
  const int max_picks = sc.campaign.max_picks > 0 ? sc.campaign.max_picks : 2 * n + 1;
  std::unique_ptr<SceneSession> scene;
  try {
    scene = backend.StartScene(seed);
  } catch (const SceneNotSettledError& e) {
    TrialResult r = NotPrepared(Identity(sc, cfg, seed, round_index), "unsettled", e.what(), wall0);
    r.round_end = "unsettled";
    return {r};
  } catch (const TargetHiddenError& e) {
    TrialResult r = NotPrepared(Identity(sc, cfg, seed, round_index), "target_hidden", e.what(), wall0);
    r.round_end = "target_hidden";
    return {r};
  } catch (const SimUnstableError& e) {
    TrialResult r = NotPrepared(Identity(sc, cfg, seed, round_index), "sim_unstable",
                                std::string("settling: ") + e.what(), wall0);
    r.round_end = "sim_unstable";
    return {r};
  }
  double settle_wall = scene->prepare_wall_s();
  std::vector<TrialResult> picks;
  int failures_in_a_row = 0;
  for (int k = 0;; ++k) {
    const std::vector<std::string> in_bin = scene->ObjectsInBin();
    std::string target = scene->FirstTarget();
    if (k > 0) {
      // The next target among the objects left that the camera sees well enough.
      const std::vector<std::string> visible = scene->VisibleObjects();
      if (visible.empty()) {
        picks.back().round_end = "target_hidden";
        picks.back().message += std::string(picks.back().message.empty() ? "" : "; ") +
                                "no object left in the bin shows enough of itself to the camera";
        break;
      }
      std::mt19937_64 trng = DeriveRng(seed, RngStream::kTarget, static_cast<std::uint64_t>(k));
      target = visible[std::uniform_int_distribution<std::size_t>(0, visible.size() - 1)(trng)];
    }
    // Pick 0 uses the trial's seed itself, so that it is the plain trial of the same seed.
    const std::uint64_t pick_seed =
        k == 0 ? seed : MixSeed(MixSeed(seed) ^ (0xdec1u + static_cast<std::uint64_t>(k)));
    TrialResult r = Identity(sc, cfg, seed, round_index);
    r.pick = k;
    r.objects_in_bin = static_cast<int>(in_bin.size());
    r.settle_wall_s = settle_wall;
    r = PickOnce(backend, *scene, sc, target, pick_seed, cfg, std::move(r), wall0);
    const bool unstable = r.outcome == "sim_unstable";
    failures_in_a_row = r.outcome == "success" ? 0 : failures_in_a_row + 1;
    wall0 = WallSeconds();
    if (!unstable) {
      const std::string problem = scene->EndPick(r);
      if (!problem.empty()) {
        r.round_end = "sim_unstable";
        r.message += (r.message.empty() ? "" : "; ") + problem;
      }
    }
    settle_wall = WallSeconds() - wall0;
    if (r.round_end.empty()) {
      if (unstable) r.round_end = "sim_unstable";
      else if (scene->ObjectsInBin().empty()) r.round_end = "clear";
      else if (IsNoAttemptOutcome(r.outcome))
        r.round_end = "no_grasp";
      else if (r.outcome == "planner_error") r.round_end = "error";
      else if (failures_in_a_row >= 2) r.round_end = "two_failures";
      else if (k + 1 >= max_picks) r.round_end = "max_picks";
    }
    const bool end = !r.round_end.empty();
    picks.push_back(std::move(r));
    if (end) break;
  }
  return picks;
}

}  // namespace pb
