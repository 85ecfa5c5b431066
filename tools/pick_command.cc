// pickbench pick: run pick trials of one scenario in this process (no workers): settle, capture,
// plan, execute, score. One trial writes trial.json and its images; with --trials N the
// records go to trials.jsonl (the same records as `pickbench run` writes) and a summary line.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <optional>

#include "pipeline/campaign/records.h"
#include "pipeline/campaign/trial.h"
#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/image_io.h"
#include "pipeline/perception/handle_overlay.h"
#include "tools/commands.h"

namespace pb {
namespace {

struct PickOptions {
  std::filesystem::path scenario;
  std::optional<std::string> seed;  // not given: the scenario's ("" is an error)
  std::string planner = "oracle";
  std::string backend = "sim";
  std::filesystem::path cell;
  std::string detector = "auto";
  std::filesystem::path box_file;
  std::string noise;
  int trials = 1;
  bool execute = false;  // --backend real: move the arm (otherwise a dry run)
  std::filesystem::path out;
  std::vector<std::filesystem::path> models;
  // PickConfig overrides, checked like the YAML keys they override.
  std::string grip_force, lift_height, hold_time, pregrasp_offset, speed_scale;
};

void WriteTrialImages(const TrialResult& r, const GripperSpec& gripper, const std::filesystem::path& dir) {
  if (r.frame.rgb.empty()) return;
  CreateDirectories(dir);
  WriteRgbPng(dir / "rgb.png", r.frame.rgb);
  WriteDepthPng16(dir / "depth.png", r.frame.depth);
  cv::Mat img = r.frame.rgb;
  if (r.handle)
    img = DrawHandle(r.frame, *r.handle, gripper, r.outcome + " (" + ToString(r.handle->shape) + ")",
                     r.outcome == "success" ? cv::Scalar(40, 220, 40) : cv::Scalar(230, 40, 40));
  WriteRgbPng(dir / "handle.png", img);
}

int RunPick(const PickOptions& opt) {
  Scenario sc = LoadScenario(opt.scenario, CellOption(opt.cell));
  if (!opt.noise.empty()) OverrideConfig(sc.cell.camera, "--noise", "noise", opt.noise);
  PickConfig& pick = sc.cell.pick;
  if (!opt.grip_force.empty()) OverrideConfig(pick, "--grip-force", "grip_force", opt.grip_force);
  if (!opt.lift_height.empty()) OverrideConfig(pick, "--lift", "lift_height", opt.lift_height);
  if (!opt.hold_time.empty()) OverrideConfig(pick, "--hold", "hold_time", opt.hold_time);
  if (!opt.pregrasp_offset.empty()) OverrideConfig(pick, "--pregrasp", "pregrasp_offset", opt.pregrasp_offset);
  if (!opt.speed_scale.empty()) OverrideConfig(pick, "--speed", "joint_speed_scale", opt.speed_scale);
  if (opt.execute && opt.backend != "real") throw InputError("--execute: only --backend real moves a real arm");
  const std::shared_ptr<const Backend> backend = MakeBackendByName(opt.backend, {opt.execute, opt.out});
  const bool dry_run = opt.backend == "real" && !opt.execute;
  CheckPlannerName(opt.planner, backend->has_truth());
  CheckDetectorName(opt.detector, backend->has_truth());
  TrialConfig cfg = TrialConfigFor(sc);
  cfg.planner = opt.planner;
  cfg.detector = opt.detector;
  cfg.box_file = opt.box_file;
  cfg.model_dirs = ModelDirsFor(sc, {}, opt.models);
  cfg.record = opt.trials == 1;
  if (PlannerNeedsGmmModels(opt.planner))
    if (const auto missing = FindMissingModels({sc}, {}, opt.models); !missing.empty())
      throw InputError(DescribeMissingModels(missing, opt.planner));
  const std::uint64_t seed0 = opt.seed ? ParseSeedOption("--seed", *opt.seed) : sc.seed;
  PrepareOutputFolder(opt.out, "--out");
  std::unique_ptr<BackendInstance> instance = backend->Open(sc);
  int jsonl_fd = -1;
  const std::filesystem::path jsonl = opt.out / "trials.jsonl";
  if (opt.trials > 1) {
    jsonl_fd = ::open(jsonl.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (jsonl_fd < 0) throw IoError(jsonl.string() + ": cannot open for appending: " + std::strerror(errno));
  }
  struct Closer {
    int fd;
    ~Closer() {
      if (fd >= 0) ::close(fd);
    }
  } closer{jsonl_fd};
  int successes = 0;
  double wall = 0, sim = 0;
  for (int i = 0; i < opt.trials; ++i) {
    const std::uint64_t seed = seed0 + static_cast<std::uint64_t>(i);
    TrialResult r = RunTrial(*instance, sc, seed, cfg, i);
    r.backend = backend->name();
    successes += r.outcome == "success" || (dry_run && r.outcome == "dry_run");
    wall += r.total_wall_s;
    sim += r.sim_time_s;
    RecordContext ctx;
    ctx.scenario_file = opt.scenario;
    ctx.planner = opt.planner;
    ctx.clutter = sc.objects.size() > 1;
    ctx.versions = backend->Versions();
    if (opt.trials == 1) {
      WriteTrialImages(r, instance->cell().gripper, opt.out);
      // trial_strip.jpg, trial_after.jpg and trial.view.json (pickbench view DIR).
      WriteTrialRecordings(r, opt.out, "trial.jpg", ctx);
      WriteFile(opt.out / "trial.json", MakeTrialRecord(r, ctx).dump(2) + "\n", true);
    } else {
      if (r.outcome != "success") WriteTrialImages(r, instance->cell().gripper, opt.out / ("trial_" + std::to_string(i)));
      AppendAndSync(jsonl_fd, jsonl, MakeTrialRecord(r, ctx).dump() + "\n");
    }
    std::printf("trial %d seed %llu target %s (%s): %s%s%s\n", i, static_cast<unsigned long long>(seed),
                r.target.c_str(), r.target_shape.c_str(), r.outcome.c_str(), r.message.empty() ? "" : " - ",
                r.message.c_str());
  }
  if (dry_run) {
    std::printf("dry run (no --execute): %d of %d trials planned and checked, nothing moved; planned motions in %s\n",
                successes, opt.trials, (opt.out / "dry_run").string().c_str());
    return successes == opt.trials ? kExitOk : kExitFailure;
  }
  if (opt.backend == "real") {
    std::printf("%s / %s: %d of %d trials succeeded (%.1f %%); %.1f s wall per trial; records in %s\n",
                sc.name.c_str(), opt.planner.c_str(), successes, opt.trials, 100.0 * successes / opt.trials,
                wall / opt.trials, (opt.trials == 1 ? opt.out / "trial.json" : jsonl).string().c_str());
    return successes == opt.trials ? kExitOk : kExitFailure;
  }
  std::printf("%s / %s: %d of %d trials succeeded (%.1f %%); %.2f s wall and %.1f s simulated per trial "
              "(%.1fx real time); records in %s\n",
              sc.name.c_str(), opt.planner.c_str(), successes, opt.trials, 100.0 * successes / opt.trials,
              wall / opt.trials, sim / opt.trials, sim / std::max(wall, 1e-9),
              (opt.trials == 1 ? opt.out / "trial.json" : jsonl).string().c_str());
  return successes == opt.trials ? kExitOk : kExitFailure;
}

}  // namespace

CommandRunner AddPickCommand(CLI::App& app) {
  auto o = std::make_shared<PickOptions>();
  CLI::App* cmd = app.add_subcommand("pick", "run pick trials: settle, capture, plan, execute, score");
  cmd->add_option("scenario", o->scenario, "scenario YAML file")->required();
  cmd->add_option("--seed", o->seed, "scene seed of the (first) trial (default: the scenario's)");
  cmd->add_option("--planner", o->planner, "grasp planner (pickbench planners lists them; default oracle)");
  cmd->add_option("--backend", o->backend, "sim (default) | real (the cell file's real: section)");
  cmd->add_option("--models", o->models,
                  "folders of trained models (*_gmm.json), searched before the scenario's own models/ and the shipped ones");
  cmd->add_option("--cell", o->cell, "cell file in place of the scenario's own (models/cells/NAME.yaml)");
  cmd->add_option("--detector", o->detector, "detector of gmm_handles: auto | truth_box | histogram | box_file");
  cmd->add_option("--box-file", o->box_file, "the boxes of detector box_file (JSON, see pipeline/perception/README.md)");
  cmd->add_option("--noise", o->noise, "depth noise profile: ideal | kinect_v1");
  cmd->add_option("--trials", o->trials, "number of trials, seeds seed .. seed + N - 1")->check(CLI::Range(1, 100000));
  cmd->add_option("--grip-force", o->grip_force, "N per pad (3-40)");
  cmd->add_option("--lift", o->lift_height, "m, lift height");
  cmd->add_option("--hold", o->hold_time, "s, hold time after the retreat (0-60)");
  cmd->add_option("--pregrasp", o->pregrasp_offset, "m, pre-grasp offset along the approach");
  cmd->add_option("--speed", o->speed_scale, "fraction of the UR10 joint speeds (0.01-1)");
  cmd->add_flag("--execute", o->execute, "--backend real: move the arm and the gripper (without it: a dry run)");
  cmd->add_option("--out", o->out, "output directory")->required();
  return [cmd, o] { return cmd->parsed() ? RunPick(*o) : -1; };
}

}  // namespace pb
