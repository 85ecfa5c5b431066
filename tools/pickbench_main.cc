// The pickbench command line. Exit codes: 0 success, 1 failure at run time (an unstable
// simulation, a failed pick), 2 bad input (a malformed scenario, a missing file).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>

#include "pipeline/camera_info.h"
#include "pipeline/check.h"
#include "pipeline/frame_preview.h"
#include "pipeline/image_io.h"
#include "pipeline/point_cloud.h"
#include "pipeline/random.h"
#include "sim/depth_noise.h"
#include "sim/renderer.h"
#include "tools/perception_commands.h"
#include "tools/planner_commands.h"
#include "sim/scenario.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "sim/trial.h"
#include "sim/campaign.h"
#include "pipeline/results.h"
#include <sstream>
#include "sim/truth.h"
#include "pipeline/handle_overlay.h"
#include <pcl/io/pcd_io.h>
#include <opencv2/imgcodecs.hpp>

namespace pb {
namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

struct RenderOptions {
  std::filesystem::path scenario;
  std::optional<unsigned long long> seed;
  std::string noise;   // empty: the scenario's camera.noise
  std::string camera = "wrist";
  std::filesystem::path out;
};

void WriteBytes(const std::filesystem::path& path, const void* data, std::size_t size) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream f(path, std::ios::binary);
  f.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!f) throw InputError(path.string() + ": cannot write");
}

int RunRender(const RenderOptions& opt) {
  Scenario sc = LoadScenario(opt.scenario);
  const std::uint64_t seed = opt.seed ? *opt.seed : sc.seed;
  const DepthNoiseProfile noise = ParseDepthNoiseProfile(opt.noise.empty() ? sc.camera.noise : opt.noise);
  auto scene = SimScene::Build(sc);
  int camera_id = scene->wrist_camera_id();
  if (opt.camera == "fixed") {
    if (scene->fixed_camera_id() < 0)
      throw InputError(sc.file.string() + ": --camera fixed needs camera.fixed in the scenario");
    camera_id = scene->fixed_camera_id();
  }
  SimState state(scene);
  const SettleReport settle = PlaceAndSettle(state, seed);
  Renderer renderer(*scene);
  std::mt19937_64 light_rng = DeriveRng(seed, RngStream::kLights);
  RgbdFrame frame = renderer.Render(state, camera_id, VaryLights(sc, light_rng));
  std::mt19937_64 noise_rng = DeriveRng(seed, RngStream::kDepthNoise);
  ApplyDepthNoise(noise, KinectV1NoiseConfig{}, frame.intrinsics, frame.rgb, frame.depth, noise_rng);

  const auto& out = opt.out;
  std::filesystem::create_directories(out);
  WriteRgbPng(out / "rgb.png", frame.rgb);
  WriteDepthPng16(out / "depth.png", frame.depth);
  cv::Mat mask8;
  frame.instance_mask.convertTo(mask8, CV_8U);
  if (!cv::imwrite((out / "mask.png").string(), mask8))
    throw InputError((out / "mask.png").string() + ": cannot write");
  if (!cv::imwrite((out / "preview.png").string(), MakeFramePreview(frame)))
    throw InputError((out / "preview.png").string() + ": cannot write");
  auto cloud = ToOrganizedCloud(frame, CloudFrame::kCamera);
  // The PCD viewpoint carries the camera pose in the base frame.
  cloud->sensor_origin_ = Eigen::Vector4f(frame.X_BC.translation().x(), frame.X_BC.translation().y(),
                                          frame.X_BC.translation().z(), 0.0f);
  cloud->sensor_orientation_ = Eigen::Quaternionf(frame.X_BC.linear().cast<float>());
  if (pcl::io::savePCDFileBinary((out / "cloud.pcd").string(), *cloud) != 0)
    throw InputError((out / "cloud.pcd").string() + ": cannot write");
  auto cloud_base = ToOrganizedCloud(frame, CloudFrame::kBase);
  if (pcl::io::savePCDFileBinary((out / "cloud_base.pcd").string(), *cloud_base) != 0)
    throw InputError((out / "cloud_base.pcd").string() + ": cannot write");
  WriteCameraInfoYaml(out / "camera_info.yaml", frame.intrinsics, frame.camera_name);
  WriteBytes(out / "scene.xml", scene->xml().data(), scene->xml().size());
  for (const auto& [name, bytes] : scene->files()) WriteBytes(out / name, bytes.data(), bytes.size());

  nlohmann::json truth = TruthToJson(ComputeTruth(state, frame), settle.target, sc, seed);
  truth["noise"] = ToString(noise);
  truth["camera"] = frame.camera_name;
  truth["settle_time_s"] = settle.settle_time;
  const Eigen::Quaterniond q(frame.X_BC.linear());
  truth["camera_pose"] = {{"position", {frame.X_BC.translation().x(), frame.X_BC.translation().y(),
                                        frame.X_BC.translation().z()}},
                          {"quaternion", {q.w(), q.x(), q.y(), q.z()}},
                          {"convention", "optical frame (z forward, y down) in the robot base frame"}};
  std::ofstream(out / "truth.json") << truth.dump(2) << "\n";
  std::printf("rendered %s (seed %llu, %s depth, target %s) to %s\n", sc.name.c_str(),
              static_cast<unsigned long long>(seed), ToString(noise).c_str(),
              settle.target.c_str(), out.string().c_str());
  return kExitOk;
}

struct PickOptions {
  std::filesystem::path scenario;
  std::optional<unsigned long long> seed;
  std::string planner = "oracle";
  std::string noise;
  int trials = 1;
  std::filesystem::path out;
  // PickConfig overrides.
  std::optional<double> grip_force, lift_height, hold_time, pregrasp_offset, speed_scale;
};

void WriteTrialImages(const TrialResult& r, const std::filesystem::path& dir) {
  if (r.frame.rgb.empty()) return;
  std::filesystem::create_directories(dir);
  WriteRgbPng(dir / "rgb.png", r.frame.rgb);
  WriteDepthPng16(dir / "depth.png", r.frame.depth);
  cv::Mat img = r.frame.rgb;
  if (r.handle)
    img = DrawHandle(r.frame, *r.handle, GripperSpec{}, r.outcome + " (" + ToString(r.handle->shape) + ")",
                     r.outcome == "success" ? cv::Scalar(40, 220, 40) : cv::Scalar(230, 40, 40));
  WriteRgbPng(dir / "handle.png", img);
}

// One trial (trial.json, images) or, with --trials N, N seeded trials (seed, seed+1, ...)
// appended to trials.jsonl with a summary line. Exit 0 when every trial succeeded, else 1.
int RunPick(const PickOptions& opt) {
  const Scenario sc = LoadScenario(opt.scenario);
  if (opt.trials < 1) throw InputError("--trials must be >= 1");
  TrialConfig cfg = TrialConfigFor(sc);
  cfg.planner = opt.planner;
  if (!opt.noise.empty()) cfg.noise = opt.noise;
  if (opt.grip_force) cfg.pick.grip_force = std::clamp(*opt.grip_force, kRg2MinForce, kRg2MaxForce);
  if (opt.lift_height) cfg.pick.lift_height = *opt.lift_height;
  if (opt.hold_time) cfg.pick.hold_time = *opt.hold_time;
  if (opt.pregrasp_offset) cfg.pick.pregrasp_offset = *opt.pregrasp_offset;
  if (opt.speed_scale) cfg.pick.joint_speed_scale = std::clamp(*opt.speed_scale, 0.05, 1.0);
  auto scene = SimScene::Build(sc);
  Renderer renderer(*scene);
  std::filesystem::create_directories(opt.out);
  const std::uint64_t seed0 = opt.seed ? *opt.seed : sc.seed;
  int successes = 0;
  double wall = 0, sim = 0;
  std::ofstream jsonl;
  if (opt.trials > 1) jsonl.open(opt.out / "trials.jsonl", std::ios::app);
  for (int i = 0; i < opt.trials; ++i) {
    const std::uint64_t seed = seed0 + static_cast<std::uint64_t>(i);
    const TrialResult r = RunTrial(scene, seed, cfg, renderer, i);
    successes += r.outcome == "success";
    wall += r.total_wall_s;
    sim += r.sim_time_s;
    if (opt.trials == 1) {
      std::ofstream(opt.out / "trial.json") << r.ToJson().dump(2) << "\n";
      WriteTrialImages(r, opt.out);
    } else {
      jsonl << r.ToJson().dump() << "\n" << std::flush;
      if (r.outcome != "success") WriteTrialImages(r, opt.out / ("trial_" + std::to_string(i)));
    }
    std::printf("trial %d seed %llu target %s (%s): %s%s%s\n", i, static_cast<unsigned long long>(seed),
                r.target.c_str(), r.target_shape.c_str(), r.outcome.c_str(),
                r.message.empty() ? "" : " - ", r.message.c_str());
  }
  std::printf("%s / %s: %d of %d trials succeeded (%.1f %%); %.2f s wall and %.1f s simulated per trial "
              "(%.1fx real time)\n",
              sc.name.c_str(), opt.planner.c_str(), successes, opt.trials, 100.0 * successes / opt.trials,
              wall / opt.trials, sim / opt.trials, sim / std::max(wall, 1e-9));
  return successes == opt.trials ? kExitOk : kExitFailure;
}

struct RunOptions {
  std::vector<std::filesystem::path> inputs;
  std::string planners;  // comma-separated
  std::optional<int> trials;
  int jobs = 0;
  std::optional<unsigned long long> seed;
  std::filesystem::path out = "out/run";
  bool resume = false;
  std::string shard;  // I/N
  std::optional<double> min_success;
};

std::vector<std::string> SplitComma(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

void PrintCases(const CampaignSummary& s, const std::filesystem::path& out) {
  const Summary summary = Summarize(s.records, [&] {
    SuccessThresholds t;
    const std::filesystem::path run = out / "run.json";
    std::ifstream in(run);
    if (in) {
      const nlohmann::json j = nlohmann::json::parse(in);
      for (const auto& sc : j.at("scenarios"))
        if (!sc.at("min_success").is_null()) t.per_scenario[sc.at("name")] = sc.at("min_success").get<double>();
    }
    return t;
  }());
  for (const CaseResult& c : summary.cases) {
    std::printf("%-22s %-12s %s%s  %s%s\n", c.scenario.c_str(), c.planner.c_str(), RateText(c.rate).c_str(),
                c.declutter ? " (declutter grasps)" : "",
                c.threshold ? ("min " + Percent(*c.threshold) + ": ").c_str() : "",
                c.threshold ? (c.passed ? "pass" : "FAIL") : "");
  }
  for (const DeclutterSummary& d : summary.declutter)
    std::printf("%-22s %-12s declutter rate %s over %d rounds (%d of %d objects removed)\n", d.scenario.c_str(),
                d.planner.c_str(), Percent(d.declutter_rate).c_str(), d.rounds, d.objects_removed,
                d.objects_presented);
}

// A campaign: the default suite with no arguments. Exit 0 when every threshold was met, 1
// when one was not, 2 on bad input.
int RunRun(const RunOptions& opt) {
  CampaignOptions c;
  c.inputs = opt.inputs;
  c.planners = SplitComma(opt.planners);
  c.trials = opt.trials;
  c.jobs = opt.jobs;
  if (opt.seed) c.seed = *opt.seed;
  c.out = opt.out;
  c.resume = opt.resume;
  c.min_success = opt.min_success;
  c.progress = true;
  if (!opt.shard.empty()) {
    const auto slash = opt.shard.find('/');
    try {
      if (slash == std::string::npos) throw std::invalid_argument("no slash");
      std::size_t used = 0;
      c.shard_index = std::stoi(opt.shard.substr(0, slash), &used);
      if (used != slash) throw std::invalid_argument("index");
      c.shard_count = std::stoi(opt.shard.substr(slash + 1), &used);
      if (used != opt.shard.size() - slash - 1) throw std::invalid_argument("count");
    } catch (const std::exception&) {
      throw InputError("--shard " + opt.shard + ": expected I/N, e.g. 1/2");
    }
  }
  const CampaignSummary s = RunCampaign(c);
  PrintCases(s, opt.out);
  std::printf("%d trials (%d run now) in %.1f s; peak worker memory %.0f MB; results in %s "
              "(trials.jsonl, summary.md, junit.xml, report.html)\n",
              s.tasks_total, s.trials_run, s.wall_s, s.peak_worker_rss_mb, opt.out.string().c_str());
  if (!s.thresholds_passed) std::printf("a success threshold was not met (see junit.xml)\n");
  return s.thresholds_passed ? kExitOk : kExitFailure;
}

int RunMerge(const std::vector<std::filesystem::path>& dirs, const std::filesystem::path& out) {
  const CampaignSummary s = MergeCampaigns(dirs, out);
  PrintCases(s, out);
  std::printf("merged %zu folders: %zu records of %d trials into %s\n", dirs.size(), s.records.size(),
              s.tasks_total, out.string().c_str());
  return s.thresholds_passed ? kExitOk : kExitFailure;
}

}  // namespace
}  // namespace pb

int main(int argc, char** argv) {
  CLI::App app{"pickbench: simulation-driven test harness for vision-based bin picking"};
  app.require_subcommand(1);
  pb::RenderOptions render;
  CLI::App* cmd = app.add_subcommand("render", "settle a scenario and write one RGB-D frame with its truth");
  cmd->add_option("scenario", render.scenario, "scenario YAML file")->required();
  cmd->add_option("--seed", render.seed, "scene seed (default: the scenario's seed)");
  cmd->add_option("--noise", render.noise, "depth noise profile: ideal | kinect_v1 (default: the scenario's)")
      ->check(CLI::IsMember({"ideal", "kinect_v1"}));
  cmd->add_option("--camera", render.camera, "wrist | fixed")->check(CLI::IsMember({"wrist", "fixed"}));
  cmd->add_option("--out", render.out, "output directory")->required();
  pb::PickOptions pick;
  CLI::App* pick_cmd = app.add_subcommand("pick", "run pick trials: settle, capture, plan, execute, score");
  pick_cmd->add_option("scenario", pick.scenario, "scenario YAML file")->required();
  pick_cmd->add_option("--seed", pick.seed, "scene seed of the (first) trial (default: the scenario's)");
  pick_cmd->add_option("--planner", pick.planner,
                       "grasp planner: oracle | gmm_handles | gmm_handles_nogmm | quadric_handles | "
                       "antipodal_segments, the perception ones also as NAME+refine")
      ->check(CLI::Validator(
          [](std::string& n) { return pb::IsBuiltInPlanner(n) ? std::string() : "unknown planner '" + n + "'"; },
          "PLANNER"));
  pick_cmd->add_option("--noise", pick.noise, "depth noise profile: ideal | kinect_v1")
      ->check(CLI::IsMember({"ideal", "kinect_v1"}));
  pick_cmd->add_option("--trials", pick.trials, "number of trials, seeds seed .. seed + N - 1")->check(CLI::Range(1, 100000));
  pick_cmd->add_option("--grip-force", pick.grip_force, "N per pad (3-40)");
  pick_cmd->add_option("--lift", pick.lift_height, "m, lift height");
  pick_cmd->add_option("--hold", pick.hold_time, "s, hold time after the retreat");
  pick_cmd->add_option("--pregrasp", pick.pregrasp_offset, "m, pre-grasp offset along the approach");
  pick_cmd->add_option("--speed", pick.speed_scale, "fraction of the UR10 joint speeds (0.05-1)");
  pick_cmd->add_option("--out", pick.out, "output directory")->required();
  pb::RunOptions run;
  CLI::App* run_cmd = app.add_subcommand(
      "run", "run a campaign of seeded pick trials (no arguments: the default suite)");
  run_cmd->add_option("inputs", run.inputs, "suite or scenario YAML files (default: scenarios/default_suite.yaml)")
      ->check(CLI::ExistingFile);
  run_cmd->add_option("--planner", run.planners, "planners, comma-separated (default: the suite's)");
  run_cmd->add_option("--trials", run.trials, "trials per scenario and planner (default: the suite's)")
      ->check(CLI::Range(1, 1000000));
  run_cmd->add_option("--jobs", run.jobs, "worker processes (default: the number of cores)")->check(CLI::Range(1, 1024));
  run_cmd->add_option("--seed", run.seed, "base seed of the trial seeds (default: the suite's)");
  run_cmd->add_option("--out", run.out, "results folder (default: out/run)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // tools/run passes a default
  run_cmd->add_flag("--resume", run.resume, "continue the interrupted run in --out");
  run_cmd->add_option("--shard", run.shard, "run only shard I of N of the trials, e.g. 1/2");
  run_cmd->add_option("--min-success", run.min_success, "minimum success rate 0-1 for every scenario")
      ->check(CLI::Range(0.0, 1.0));
  std::vector<std::filesystem::path> merge_dirs;
  std::filesystem::path merge_out;
  const auto run_perception_command = pb::AddPerceptionCommands(app);
  const auto run_planner_command = pb::AddPlannerCommands(app);
  CLI::App* merge_cmd = app.add_subcommand("merge", "combine the results folders of shards into one");
  merge_cmd->add_option("dirs", merge_dirs, "results folders of `pickbench run --shard`")->required()
      ->check(CLI::ExistingDirectory);
  merge_cmd->add_option("--out", merge_out, "merged results folder")->required();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : pb::kExitBadInput;
  }
  try {
    if (cmd->parsed()) return pb::RunRender(render);
    if (pick_cmd->parsed()) return pb::RunPick(pick);
    if (run_cmd->parsed()) return pb::RunRun(run);
    if (merge_cmd->parsed()) return pb::RunMerge(merge_dirs, merge_out);
    if (const int rc = run_perception_command(); rc >= 0) return rc;
    if (const int rc = run_planner_command(); rc >= 0) return rc;
  } catch (const pb::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return pb::kExitBadInput;
  } catch (const pb::SimUnstableError& e) {
    std::fprintf(stderr, "error: unstable simulation: %s\n", e.what());
    return pb::kExitFailure;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return pb::kExitFailure;
  }
  return pb::kExitOk;
}
