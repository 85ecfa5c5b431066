// pickbench view: a self-contained 3D page of a scenario's settled bin (with the captured cloud
// and a planner's handles) or of a recorded trial (its motion under a time slider).
#include <cstdio>

#include "pipeline/campaign/object_library.h"
#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/random.h"
#include "pipeline/perception/planner_registry.h"
#include "pipeline/results/scene_view.h"
#include "sim/depth_noise.h"
#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/scene_view_data.h"
#include "sim/sim_backend.h"
#include "sim/sim_state.h"
#include "sim/target_choice.h"
#include "tools/commands.h"

namespace pb {
namespace {

struct ViewCommand {
  std::filesystem::path input;
  std::filesystem::path out = "scene.html";
  std::string seed;
  std::string planner = "oracle";
  std::vector<std::filesystem::path> models;
  std::filesystem::path cell;
};

nlohmann::json ScenarioView(const ViewCommand& c) {
  Scenario sc = LoadScenario(c.input, CellOption(c.cell));
  const std::uint64_t seed = c.seed.empty() ? sc.seed : ParseSeedOption("--seed", c.seed);
  sc = ScenarioForSeed(sc, seed);
  auto scene = SimScene::Build(sc);
  SimState state(scene);
  PlaceAndSettle(state, seed);
  Renderer renderer(*scene);
  // The target as a pick would choose it (among the objects the wrist camera sees enough of).
  std::vector<int> all(scene->objects().size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const std::string target = ChooseTarget(state, renderer, seed, all);
  std::mt19937_64 light_rng = DeriveRng(seed, RngStream::kLights);
  RgbdFrame frame = renderer.Render(state, scene->wrist_camera_id(), VaryLights(sc, light_rng));
  std::mt19937_64 noise_rng = DeriveRng(seed, RngStream::kDepthNoise);
  ApplyDepthNoise(ParseDepthNoiseProfile(sc.cell.camera.noise), KinectV1NoiseConfig{}, frame.intrinsics, frame.rgb,
                  frame.depth, noise_rng);
  ViewRecorder rec(state);
  rec.SetCloud(frame);
  // The planner's handles for the target on this capture (the truth is there: it is the simulator).
  SimTruth truth(state);
  PlannerContext ctx;
  ctx.gripper = scene->cell().gripper;
  ctx.cell = &scene->cell();
  ctx.truth = &truth;
  ctx.model_dirs = ModelDirsFor(sc, {}, c.models);
  for (const auto& o : sc.objects) ctx.appearances[o.name] = o.appearance;
  std::unique_ptr<GraspPlanner> planner = MakePlanner(c.planner, ctx);
  std::mt19937_64 rng = DeriveRng(seed, RngStream::kPlanner);
  const PlanResult plan = planner->Plan(frame, target, ctx.gripper, rng);
  rec.SetHandles(plan.handles, -1);
  rec.SetInfo(sc.name + " (seed " + std::to_string(seed) + ", " + c.planner + ": " + std::to_string(plan.handles.size()) +
                  " handles)",
              target, "");
  return rec.ToJson();
}

int RunView(const ViewCommand& c) {
  nlohmann::json view;
  std::error_code ec;
  if (std::filesystem::is_directory(c.input, ec) || c.input.string().ends_with(".view.json")) {
    // A recorded trial: `pickbench pick --out DIR` writes DIR/trial.view.json, a campaign
    // trials/<scenario>/<planner>/<trial>.view.json.
    const std::filesystem::path file = std::filesystem::is_directory(c.input, ec) ? c.input / "trial.view.json" : c.input;
    try {
      view = nlohmann::json::parse(ReadInputFile(file, "trial view"));
    } catch (const nlohmann::json::parse_error& e) {
      throw InputError(file.string() + ": not a view file: " + e.what());
    }
    if (view.value("format", "") != "pickbench-view") throw InputError(file.string() + ": not a pickbench-view file");
  } else {
    view = ScenarioView(c);
  }
  WriteSceneView(view, c.out);
  std::printf("wrote %s (%zu geoms, %zu frames%s)\n", c.out.string().c_str(), view["geometry"]["geoms"].size(),
              view["frames"].size(), view.contains("cloud") ? ", point cloud" : "");
  return kExitOk;
}

}  // namespace

CommandRunner AddViewCommand(CLI::App& app) {
  auto o = std::make_shared<ViewCommand>();
  CLI::App* cmd = app.add_subcommand("view", "a self-contained 3D page of a scenario's settled bin or of a recorded trial");
  cmd->add_option("input", o->input,
                  "scenario YAML, or a recorded trial: a pickbench pick --out folder (its trial.view.json) or a campaign's "
                  "trials/<scenario>/<planner>/<trial>.view.json")
      ->required();
  cmd->add_option("--out", o->out, "the HTML file (default scene.html)");
  cmd->add_option("--seed", o->seed, "scene seed of a scenario (default: the scenario's)");
  cmd->add_option("--planner", o->planner, "planner whose handles are shown for a scenario (default oracle)");
  cmd->add_option("--models", o->models, "folders of trained models for the planner");
  cmd->add_option("--cell", o->cell, "cell file in place of the scenario's own");
  return [cmd, o] { return cmd->parsed() ? RunView(*o) : -1; };
}

}  // namespace pb
