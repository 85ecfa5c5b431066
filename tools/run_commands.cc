// pickbench run (a campaign), merge (shards into one result set) and compare (two result sets,
// trial by trial).
#include <cstdio>
#include <optional>
#include <fstream>
#include <map>

#include "pipeline/campaign/campaign.h"
#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/json_input.h"
#include "pipeline/results/results.h"
#include "tools/commands.h"

namespace pb {
namespace {

struct RunOptions {
  std::vector<std::filesystem::path> inputs;
  std::string planners;  // comma-separated
  std::string backend = "sim";
  std::filesystem::path cell;
  std::string detector = "auto";
  std::filesystem::path box_file;
  std::optional<int> trials;
  int jobs = 0;
  double trial_timeout = 0;
  std::size_t worker_memory_mb = kDefaultWorkerMemoryMb;
  std::optional<std::string> seed;  // not given: the suite's ("" is an error)
  bool execute = false;  // --backend real: move the arm (otherwise a dry run)
  std::filesystem::path out = "out/run";
  bool resume = false;
  std::string shard;  // I/N
  std::optional<double> min_success;
  std::vector<std::filesystem::path> models;
  bool train_missing = false;
  int train_frames = 40;
  std::string perturb;  // e.g. friction=0.2,mass=0.2
  int draws = 8;
};

void PrintCases(const CampaignSummary& s, const std::filesystem::path& out) {
  SuccessThresholds t;
  if (std::filesystem::is_regular_file(out / "run.json")) {
    const nlohmann::json j = ParseJsonInput(ReadInputFile(out / "run.json", "run.json"), (out / "run.json").string());
    for (const auto& sc : j.at("scenarios"))
      if (!sc.at("min_success").is_null()) t.per_scenario[sc.at("name")] = sc.at("min_success").get<double>();
  }
  const Summary summary = Summarize(s.records, t);
  for (const RobustnessSummary& r : summary.robustness)
    if (r.scenario != kAll)
      std::printf("%-22s %-12s robust %s over %d draws (nominal %s; %d nominal-only successes)\n", r.scenario.c_str(),
                  r.planner.c_str(), Percent(r.robust).c_str(), r.draws, Percent(r.nominal.rate).c_str(), r.nominal_only);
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

void ParseShard(const std::string& shard, CampaignOptions& c) {
  const auto slash = shard.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    std::size_t used = 0;
    c.shard_index = std::stoi(shard.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("index");
    c.shard_count = std::stoi(shard.substr(slash + 1), &used);
    if (used != shard.size() - slash - 1) throw std::invalid_argument("count");
  } catch (const std::exception&) {
    throw InputError("--shard " + shard + ": expected I/N, e.g. 1/2");
  }
}

// A campaign: the default suite with no arguments. Exit 0 when every threshold was met, 1 when
// one was not, 2 on bad input.
int RunCampaignCommand(const RunOptions& opt) {
  if (opt.out.empty()) throw InputError("--out: an empty folder name");
  CampaignOptions c;
  if (opt.execute && opt.backend != "real") throw InputError("--execute: only --backend real moves a real arm");
  c.backend = MakeBackendByName(opt.backend, {opt.execute, opt.out});
  if (opt.jobs > c.backend->max_parallel())
    std::fprintf(stderr, "--backend %s: one trial at a time (--jobs %d)\n", opt.backend.c_str(), c.backend->max_parallel());
  c.cell = CellOption(opt.cell);
  c.detector = opt.detector;
  c.box_file = opt.box_file;
  c.inputs = opt.inputs;
  c.planners = SplitComma(opt.planners);
  c.trials = opt.trials;
  c.jobs = opt.jobs;
  c.trial_timeout = opt.trial_timeout;
  c.worker_memory_mb = opt.worker_memory_mb;
  if (opt.seed) c.seed = ParseSeedOption("--seed", *opt.seed);
  c.out = opt.out;
  c.resume = opt.resume;
  c.min_success = opt.min_success;
  c.model_dirs = opt.models;
  if (opt.train_missing) c.train_missing = MakeModelTrainer(opt.train_frames);
  c.progress = true;
  if (!opt.shard.empty()) ParseShard(opt.shard, c);
  if (!opt.perturb.empty()) c.perturb = ParsePerturbation(opt.perturb, opt.draws);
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

struct CompareOptions {
  std::filesystem::path a, b;
  std::string fields = "outcome,seed,target,handle";
};

// The records of a results folder or a trials.jsonl, by (scenario, planner, trial, pick).
std::map<std::string, nlohmann::json> RecordsByKey(const std::filesystem::path& p) {
  const std::filesystem::path file = std::filesystem::is_directory(p) ? p / "trials.jsonl" : p;
  std::map<std::string, nlohmann::json> out;
  for (const auto& r : ReadTrialsJsonl(file, false).records) {
    const std::string key = r.value("scenario", "?") + " / " + r.value("planner", "?") + " / trial " +
                            std::to_string(r.value("trial", -1)) + " / pick " + std::to_string(r.value("pick", 0));
    out[key] = r;
  }
  return out;
}

// Two result sets trial by trial on the chosen fields (e.g. before and after a change of the
// code): exit 0 when they agree, 1 when a trial differs or is missing on one side.
int RunCompare(const CompareOptions& o) {
  const auto a = RecordsByKey(o.a), b = RecordsByKey(o.b);
  const std::vector<std::string> fields = SplitComma(o.fields);
  if (fields.empty()) throw InputError("--fields: no field names given");
  int differ = 0, same = 0;
  for (const auto& [key, ra] : a) {
    const auto it = b.find(key);
    if (it == b.end()) {
      std::printf("only in %s: %s\n", o.a.string().c_str(), key.c_str());
      ++differ;
      continue;
    }
    std::string diff;
    for (const auto& f : fields) {
      const nlohmann::json va = ra.value(f, nlohmann::json()), vb = it->second.value(f, nlohmann::json());
      if (va != vb) diff += "\n    " + f + ": " + va.dump() + " vs " + vb.dump();
    }
    if (diff.empty()) ++same;
    else ++differ, std::printf("differs: %s%s\n", key.c_str(), diff.c_str());
  }
  for (const auto& [key, rb] : b)
    if (!a.count(key)) std::printf("only in %s: %s\n", o.b.string().c_str(), key.c_str()), ++differ;
  std::printf("%d records agree on %s, %d differ or are missing\n", same, o.fields.c_str(), differ);
  return differ == 0 ? kExitOk : kExitFailure;
}

}  // namespace

CommandRunner AddRunCommands(CLI::App& app) {
  auto run = std::make_shared<RunOptions>();
  CLI::App* r = app.add_subcommand("run", "run a campaign of seeded pick trials (no arguments: the default suite)");
  r->add_option("inputs", run->inputs, "suite or scenario YAML files (default: scenarios/default_suite.yaml)");
  r->add_option("--planner", run->planners, "planners, comma-separated (default: the suite's)");
  r->add_option("--backend", run->backend, "sim (default) | real (one trial at a time)");
  r->add_flag("--execute", run->execute, "--backend real: move the arm and the gripper (without it: a dry run)");
  r->add_option("--cell", run->cell, "cell file for every scenario instead of its own (models/cells/NAME.yaml)");
  r->add_option("--detector", run->detector, "detector of gmm_handles: auto | truth_box | histogram | box_file");
  r->add_option("--box-file", run->box_file, "the boxes of detector box_file");
  r->add_option("--trials", run->trials, "trials per scenario and planner (default: the suite's)")
      ->check(CLI::Range(1, 1000000));
  r->add_option("--jobs", run->jobs, "worker processes (default: the number of cores)")->check(CLI::Range(1, 1024));
  r->add_option("--trial-timeout", run->trial_timeout,
                 "s of wall clock per trial (declutter: per round) before the watchdog kills its worker and "
                 "records it as timeout (default: 2 x the scenario's simulated time budget, at least 60 s)")
      ->check(CLI::Range(0.0, 1e6));
  r->add_option("--worker-memory", run->worker_memory_mb,
                 "MB each worker may allocate; a trial past it is recorded as error (default " +
                     std::to_string(kDefaultWorkerMemoryMb) + ", 0: no limit)")
      ->check(CLI::Range(static_cast<std::size_t>(0), static_cast<std::size_t>(1) << 20));
  r->add_option("--seed", run->seed, "base seed of the trial seeds (default: the suite's)");
  r->add_option("--out", run->out, "results folder (default: out/run)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // tools/run passes a default
  r->add_flag("--resume", run->resume, "continue the interrupted run in --out");
  r->add_option("--shard", run->shard, "run only shard I of N of the trials, e.g. 1/2");
  r->add_option("--models", run->models,
                "folders of trained models (*_gmm.json), searched before each scenario's own models/ and the shipped ones");
  r->add_flag("--train-missing", run->train_missing,
              "train the GMM models a planner lacks for a target before the first trial (into OUT/models)");
  r->add_option("--train-frames", run->train_frames, "--train-missing: frames per object (default 40; the paper: 150)")
      ->check(CLI::Range(2, 1000));
  r->add_option("--min-success", run->min_success, "minimum success rate 0-1 for every scenario")
      ->check(CLI::Range(0.0, 1.0));
  r->add_option("--perturb", run->perturb,
                "also run each trial under perturbed draws, e.g. friction=0.2,mass=0.2,size=0.05,mount=0.01,"
                "mount_angle=0.02,noise=0.3 (half-widths: fractions, m, rad)");
  r->add_option("--draws", run->draws, "perturbed draws per trial with --perturb (default 8)");
  auto merge_dirs = std::make_shared<std::vector<std::filesystem::path>>();
  auto merge_out = std::make_shared<std::filesystem::path>();
  CLI::App* m = app.add_subcommand("merge", "combine the results folders of shards into one");
  m->add_option("dirs", *merge_dirs, "results folders of `pickbench run --shard`")->required();
  m->add_option("--out", *merge_out, "merged results folder")->required();
  auto cmp = std::make_shared<CompareOptions>();
  CLI::App* c = app.add_subcommand("compare", "compare two result sets trial by trial (exit 1 when they differ)");
  c->add_option("a", cmp->a, "results folder or trials.jsonl")->required();
  c->add_option("b", cmp->b, "results folder or trials.jsonl")->required();
  c->add_option("--fields", cmp->fields, "record fields to compare, comma-separated (default outcome,seed,target,handle)");
  return [r, m, c, run, merge_dirs, merge_out, cmp]() -> int {
    if (r->parsed()) return RunCampaignCommand(*run);
    if (m->parsed()) return RunMerge(*merge_dirs, *merge_out);
    if (c->parsed()) return RunCompare(*cmp);
    return -1;
  };
}

}  // namespace pb
