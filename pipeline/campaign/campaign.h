// Campaigns: many seeded pick trials of suites and scenarios with one or more planners, run
// in parallel worker processes, each trial one JSON record appended to trials.jsonl as it
// ends; resumable after an interruption (even kill -9), splittable into shards and merged.
// The summaries, JUnit XML and HTML report are derived from the records (pipeline/results.h).
//
// This is also the C++ API for users' own grasp tests:
//
//   pb::CampaignOptions opt;
//   opt.backend = pb::MakeSimBackend();  // sim/sim_backend.h
//   opt.inputs = {"scenarios/single_box.yaml"};
//   opt.trials = 4;
//   const pb::CampaignSummary s = pb::RunCampaign(opt);
//   EXPECT_GE(s.Cell("oracle", "single_box").rate, 0.75);
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/campaign/backend.h"
#include "pipeline/campaign/model_check.h"
#include "pipeline/campaign/perturbation.h"
#include "pipeline/campaign/suite.h"
#include "pipeline/campaign/trial.h"
#include "pipeline/campaign/worker_guard.h"

namespace pb {

struct CampaignOptions {
  // What runs the trials: MakeSimBackend() (sim/sim_backend.h) or the real cell's backend.
  std::shared_ptr<const Backend> backend;
  // The cell file every scenario of the run builds on instead of its own `cell:` (empty: each
  // scenario's own).
  std::filesystem::path cell;
  // Suite and/or scenario files (a scenario file alone runs with the defaults below); empty:
  // the shipped default suite (DefaultSuitePath()).
  std::vector<std::filesystem::path> inputs;
  // Planner names (registered, see PlannerNames()); empty: the first suite's planners, or
  // "oracle" for scenario files alone.
  std::vector<std::string> planners;
  // A user's own planner, run under `user_planner_name` (which then is the only planner).
  PlannerFactory user_planner;
  std::string user_planner_name = "user";
  std::optional<int> trials;            // per scenario and planner, overrides the suites
  std::optional<std::uint64_t> seed;    // base seed, overrides the first suite's (default 1)
  std::optional<double> min_success;    // 0-1, overrides every threshold of the suites
  int jobs = 0;                         // worker processes; 0: the number of cores
  // s of wall clock a worker may spend on one task (a trial or a declutter round) before the
  // watchdog kills it and records the task as `timeout`; 0: from each scenario's simulated time
  // budget (pipeline/campaign/worker_guard.h).
  double trial_timeout = 0;
  // MB of memory (RLIMIT_DATA: heap and private mappings) each worker may allocate; past it an
  // allocation fails and the task is recorded as `error` naming the limit. 0: no limit.
  std::size_t worker_memory_mb = kDefaultWorkerMemoryMb;
  // Where the results go (trials.jsonl, trials/ images, run.json, summary.*, junit.xml,
  // report.html). Empty: nothing is written, the records are only returned.
  std::filesystem::path out;
  bool resume = false;    // continue the run in `out` (else `out` must hold no trials.jsonl)
  int shard_index = 1;    // run only shard I of N (1-based) of the trial list
  int shard_count = 1;
  bool write_images = true;   // the captured RGB with the chosen handle, per trial
  bool write_reports = true;  // summary.json, summary.md, junit.xml, report.html
  bool progress = false;      // a progress line (terminal) or plain lines on stderr
  // Physics sensitivity: every plain trial also runs under perturb->draws seeded perturbed
  // draws of its scenario (pipeline/campaign/perturbation.h); its record gets "perturbation".
  std::optional<PerturbationConfig> perturb;
  // The detector of the detector-based planners and the model folders (PlannerContext).
  std::string detector = "auto";
  std::filesystem::path box_file;
  // Folders searched for trained models before the scenario's own models/ and the shipped ones
  // (pipeline/campaign/model_check.h).
  std::vector<std::filesystem::path> model_dirs;
  // Trains GMM models of the objects given into the folder given (pickbench run --train-missing
  // does it with the simulator), called before the first trial when a planner lacks a model for
  // a target; empty: such objects are an InputError that names every one of them.
  std::function<void(const std::vector<MissingModel>&, const std::filesystem::path&)> train_missing;
};

// Success of one planner in one scenario, for one true shape of the target or "all".
struct SuccessCell {
  std::string planner, scenario, shape;
  int successes = 0, trials = 0;
  double rate = 0;                  // successes / trials (0 without trials)
  double ci_low = 0, ci_high = 1;   // 95 % Wilson interval
};

struct CampaignSummary {
  std::vector<nlohmann::json> records;  // every record of the run, in canonical order
  std::vector<SuccessCell> cells;       // planner x scenario x (each shape, "all")
  bool thresholds_passed = true;        // every scenario x planner met its min_success
  int trials_run = 0;                   // tasks run by this call (a resumed run skips the rest)
  int tasks_total = 0;                  // tasks of this shard
  double wall_s = 0;                    // wall time of this call
  double peak_worker_rss_mb = 0;        // highest peak resident memory of a worker
  // The cell for (planner, scenario, shape); throws InputError when there is none.
  const SuccessCell& Cell(const std::string& planner, const std::string& scenario,
                          const std::string& shape = "all") const;
};

// Runs the campaign in forked worker processes (see campaign.cc for why not threads): call it
// from a process whose other threads, if any, hold no locks the workers need (a plain
// GoogleTest case is fine); a user planner runs in the workers. Throws InputError for bad input
// (a bad suite or scenario, an unknown planner, no backend, a results folder that holds
// another run) and IoError when the results cannot be written.
CampaignSummary RunCampaign(const CampaignOptions& options);

// Combines the results folders of the shards of one run (trials.jsonl, images, run.json)
// into `out`, in canonical order, and writes the summaries and reports there. Throws
// InputError when the folders do not belong to one run or a trial appears twice.
CampaignSummary MergeCampaigns(const std::vector<std::filesystem::path>& dirs,
                               const std::filesystem::path& out, bool write_reports = true);

// The number of tasks (trials, declutter rounds) of the whole run over all shards, after the
// same checks RunCampaign makes of the suites, scenarios, planners, trained models (never
// training them) and options (InputError).
int CampaignTaskCount(const CampaignOptions& options);

// How far the results folder of one shard (`pickbench run --shard I/N --out DIR`) is: its
// tasks, from its run.json, and how many of them trials.jsonl holds complete, as --resume
// counts them (whole declutter rounds, no `error` record: those run again). Throws InputError
// when `dir` holds no run.json or records of another run.
struct ShardProgress {
  int index = 1, count = 1;  // shard I of N
  int tasks = 0;             // the shard's tasks
  int complete = 0;          // of them complete
  bool done() const { return complete == tasks; }
};
ShardProgress ReadShardProgress(const std::filesystem::path& dir);

// scenarios/default_suite.yaml of the source tree.
std::filesystem::path DefaultSuitePath();

// Loads a scenario for a run: the file, with the run's cell file (when given) in place of the
// scenario's own `cell:`.
Scenario LoadScenarioForRun(const std::filesystem::path& file, const std::filesystem::path& cell);

// The fields of a record that do not depend on the machine or the run's timing (everything
// but `timings`), for comparing runs.
nlohmann::json WithoutTimings(const nlohmann::json& record);

}  // namespace pb
