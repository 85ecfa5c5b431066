#include "pipeline/campaign/campaign.h"

#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <thread>

#include "pipeline/campaign/model_check.h"
#include "pipeline/campaign/records.h"
#include "pipeline/campaign/run_checks.h"
#include "pipeline/campaign/worker_guard.h"
#include "pipeline/core/check.h"
#include "pipeline/core/clock.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/folder_lock.h"
#include "pipeline/core/json_input.h"
#include "pipeline/results/report_html.h"
#include "pipeline/results/results.h"

namespace pb {

std::filesystem::path DefaultSuitePath() {
  return std::filesystem::path(PICKBENCH_MODELS_DIR).parent_path() / "scenarios" / "default_suite.yaml";
}

Scenario LoadScenarioForRun(const std::filesystem::path& file, const std::filesystem::path& cell) {
  return LoadScenario(file, cell);
}

nlohmann::json WithoutTimings(const nlohmann::json& record) {
  nlohmann::json j = record;
  j.erase("timings");
  return j;
}

const SuccessCell& CampaignSummary::Cell(const std::string& planner, const std::string& scenario,
                                         const std::string& shape) const {
  for (const auto& c : cells)
    if (c.planner == planner && c.scenario == scenario && c.shape == shape) return c;
  std::string have;
  for (const auto& c : cells) have += (have.empty() ? "" : ", ") + c.planner + "/" + c.scenario + "/" + c.shape;
  throw InputError("no trials of planner '" + planner + "' in scenario '" + scenario + "' with shape '" +
                   shape + "' (have: " + (have.empty() ? "none" : have) + ")");
}

namespace {

// ---- The plan of a run: scenarios, planners, tasks ----

struct PlanScenario {
  std::filesystem::path file;
  Scenario scenario;
  int trials = 0;
  std::optional<double> min_success;
  TaskTimeLimit limit;  // the watchdog's, per task
};

// One unit of work: a plain trial or a whole declutter round.
struct Task {
  int scenario = 0, planner = 0, trial = 0;
  std::uint64_t seed = 0;
};

struct Plan {
  std::vector<PlanScenario> scenarios;
  std::vector<std::string> planners;
  std::uint64_t seed = 1;
  std::vector<Task> tasks;  // this shard's, in canonical order
  int tasks_all_shards = 0;
  nlohmann::json identity;  // what makes two runs the same run (run.json minus shard, versions)
  std::vector<std::filesystem::path> trained_model_dirs;  // --train-missing: models this run trained
};

std::string RelativeIfPossible(const std::filesystem::path& p) {
  std::error_code ec;
  const auto rel = std::filesystem::relative(p, std::filesystem::current_path(), ec);
  if (ec || rel.empty() || rel.string().rfind("..", 0) == 0) return p.lexically_normal().string();
  return rel.string();
}

Plan MakePlan(const CampaignOptions& opt) {
  if (!opt.backend) throw InputError("no backend given (CampaignOptions::backend, e.g. MakeSimBackend())");
  if (opt.shard_count < 1 || opt.shard_index < 1 || opt.shard_index > opt.shard_count)
    throw InputError("--shard " + std::to_string(opt.shard_index) + "/" + std::to_string(opt.shard_count) +
                     ": must be I/N with 1 <= I <= N");
  if (opt.trials && *opt.trials < 1) throw InputError("--trials must be >= 1, got " + std::to_string(*opt.trials));
  if (!(opt.trial_timeout >= 0 && opt.trial_timeout < 1e7))
    throw InputError("--trial-timeout must be >= 0 s (0: from the scenario), got " + std::to_string(opt.trial_timeout));
  if (opt.min_success && !(*opt.min_success >= 0 && *opt.min_success <= 1))
    throw InputError("--min-success must be in [0, 1], got " + std::to_string(*opt.min_success));
  Plan plan;
  std::vector<std::filesystem::path> inputs = opt.inputs;
  if (inputs.empty()) inputs.push_back(DefaultSuitePath());
  std::optional<std::uint64_t> suite_seed;
  std::optional<std::vector<std::string>> suite_planners;
  std::set<std::string> names;
  for (const auto& in : inputs) {
    if (!std::filesystem::is_regular_file(in)) throw InputError(in.string() + ": no such suite or scenario file");
    std::vector<PlanScenario> add;
    if (IsSuiteFile(in)) {
      const Suite suite = LoadSuite(in);
      if (!suite_seed) suite_seed = suite.seed;
      if (!suite_planners) suite_planners = suite.planners;
      for (const auto& e : suite.scenarios)
        add.push_back({e.file, Scenario{}, e.trials.value_or(suite.trials),
                       e.min_success ? e.min_success : suite.min_success, TaskTimeLimit{}});
    } else {
      add.push_back({in, Scenario{}, Suite{}.trials, std::nullopt, TaskTimeLimit{}});
    }
    for (auto& s : add) {
      // Only read and checked here: the scene is built in the workers, where a crash costs one
      // trial, not the run.
      s.scenario = LoadScenarioForRun(s.file, opt.cell);
      if (!names.insert(s.scenario.name).second)
        throw InputError(s.file.string() + ": a scenario named '" + s.scenario.name +
                         "' is already in this run (scenario names must be unique)");
      s.limit = TaskTimeLimitFor(s.scenario, TrialConfigFor(s.scenario).pick, opt.trial_timeout);
      // A plain trial with --perturb runs its draws in the same task: each gets the budget.
      if (opt.perturb && !s.scenario.campaign.declutter && opt.trial_timeout <= 0) {
        s.limit.sim_budget_s *= 1 + opt.perturb->draws;
        s.limit.wall_s = std::max(kWatchdogFloor, kWatchdogFactor * s.limit.sim_budget_s);
      }
      if (opt.trials) s.trials = *opt.trials;
      if (opt.min_success) s.min_success = opt.min_success;
      plan.scenarios.push_back(std::move(s));
    }
  }
  plan.seed = opt.seed.value_or(suite_seed.value_or(1));
  if (opt.user_planner) {
    if (opt.user_planner_name.empty()) throw InputError("user_planner_name must not be empty");
    plan.planners = {opt.user_planner_name};
  } else {
    plan.planners = !opt.planners.empty() ? opt.planners
                                          : suite_planners.value_or(std::vector<std::string>{"oracle"});
    std::set<std::string> seen;
    for (const auto& p : plan.planners) {
      CheckPlannerName(p, opt.backend->has_truth());
      if (!seen.insert(p).second) throw InputError("planner '" + p + "' given twice");
    }
  }
  CheckDetectorName(opt.detector, opt.backend->has_truth());

  // Canonical order: scenario, planner, trial. Shard I of N takes every N-th task starting
  // at I - 1, so each shard gets a share of every scenario.
  int k = 0;
  nlohmann::json scen = nlohmann::json::array();
  for (int s = 0; s < static_cast<int>(plan.scenarios.size()); ++s) {
    const PlanScenario& ps = plan.scenarios[s];
    const Scenario& sc = ps.scenario;
    scen.push_back({{"name", sc.name},
                    {"file", RelativeIfPossible(ps.file)},
                    {"trials", ps.trials},
                    {"declutter", sc.campaign.declutter},
                    {"min_success", ps.min_success ? nlohmann::json(*ps.min_success) : nlohmann::json(nullptr)}});
    for (int p = 0; p < static_cast<int>(plan.planners.size()); ++p)
      for (int t = 0; t < ps.trials; ++t, ++k)
        if (k % opt.shard_count == opt.shard_index - 1)
          plan.tasks.push_back({s, p, t, TrialSeed(plan.seed, sc.SeedName(), t)});
  }
  plan.tasks_all_shards = k;
  plan.identity = {{"seed", plan.seed}, {"planners", plan.planners}, {"scenarios", scen},
                   {"tasks_all_shards", k}, {"backend", opt.backend->name()}};
  if (opt.detector != "auto") plan.identity["detector"] = opt.detector;
  if (opt.perturb) plan.identity["perturb"] = ConfigToJson(*opt.perturb);
  if (!opt.cell.empty()) plan.identity["cell"] = RelativeIfPossible(opt.cell);
  return plan;
}

// Planners that need trained models: every object that can be a target must have one (trained on
// that very object), else all of them are named at once, or trained first (opt.train_missing).
std::vector<std::filesystem::path> PrepareModels(const Plan& plan, const CampaignOptions& opt) {
  std::vector<Scenario> scenarios;
  for (const auto& ps : plan.scenarios) scenarios.push_back(ps.scenario);
  // A resumed run finds what it trained before in <out>/models.
  std::vector<std::filesystem::path> trained;
  std::error_code ec;
  if (!opt.out.empty() && std::filesystem::is_directory(opt.out / "models", ec)) trained = {opt.out / "models"};
  for (const std::string& planner : plan.planners) {
    if (!PlannerNeedsGmmModels(planner)) continue;
    std::vector<MissingModel> missing = FindMissingModels(scenarios, trained, opt.model_dirs);
    if (missing.empty()) continue;
    if (!opt.train_missing) throw InputError(DescribeMissingModels(missing, planner));
    const std::filesystem::path dir =
        opt.out.empty() ? std::filesystem::temp_directory_path() / ("pickbench_models_" + std::to_string(getpid()))
                        : opt.out / "models";
    opt.train_missing(missing, dir);
    trained = {dir};
    missing = FindMissingModels(scenarios, trained, opt.model_dirs);
    if (!missing.empty()) throw InputError("after training: " + DescribeMissingModels(missing, planner));
  }
  return trained;
}

// ---- Records ----

RecordContext ContextOf(const PlanScenario& ps, const std::string& planner, bool last_in_round,
                        const std::optional<std::string>& image, const Backend& backend) {
  RecordContext c;
  c.scenario_file = RelativeIfPossible(ps.file);
  c.planner = planner;
  c.declutter = ps.scenario.campaign.declutter;
  c.clutter = ps.scenario.objects.size() > 1;
  c.last_in_round = last_in_round;
  c.image = image;
  c.versions = backend.Versions();
  return c;
}

// A task that ended without a trial result: `error` (the worker died or threw) or `timeout`
// (the watchdog killed it).
nlohmann::json ErrorRecord(const Plan& plan, const Task& task, const std::string& message, const Backend& backend,
                           const std::string& outcome = "error") {
  const PlanScenario& ps = plan.scenarios[task.scenario];
  const Scenario& sc = ps.scenario;
  TrialResult r;
  r.scenario = sc.name;
  r.trial = task.trial;
  r.seed = task.seed;
  r.planner = plan.planners[task.planner];
  r.backend = backend.name();
  r.objects_presented = r.objects_in_bin = static_cast<int>(sc.objects.size());
  r.target_shape = "unknown";
  r.outcome = outcome;
  r.stage = outcome == "timeout" ? "watchdog" : "";
  r.message = message;
  if (sc.campaign.declutter) r.round_end = "error";
  return MakeTrialRecord(r, ContextOf(ps, r.planner, true, std::nullopt, backend));
}

struct TaskRunner {
  const Plan& plan;
  const CampaignOptions& opt;
  std::unique_ptr<BackendInstance> instance;
  int instance_scenario = -1;

  std::vector<nlohmann::json> Run(const Task& task) {
    const PlanScenario& ps = plan.scenarios[task.scenario];
    if (instance_scenario != task.scenario) {
      instance.reset();  // one scene (and OSMesa context) at a time per worker
      instance_scenario = -1;
      instance = opt.backend->Open(ps.scenario);
      instance_scenario = task.scenario;
    }
    const Scenario& sc = ps.scenario;
    const std::string& planner = plan.planners[task.planner];
    TrialConfig cfg = TrialConfigFor(sc);
    cfg.planner = planner;
    if (opt.user_planner) cfg.make_planner = opt.user_planner;
    cfg.detector = opt.detector;
    cfg.box_file = opt.box_file;
    cfg.model_dirs = ModelDirsFor(sc, plan.trained_model_dirs, opt.model_dirs);
    cfg.record = opt.write_images && !opt.out.empty();
    std::vector<TrialResult> results;
    if (sc.campaign.declutter) results = RunDeclutterRound(*instance, sc, task.seed, cfg, task.trial);
    else results.push_back(RunTrial(*instance, sc, task.seed, cfg, task.trial));
    // Perturbed draws of a plain trial, each on its own scene (one rendering context at a
    // time per worker, so the nominal instance is closed first and opened again next task).
    const GripperSpec gripper = instance->cell().gripper;  // for the images, after the reset below
    std::optional<nlohmann::json> perturbation;
    if (opt.perturb && !sc.campaign.declutter) {
      instance.reset();
      instance_scenario = -1;
      std::vector<std::string> outcomes;
      for (int d = 1; d <= opt.perturb->draws; ++d) {
        const Scenario perturbed = PerturbScenario(sc, *opt.perturb, task.seed, d);
        std::unique_ptr<BackendInstance> draw = opt.backend->Open(perturbed);
        outcomes.push_back(RunTrial(*draw, perturbed, task.seed, cfg, task.trial).outcome);
      }
      perturbation = PerturbationRecord(outcomes);
    }
    std::vector<nlohmann::json> records;
    for (std::size_t i = 0; i < results.size(); ++i) {
      TrialResult& r = results[i];
      r.backend = opt.backend->name();
      std::optional<std::string> image;
      if (!r.frame.rgb.empty() && opt.write_images && !opt.out.empty()) {
        image = TrialImagePath(sc.name, planner, r.trial, r.pick, sc.campaign.declutter);
        WriteTrialImage(r, gripper, opt.out / *image);
      }
      RecordContext context = ContextOf(ps, planner, i + 1 == results.size(), image, *opt.backend);
      if (opt.write_images && !opt.out.empty())
        WriteTrialRecordings(r, opt.out, TrialImagePath(sc.name, planner, r.trial, r.pick, sc.campaign.declutter), context);
      records.push_back(MakeTrialRecord(r, context));
      if (perturbation) records.back()["perturbation"] = *perturbation;
    }
    return records;
  }
};

// ---- Worker processes ----
//
// Trials run in forked worker processes, not threads. MuJoCo 2.2's renderer keeps the OpenGL
// entry points it loads in process-wide globals (mjGlad), Mesa's OSMesa/llvmpipe state is
// per process, and the MuJoCo warning and error handlers are process-wide too; threads would
// share all of these. A process per worker keeps each worker's MuJoCo data, OSMesa context
// and handlers its own, a crash or a hang in one trial kills one worker and not the run (the
// trial is recorded as `error` and a new worker starts), and the kernel reports each worker's
// peak memory. Workers are forked before any rendering context exists in the parent; the
// compiled scenes are shared copy-on-write. The parent alone writes trials.jsonl.

// Messages from a worker: one byte of type, a 4-byte length, the payload.
// 'R': a JSON array of the task's records; 'I': bad input (the run stops, exit 2); 'E': the
// results cannot be written (the run stops, exit 1).
bool WriteAll(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

bool SendMessage(int fd, char type, const std::string& payload) {
  const std::uint32_t len = static_cast<std::uint32_t>(payload.size());
  std::string frame(1, type);
  frame.append(reinterpret_cast<const char*>(&len), 4);
  frame += payload;
  return WriteAll(fd, frame.data(), frame.size());
}

[[noreturn]] void WorkerMain(int task_fd, int result_fd, const Plan& plan, const CampaignOptions& opt) {
  prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlive the parent (kill -9 of the run)
  CloseFolderLocksAfterFork();       // the parent alone holds --out: a kill -9 of it frees it
  signal(SIGPIPE, SIG_DFL);
  // llvmpipe starts one render thread per core in every context; with one worker per core
  // that oversubscribes the machine. One thread per worker, unless the user set it. (Also
  // keeps rendering the same for any --jobs.)
  setenv("LP_NUM_THREADS", "1", 0);
  if (opt.worker_memory_mb > 0) {  // worker_guard.h: a runaway trial fails its allocation
    const rlim_t bytes = static_cast<rlim_t>(opt.worker_memory_mb) << 20;
    const rlimit limit{bytes, bytes};
    if (setrlimit(RLIMIT_DATA, &limit) != 0)
      std::fprintf(stderr, "warning: worker %d: cannot set its memory limit: %s\n", getpid(), std::strerror(errno));
  }
  TaskRunner runner{plan, opt, nullptr, -1};
  int code = 0;
  while (true) {
    std::int32_t index = -1;
    std::size_t got = 0;
    while (got < 4) {
      const ssize_t n = ::read(task_fd, reinterpret_cast<char*>(&index) + got, 4 - got);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      got += static_cast<std::size_t>(n);
    }
    if (got < 4) break;  // the parent closed the pipe: no more tasks
    const Task& task = plan.tasks.at(static_cast<std::size_t>(index));
    std::string payload;
    char type = 'R';
    try {
      payload = nlohmann::json(runner.Run(task)).dump();
    } catch (const InputError& e) {
      type = 'I';
      const Scenario& sc = plan.scenarios[task.scenario].scenario;
      payload = std::string(e.what()) + " (scenario '" + sc.name + "', trial " + std::to_string(task.trial) +
                ", seed " + std::to_string(task.seed) + ")";
    } catch (const IoError& e) {
      type = 'E';  // the results cannot be written: the run stops (exit 1)
      payload = e.what();
    } catch (const std::bad_alloc&) {
      payload = nlohmann::json::array({ErrorRecord(plan, task,
                                                   "out of memory: the trial needed more than the worker's limit of " +
                                                       std::to_string(opt.worker_memory_mb) + " MB (--worker-memory)",
                                                   *opt.backend)})
                    .dump();
    } catch (const std::exception& e) {
      payload = nlohmann::json::array({ErrorRecord(plan, task, std::string("internal error: ") + e.what(), *opt.backend)}).dump();
    }
    if (!SendMessage(result_fd, type, payload)) {
      code = 1;
      break;
    }
  }
  std::fflush(nullptr);
  _exit(code);
}

// The tasks left to hand out. A worker gets a task of the scene it ran last (the same scenario
// and trial, so the same seed, with another planner) while one is left, otherwise the next in
// canonical order: each scene is then prepared once per worker whatever --jobs (the sim
// backend keeps its last settled scene, sim/sim_backend.cc), not once per planner. Which
// worker runs a task does not change its record.
class TaskQueue {
 public:
  TaskQueue(const Plan& plan, std::vector<int> todo) : plan_(plan), todo_(std::move(todo)), taken_(todo_.size()) {
    for (std::size_t k = 0; k < todo_.size(); ++k) siblings_[SceneOf(todo_[k])].push_back(k);
  }
  bool empty() const { return left_ == 0; }
  // The next task for a worker whose last task was `last` (-1: none).
  int Take(int last) {
    if (last >= 0)
      if (auto it = siblings_.find(SceneOf(last)); it != siblings_.end()) {
        auto& pending = it->second;
        while (!pending.empty() && taken_[pending.front()]) pending.pop_front();
        if (!pending.empty()) return TakeAt(pending.front());
      }
    while (taken_[cursor_]) ++cursor_;
    return TakeAt(cursor_);
  }

 private:
  std::pair<int, int> SceneOf(int task) const { return {plan_.tasks[task].scenario, plan_.tasks[task].trial}; }
  int TakeAt(std::size_t k) {
    taken_[k] = true;
    --left_;
    return todo_[k];
  }
  const Plan& plan_;
  std::vector<int> todo_;
  std::vector<bool> taken_;
  std::map<std::pair<int, int>, std::deque<std::size_t>> siblings_;
  std::size_t cursor_ = 0, left_ = todo_.size();
};

struct Worker {
  pid_t pid = -1;
  int task_fd = -1, result_fd = -1;
  int task = -1;  // index into plan.tasks being run, -1 when idle
  int last_task = -1;  // the task it ran before (TaskQueue: the same scene next)
  double started = 0, deadline = 0;  // wall clock: when the task was handed out, the watchdog's limit
  std::string buffer;
  bool alive() const { return pid > 0; }
};

Worker SpawnWorker(const Plan& plan, const CampaignOptions& opt, const std::deque<Worker>& others) {
  int to_child[2], from_child[2];
  PB_CHECK(pipe2(to_child, O_CLOEXEC) == 0 && pipe2(from_child, O_CLOEXEC) == 0, "pipe: " << std::strerror(errno));
  std::fflush(nullptr);
  const pid_t pid = fork();
  PB_CHECK(pid >= 0, "fork: " << std::strerror(errno));
  if (pid == 0) {
    ::close(to_child[1]);
    ::close(from_child[0]);
    for (const Worker& w : others) {  // the other workers' pipes are not this one's
      if (w.task_fd >= 0) ::close(w.task_fd);
      if (w.result_fd >= 0) ::close(w.result_fd);
    }
    WorkerMain(to_child[0], from_child[1], plan, opt);
  }
  ::close(to_child[0]);
  ::close(from_child[1]);
  Worker w;
  w.pid = pid;
  w.task_fd = to_child[1];
  w.result_fd = from_child[0];
  return w;
}

// ---- trials.jsonl ----

struct TaskKey {
  std::string scenario, planner;
  int trial = 0;
  auto operator<=>(const TaskKey&) const = default;
};

TaskKey KeyOf(const nlohmann::json& r) {
  return {r.at("scenario").get<std::string>(), r.at("planner").get<std::string>(), r.at("trial").get<int>()};
}

void AppendLines(int fd, const std::vector<nlohmann::json>& records, const std::filesystem::path& file) {
  std::string text;
  for (const auto& r : records) text += r.dump() + "\n";
  // One write per task (a declutter round's picks together), then to the disk: a crash leaves
  // whole tasks and at most one torn last line, which --resume drops.
  AppendAndSync(fd, file, text);
}

std::string JsonlText(const std::vector<nlohmann::json>& records) {
  std::string text;
  for (const auto& r : records) text += r.dump() + "\n";
  return text;
}

// Canonical order: the plan's scenario order, then planner order, then trial, then pick.
void SortCanonical(std::vector<nlohmann::json>& records, const nlohmann::json& identity) {
  std::map<std::string, int> s_rank, p_rank;
  for (const auto& s : identity.at("scenarios")) s_rank.emplace(s.at("name").get<std::string>(), static_cast<int>(s_rank.size()));
  for (const auto& p : identity.at("planners")) p_rank.emplace(p.get<std::string>(), static_cast<int>(p_rank.size()));
  auto key = [&](const nlohmann::json& r) {
    return std::tuple(s_rank.at(r.at("scenario").get<std::string>()), p_rank.at(r.at("planner").get<std::string>()),
                      r.at("trial").get<int>(), r.value("pick", 0));
  };
  std::stable_sort(records.begin(), records.end(),
                   [&](const nlohmann::json& a, const nlohmann::json& b) { return key(a) < key(b); });
}

// The complete tasks among `records` (a declutter round is complete when its last pick is
// there and no pick is missing); records of incomplete tasks are dropped.
std::map<TaskKey, std::vector<nlohmann::json>> CompleteTasks(const std::vector<nlohmann::json>& records,
                                                             const std::filesystem::path& file) {
  std::map<TaskKey, std::vector<nlohmann::json>> by_task;
  for (const auto& r : records) {
    if (!r.is_object() || !r.contains("scenario") || !r.contains("planner") || !r.contains("trial"))
      throw InputError(file.string() + ": a record without scenario, planner or trial: " + r.dump().substr(0, 200));
    by_task[KeyOf(r)].push_back(r);
  }
  for (auto it = by_task.begin(); it != by_task.end();) {
    auto& recs = it->second;
    std::sort(recs.begin(), recs.end(), [](const auto& a, const auto& b) { return a.value("pick", 0) < b.value("pick", 0); });
    bool complete = recs.back().value("last_in_round", true);
    for (std::size_t i = 0; i < recs.size() && complete; ++i) complete = recs[i].value("pick", 0) == static_cast<int>(i);
    it = complete ? std::next(it) : by_task.erase(it);
  }
  return by_task;
}

// Tasks with an `error` record (the worker died, or an internal error) are run again by
// --resume: they have no result to keep.
void DropErrorTasks(std::map<TaskKey, std::vector<nlohmann::json>>& tasks) {
  std::erase_if(tasks, [](const auto& task) {
    for (const auto& r : task.second)
      if (r.value("outcome", "") == "error") return true;
    return false;
  });
}

// Copies a record's image from a shard's folder into the merged one; both paths confined to
// their folders (run_checks.h). A missing image is skipped, as it is in the shard.
void CopyTrialImage(const std::filesystem::path& from_dir, const std::filesystem::path& to_dir, const std::string& image) {
  const std::filesystem::path from = ConfinedPath(from_dir, image, (from_dir / "trials.jsonl").string());
  const std::filesystem::path to = ConfinedPath(to_dir, image, (from_dir / "trials.jsonl").string());
  if (InputFileProblem(from) == "no such file") return;
  const std::string bytes = ReadInputFile(from, "trial image");
  CreateDirectories(to.parent_path());
  WriteFileAtomically(to, bytes, false);
}

nlohmann::json ReadRunJson(const std::filesystem::path& dir) {
  const auto file = dir / "run.json";
  if (const std::string problem = InputFileProblem(file); !problem.empty())
    throw InputError(file.string() + ": " + problem + " (not a pickbench run folder?)");
  nlohmann::json j;
  try {
    j = ParseJsonInput(ReadInputFile(file, "run.json"), file.string());
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file.string() + ": not valid JSON: " + e.what());
  }
  CheckRunJson(j, file);
  return j;
}

SuccessThresholds ThresholdsOf(const nlohmann::json& identity) {
  SuccessThresholds t;
  for (const auto& s : identity.at("scenarios"))
    if (!s.at("min_success").is_null()) t.per_scenario[s.at("name").get<std::string>()] = s.at("min_success").get<double>();
  return t;
}

// Per planner x scenario x (shape, all), from the records' plain trials and declutter picks.
std::vector<SuccessCell> MakeCells(const std::vector<nlohmann::json>& records) {
  std::map<std::tuple<std::string, std::string, std::string>, std::pair<int, int>> counts;
  std::vector<std::tuple<std::string, std::string, std::string>> order;
  for (const auto& r : records) {
    const std::string planner = r.at("planner"), scenario = r.at("scenario");
    const bool ok = r.at("outcome") == "success";
    for (const std::string& shape : {std::string("all"), r.value("target_shape", std::string("unknown"))}) {
      auto key = std::tuple(planner, scenario, shape);
      auto [it, fresh] = counts.try_emplace(key, 0, 0);
      if (fresh) order.push_back(key);
      it->second.first += ok;
      it->second.second += 1;
    }
  }
  std::vector<SuccessCell> cells;
  for (const auto& key : order) {
    const auto [s, n] = counts.at(key);
    const Rate rate = MakeRate(s, n);
    cells.push_back({std::get<0>(key), std::get<1>(key), std::get<2>(key), s, n, rate.rate, rate.ci.low, rate.ci.high});
  }
  return cells;
}

// summary.json, summary.md, junit.xml, report.html; returns whether every threshold passed.
bool WriteReports(const std::vector<nlohmann::json>& records, const SuccessThresholds& thresholds,
                  const std::filesystem::path& out, bool write_files) {
  if (write_files) return WriteResults(records, thresholds, out);
  return Summarize(records, thresholds).all_passed;
}

// ---- Progress ----

class Progress {
 public:
  Progress(bool enabled, int total, int already) : enabled_(enabled), total_(total), done_(already) {
    tty_ = enabled && isatty(fileno(stderr));
    t0_ = WallSeconds();
  }
  bool tty() const { return tty_; }
  void Task(const std::vector<nlohmann::json>& records) {
    ++done_;
    ++run_;
    for (const auto& r : records) successes_ += r.value("outcome", "") == "success", picks_ += 1;
    if (!enabled_) return;
    const double el = WallSeconds() - t0_;
    const double per_min = 60.0 * run_ / std::max(el, 1e-9);
    const double eta = (total_ - done_) * el / std::max(run_, 1);
    const nlohmann::json& r = records.front();
    if (tty_) {
      std::fprintf(stderr, "\r%d/%d done, %d of %d picks succeeded, %.1f trials/min, %s left   ", done_, total_,
                   successes_, picks_, per_min, Clock(eta).c_str());
      if (done_ == total_) std::fprintf(stderr, "\n");
    } else {
      std::string what = r.value("outcome", "");
      if (records.size() > 1 || r.value("declutter", false)) {
        int ok = 0;
        for (const auto& x : records) ok += x.value("outcome", "") == "success";
        what = std::to_string(records.size()) + " picks, " + std::to_string(ok) + " succeeded (" +
               records.back().value("round_end", std::string("?")) + ")";
      }
      std::fprintf(stderr, "[%d/%d] %s %s trial %d: %s; %.1f trials/min, %s left\n", done_, total_,
                   r.value("scenario", "").c_str(), r.value("planner", "").c_str(), r.value("trial", 0),
                   what.c_str(), per_min, Clock(eta).c_str());
    }
    std::fflush(stderr);
  }

 private:
  static std::string Clock(double s) {
    char b[32];
    const int t = static_cast<int>(std::lround(s));
    std::snprintf(b, sizeof b, "%d:%02d", t / 60, t % 60);
    return b;
  }
  bool enabled_, tty_ = false;
  int total_, done_, run_ = 0, successes_ = 0, picks_ = 0;
  double t0_ = 0;
};

}  // namespace

CampaignSummary RunCampaign(const CampaignOptions& opt) {
  const double wall0 = WallSeconds();

  Plan plan = MakePlan(opt);
  // Every target's model before the first trial (pipeline/campaign/model_check.h).
  if (!opt.user_planner) plan.trained_model_dirs = PrepareModels(plan, opt);
  CampaignSummary out;
  out.tasks_total = static_cast<int>(plan.tasks.size());

  // What is done already (--resume), and the run's identity in run.json.
  nlohmann::json run_json = plan.identity;
  run_json["shard"] = {{"index", opt.shard_index}, {"count", opt.shard_count}};
  run_json["pickbench_version"] = PickbenchVersion();
  const nlohmann::json versions = opt.backend->Versions();
  for (const auto& [k, v] : versions.items()) run_json[k] = v;
  std::map<TaskKey, std::vector<nlohmann::json>> done;
  const std::filesystem::path jsonl = opt.out / "trials.jsonl";
  int jsonl_fd = -1;
  std::optional<FolderLock> lock;  // no second run writes into a live one
  if (!opt.out.empty()) {
    PrepareOutputFolder(opt.out, "--out");
    lock.emplace(opt.out);
    const bool exists = std::filesystem::exists(jsonl);
    if (exists && !opt.resume)
      throw InputError(jsonl.string() + " exists: continue that run with --resume, or choose a fresh --out");
    if (exists) {
      const nlohmann::json before = ReadRunJson(opt.out);
      nlohmann::json a = before, b = run_json;
      for (auto* j : {&a, &b})
        for (const char* k : {"pickbench_version", "mujoco_version"}) j->erase(k);  // a new build may resume
      if (a != b)
        throw InputError(opt.out.string() + " holds a different run (run.json: " + before.dump() +
                         "); --resume needs the same suites, planners, trials, seed, thresholds and shard");
      const JsonlRead read = ReadTrialsJsonl(jsonl, true);
      CheckRecordsAgainstRun(read.records, read.line_numbers, jsonl, run_json);
      done = CompleteTasks(read.records, jsonl);
      DropErrorTasks(done);  // a worker that died is tried again
      std::set<TaskKey> planned;
      std::map<TaskKey, std::uint64_t> seeds;
      for (const Task& t : plan.tasks) {
        const TaskKey key{plan.scenarios[t.scenario].scenario.name, plan.planners[t.planner], t.trial};
        planned.insert(key);
        seeds[key] = t.seed;
      }
      for (const auto& [key, recs] : done)
        if (!planned.count(key) || recs.front().value("seed", std::uint64_t{0}) != seeds[key])
          throw InputError(jsonl.string() + ": holds trial " + std::to_string(key.trial) + " of '" + key.scenario +
                           "' / '" + key.planner + "' that is not part of this run (or has another seed)");
      // Rewrite the file with the complete tasks only (a torn line or a partial round gone).
      std::vector<nlohmann::json> keep;
      for (const auto& [key, recs] : done) keep.insert(keep.end(), recs.begin(), recs.end());
      SortCanonical(keep, plan.identity);
      WriteFileAtomically(jsonl, JsonlText(keep));
    } else {
      WriteFileAtomically(jsonl, "");
    }
    WriteFileAtomically(opt.out / "run.json", run_json.dump(2) + "\n");
    jsonl_fd = ::open(jsonl.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
    if (jsonl_fd < 0) throw IoError(jsonl.string() + ": cannot open for appending: " + std::strerror(errno));
  }

  std::vector<int> todo;
  for (int i = 0; i < static_cast<int>(plan.tasks.size()); ++i) {
    const Task& t = plan.tasks[i];
    if (!done.count({plan.scenarios[t.scenario].scenario.name, plan.planners[t.planner], t.trial}))
      todo.push_back(i);
  }
  std::vector<nlohmann::json> records;
  for (const auto& [key, recs] : done) records.insert(records.end(), recs.begin(), recs.end());

  Progress progress(opt.progress, out.tasks_total, out.tasks_total - static_cast<int>(todo.size()));
  // The cores this process may run on (taskset, container CPU sets), not all of the machine's.
  int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (cpu_set_t set; sched_getaffinity(0, sizeof set, &set) == 0) cores = std::max(1, CPU_COUNT(&set));
  // The backend bounds the workers (the real cell has one arm: one worker).
  const int jobs = std::min({opt.jobs > 0 ? opt.jobs : cores, static_cast<int>(todo.size()),
                             std::max(1, opt.backend->max_parallel())});
  std::optional<std::string> input_error;   // a worker met bad input: the run stops, exit 2
  std::optional<std::string> io_error;      // a worker could not write: the run stops, exit 1
  long peak_rss_kb = 0;
  if (jobs > 0) {
    // The parent writes to workers that may have died: an error code, not a signal.
    struct sigaction ignore {}, previous{};
    ignore.sa_handler = SIG_IGN;
    sigaction(SIGPIPE, &ignore, &previous);
    std::deque<Worker> workers;  // references stay valid as workers are added
    TaskQueue queue(plan, todo);
    auto reap = [&](Worker& w) {
      int status = 0;
      rusage ru{};
      if (w.task_fd >= 0) ::close(w.task_fd);
      ::close(w.result_fd);
      const pid_t r = wait4(w.pid, &status, 0, &ru);
      if (r == w.pid) peak_rss_kb = std::max(peak_rss_kb, ru.ru_maxrss);
      w.pid = -1;
      w.task_fd = w.result_fd = -1;
      return status;
    };
    auto assign = [&](Worker& w) {
      if (queue.empty() || input_error || io_error) {
        if (w.task_fd >= 0) ::close(w.task_fd);  // EOF: the worker exits
        w.task_fd = -1;
        w.task = -1;
        return;
      }
      const std::int32_t index = queue.Take(w.last_task);
      w.task = w.last_task = index;
      w.started = WallSeconds();
      w.deadline = w.started + plan.scenarios[plan.tasks[index].scenario].limit.wall_s;
      if (!WriteAll(w.task_fd, &index, 4)) {}  // a dead worker is found when its pipe ends
    };
    // A task whose worker is gone gets its record, and a new worker goes on with the rest.
    auto lost = [&](int task, const std::string& outcome, const std::string& message) {
      const Task& t = plan.tasks[task];
      // Named on stderr whatever the progress display: the one trial this fault cost.
      std::fprintf(stderr, "%strial %d of '%s' / '%s' (seed %llu): %s: %s\n", progress.tty() ? "\n" : "", t.trial,
                   plan.scenarios[t.scenario].scenario.name.c_str(), plan.planners[t.planner].c_str(),
                   static_cast<unsigned long long>(t.seed), outcome.c_str(), message.c_str());
      const std::vector<nlohmann::json> recs{ErrorRecord(plan, t, message, *opt.backend, outcome)};
      if (jsonl_fd >= 0) AppendLines(jsonl_fd, recs, jsonl);
      progress.Task(recs);
      ++out.trials_run;
      records.insert(records.end(), recs.begin(), recs.end());
      if (!queue.empty()) {
        workers.push_back(SpawnWorker(plan, opt, workers));
        assign(workers.back());
      }
    };
    // Workers forked from a process that renders can hang in llvmpipe (worker_guard.h): said
    // once here, and in the message of every such worker's timeout.
    const std::string hazard = ForkHazard();
    if (!hazard.empty())
      std::fprintf(stderr,
                   "warning: %s; workers forked from it can hang in their first texture upload "
                   "(mjr_uploadTexture), and the watchdog then records their trials as timeout. Run the "
                   "campaign before anything renders in this process, or set LP_NUM_THREADS=0 before the "
                   "first render.\n",
                   hazard.c_str());
    try {
      for (int j = 0; j < jobs; ++j) workers.push_back(SpawnWorker(plan, opt, workers));
      for (Worker& w : workers) assign(w);
      while (true) {
        std::vector<pollfd> fds;
        std::vector<Worker*> by_fd;
        for (Worker& w : workers)
          if (w.alive()) fds.push_back({w.result_fd, POLLIN, 0}), by_fd.push_back(&w);
        if (fds.empty()) break;
        // Wake up for the earliest watchdog deadline of a busy worker.
        int timeout_ms = -1;
        for (const Worker& w : workers)
          if (w.alive() && w.task >= 0) {
            const double ms = std::clamp((w.deadline - WallSeconds()) * 1000.0 + 1.0, 0.0, 3.6e6);
            timeout_ms = timeout_ms < 0 ? static_cast<int>(ms) : std::min(timeout_ms, static_cast<int>(ms));
          }
        if (poll(fds.data(), fds.size(), timeout_ms) < 0) {
          if (errno == EINTR) continue;
          PB_CHECK(false, "poll: " << std::strerror(errno));
        }
        for (std::size_t f = 0; f < fds.size(); ++f) {
          if (!(fds[f].revents & (POLLIN | POLLHUP | POLLERR))) continue;
          Worker& w = *by_fd[f];
          char buf[65536];
          const ssize_t n = ::read(w.result_fd, buf, sizeof buf);
          if (n < 0 && errno == EINTR) continue;
          if (n > 0) {
            w.buffer.append(buf, static_cast<std::size_t>(n));
            while (w.buffer.size() >= 5) {
              std::uint32_t len = 0;
              std::memcpy(&len, w.buffer.data() + 1, 4);
              if (w.buffer.size() < 5 + len) break;
              const char type = w.buffer[0];
              const std::string payload = w.buffer.substr(5, len);
              w.buffer.erase(0, 5 + len);
              if (type == 'I') {
                if (!input_error) input_error = payload;
              } else if (type == 'E') {
                if (!io_error) io_error = payload;
              } else {
                std::vector<nlohmann::json> recs = nlohmann::json::parse(payload);
                if (jsonl_fd >= 0) AppendLines(jsonl_fd, recs, jsonl);
                progress.Task(recs);
                ++out.trials_run;
                records.insert(records.end(), recs.begin(), recs.end());
              }
              w.task = -1;
              assign(w);
            }
            continue;
          }
          // The worker's pipe ended: it finished, or it died during a task.
          const int task = w.task;
          const int status = reap(w);
          if (task >= 0 && !input_error && !io_error) {
            const std::string why = WIFSIGNALED(status) ? "killed by signal " + std::to_string(WTERMSIG(status)) + " (" +
                                                              strsignal(WTERMSIG(status)) + ")"
                                                        : "exited with status " + std::to_string(WEXITSTATUS(status));
            lost(task, "error", "worker process " + why);
          }
        }
        // The watchdog: a worker past its task's limit (stopped, deadlocked, looping) is killed.
        for (std::size_t i = 0; i < workers.size(); ++i) {
          Worker& w = workers[i];
          if (!w.alive() || w.task < 0 || WallSeconds() < w.deadline) continue;
          const int task = w.task;
          const double ran = WallSeconds() - w.started;
          kill(w.pid, SIGKILL);
          reap(w);
          const TaskTimeLimit& limit = plan.scenarios[plan.tasks[task].scenario].limit;
          char why[320];
          if (opt.trial_timeout > 0)
            std::snprintf(why, sizeof why, "the watchdog killed the worker after %.1f s of wall clock (--trial-timeout %.1f s)",
                          ran, limit.wall_s);
          else
            std::snprintf(why, sizeof why,
                          "the watchdog killed the worker after %.1f s of wall clock (limit %.0f s: %g x the "
                          "scenario's simulated time budget of %.0f s, at least %.0f s)",
                          ran, limit.wall_s, kWatchdogFactor, limit.sim_budget_s, kWatchdogFloor);
          std::string message = why;
          if (!hazard.empty())
            message += "; the worker was forked from a process with " + hazard.substr(hazard.find("has ") + 4) +
                       ", which can hang it in mjr_uploadTexture";
          if (!input_error && !io_error) lost(task, "timeout", message);
        }
      }
    } catch (...) {
      for (Worker& w : workers)
        if (w.alive()) kill(w.pid, SIGKILL), reap(w);
      if (jsonl_fd >= 0) ::close(jsonl_fd);
      sigaction(SIGPIPE, &previous, nullptr);
      throw;
    }
    sigaction(SIGPIPE, &previous, nullptr);
  }
  if (jsonl_fd >= 0) ::close(jsonl_fd);
  if (input_error) throw InputError(*input_error);
  if (io_error) throw IoError(*io_error);

  SortCanonical(records, plan.identity);
  SuccessThresholds thresholds = ThresholdsOf(plan.identity);
  if (!opt.out.empty()) {
    // The finished run in canonical order (the same file for any --jobs).
    WriteFileAtomically(jsonl, JsonlText(records));
  }
  out.thresholds_passed = WriteReports(records, thresholds, opt.out, opt.write_reports && !opt.out.empty());
  out.cells = MakeCells(records);
  out.records = std::move(records);
  out.peak_worker_rss_mb = peak_rss_kb / 1024.0;
  out.wall_s = WallSeconds() - wall0;
  return out;
}

int CampaignTaskCount(const CampaignOptions& options) {
  const Plan plan = MakePlan(options);
  // Every target's model, as RunCampaign checks it (only checked: nothing is trained here).
  if (!options.user_planner) {
    CampaignOptions check = options;
    check.train_missing = nullptr;
    PrepareModels(plan, check);
  }
  return plan.tasks_all_shards;
}

ShardProgress ReadShardProgress(const std::filesystem::path& dir) {
  const nlohmann::json run = ReadRunJson(dir);
  ShardProgress p;
  p.index = run.at("shard").at("index").get<int>();
  p.count = run.at("shard").at("count").get<int>();
  const int all = run.at("tasks_all_shards").get<int>();
  // Shard I takes the tasks k with k % N == I - 1 (MakePlan).
  p.tasks = all / p.count + (p.index - 1 < all % p.count ? 1 : 0);
  const auto file = dir / "trials.jsonl";
  if (InputFileProblem(file) == "no such file") return p;
  const JsonlRead read = ReadTrialsJsonl(file, true);
  CheckRecordsAgainstRun(read.records, read.line_numbers, file, run);
  auto done = CompleteTasks(read.records, file);
  DropErrorTasks(done);
  p.complete = static_cast<int>(done.size());
  return p;
}

CampaignSummary MergeCampaigns(const std::vector<std::filesystem::path>& dirs, const std::filesystem::path& out,
                               bool write_reports) {
  const double wall0 = WallSeconds();
  if (dirs.empty()) throw InputError("merge: no result folders given");
  std::optional<nlohmann::json> identity;
  std::map<TaskKey, std::vector<nlohmann::json>> tasks;
  std::map<TaskKey, std::filesystem::path> source;
  std::error_code ec;
  for (const auto& dir : dirs) {
    if (std::filesystem::equivalent(dir, out, ec))
      throw InputError("merge: --out " + out.string() + " is one of the folders merged");
    const nlohmann::json run = ReadRunJson(dir);
    nlohmann::json id = run;
    for (const char* k : {"shard", "pickbench_version", "mujoco_version"}) id.erase(k);
    if (!identity) identity = id;
    else if (*identity != id)
      throw InputError("merge: " + (dir / "run.json").string() + " is from another run than " +
                       (dirs.front() / "run.json").string() + " (suites, planners, trials, seed or thresholds differ)");
    const auto file = dir / "trials.jsonl";
    const JsonlRead read = ReadTrialsJsonl(file, false);
    CheckRecordsAgainstRun(read.records, read.line_numbers, file, run);
    for (auto& [key, recs] : CompleteTasks(read.records, file)) {
      if (tasks.count(key))
        throw InputError("merge: trial " + std::to_string(key.trial) + " of '" + key.scenario + "' / '" + key.planner +
                         "' is in both " + source[key].string() + " and " + dir.string());
      tasks[key] = recs;
      source[key] = dir;
    }
  }
  const int expected = identity->at("tasks_all_shards").get<int>();
  if (static_cast<int>(tasks.size()) != expected)
    throw InputError("merge: the folders hold " + std::to_string(tasks.size()) + " of the run's " +
                     std::to_string(expected) + " trials (a shard missing or unfinished? finish it with --resume)");
  PrepareOutputFolder(out, "merge --out");
  const FolderLock lock(out);
  std::vector<nlohmann::json> records;
  for (const auto& [key, recs] : tasks)
    for (const auto& r : recs) {
      records.push_back(r);
      for (const char* field : {"image", "strip_image", "after_image", "view"})
        if (r.contains(field) && r[field].is_string()) CopyTrialImage(source[key], out, r[field].get<std::string>());
    }
  SortCanonical(records, *identity);
  WriteFileAtomically(out / "trials.jsonl", JsonlText(records));
  nlohmann::json run_json = *identity;
  run_json["shard"] = {{"index", 1}, {"count", 1}};
  run_json["merged_from"] = nlohmann::json::array();
  for (const auto& d : dirs) run_json["merged_from"].push_back(d.string());
  run_json["pickbench_version"] = PickbenchVersion();
  WriteFileAtomically(out / "run.json", run_json.dump(2) + "\n");
  CampaignSummary s;
  s.thresholds_passed = WriteReports(records, ThresholdsOf(*identity), out, write_reports);
  s.cells = MakeCells(records);
  s.tasks_total = expected;
  s.records = std::move(records);
  s.wall_s = WallSeconds() - wall0;
  return s;
}

}  // namespace pb
