// pickbench slurm: a campaign as a Slurm job array (task I runs `pickbench run --shard I/N`
// into its own folder) and a merge job that waits for it; resubmitted, it runs only the shards
// that are not complete. pickbench slurm-status: how far the shards of such a folder are.
//
// The folder --out DIR holds:
//   slurm/job.json        what was asked (the run's arguments, N) and the job ids last submitted
//   slurm/array.sbatch    the array script, slurm/merge.sbatch the merge script
//   slurm/logs/           the jobs' output
//   shards/I/             the results of shard I (a `pickbench run` folder)
//   merged/               the merged results (`pickbench merge`)
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <nlohmann/json.hpp>

#include "pipeline/campaign/campaign.h"
#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/json_input.h"
#include "tools/commands.h"

namespace pb {
namespace {

struct SlurmOptions {
  std::vector<std::filesystem::path> inputs;
  int tasks = 0;
  std::filesystem::path out;
  std::string partition, time;
  int cpus = 1;
  bool submit = false;
  // Passed on to every `pickbench run` of the array.
  std::string planners, detector = "auto", perturb;
  std::filesystem::path cell, box_file;
  std::vector<std::filesystem::path> models;
  std::optional<int> trials;
  std::optional<std::string> seed;
  std::optional<double> min_success, trial_timeout;
  std::optional<int> draws;
};

// 'text' for a POSIX shell (a ' inside becomes '\'').
std::string ShellQuote(const std::string& text) {
  std::string out = "'";
  for (const char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::filesystem::path Absolute(const std::filesystem::path& p) { return std::filesystem::absolute(p).lexically_normal(); }

// The path of the executable named `name` on PATH, or empty.
std::filesystem::path FindOnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "";
  std::size_t start = 0;
  while (start <= dirs.size()) {
    const std::size_t colon = std::min(dirs.find(':', start), dirs.size());
    const std::filesystem::path dir = dirs.substr(start, colon - start);
    const auto candidate = (dir.empty() ? std::filesystem::path(".") : dir) / name;
    if (::access(candidate.c_str(), X_OK) == 0 && std::filesystem::is_regular_file(candidate)) return candidate;
    start = colon + 1;
  }
  return {};
}

struct Captured {
  int code = -1;
  std::string out;  // stdout; stderr goes to ours
};

// Runs argv (no shell) and captures its stdout. Throws IoError when it cannot start.
Captured RunCapture(const std::vector<std::string>& argv) {
  int fds[2];
  if (::pipe(fds) != 0) throw IoError("pipe: " + std::string(std::strerror(errno)));
  const pid_t pid = ::fork();
  if (pid < 0) throw IoError("fork: " + std::string(std::strerror(errno)));
  if (pid == 0) {
    ::dup2(fds[1], 1);
    ::close(fds[0]);
    ::close(fds[1]);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execvp(args[0], args.data());
    std::fprintf(stderr, "%s: cannot start: %s\n", argv[0].c_str(), std::strerror(errno));
    ::_exit(127);
  }
  ::close(fds[1]);
  Captured c;
  char buf[4096];
  for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) != 0;) {
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    c.out.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
  c.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return c;
}

// The job id printed by `sbatch --parsable` ("ID" or "ID;CLUSTER").
std::string ParseJobId(const std::string& text, const std::string& script) {
  std::string id = text.substr(0, text.find_first_of(";\n"));
  if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos)
    throw IoError("sbatch " + script + ": expected a job id from --parsable, got '" + text + "'");
  return id;
}

// "1,2,3,5" -> "1-3,5" (the indices sorted).
std::string ArrayList(const std::vector<int>& indices) {
  std::string out;
  for (std::size_t i = 0; i < indices.size();) {
    std::size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    out += (out.empty() ? "" : ",") + std::to_string(indices[i]);
    if (j > i) out += "-" + std::to_string(indices[j]);
    i = j + 1;
  }
  return out;
}

// A value written into an #SBATCH line: no blanks, quotes or control characters.
void CheckSbatchValue(const std::string& option, const std::string& value) {
  for (const char c : value)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || std::strchr("_.,:-+@", c)))
      throw InputError(option + " " + value + ": only letters, digits and _.,:-+@ are allowed");
}

nlohmann::json ReadJobJson(const std::filesystem::path& dir) {
  const auto file = dir / "slurm" / "job.json";
  if (const std::string problem = InputFileProblem(file); !problem.empty())
    throw InputError(file.string() + ": " + problem + " (not a folder written by pickbench slurm?)");
  const nlohmann::json j = ParseJsonInput(ReadInputFile(file, "job.json"), file.string());
  if (!j.is_object() || !j.contains("tasks") || !j["tasks"].is_number_integer() || j["tasks"].get<int>() < 1)
    throw InputError(file.string() + ": key 'tasks': expected an integer >= 1");
  return j;
}

// The shards of DIR (1..N) whose folder is not there or not complete, printing each one's state
// when `print`.
std::vector<int> IncompleteShards(const std::filesystem::path& dir, int count, bool print, int only = 0) {
  std::vector<int> incomplete;
  for (int i = 1; i <= count; ++i) {
    if (only && i != only) continue;
    const auto shard = dir / "shards" / std::to_string(i);
    if (InputFileProblem(shard / "run.json") == "no such file") {
      if (print) std::printf("shard %d/%d: not started\n", i, count);
      incomplete.push_back(i);
      continue;
    }
    const ShardProgress p = ReadShardProgress(shard);
    if (p.index != i || p.count != count)
      throw InputError((shard / "run.json").string() + ": is shard " + std::to_string(p.index) + "/" +
                       std::to_string(p.count) + ", expected " + std::to_string(i) + "/" + std::to_string(count));
    if (print) std::printf("shard %d/%d: %d of %d tasks complete\n", i, count, p.complete, p.tasks);
    if (!p.done()) incomplete.push_back(i);
  }
  return incomplete;
}

// Throws when a job submitted before for this folder is still queued or running (a second
// array would write into the same shard folders).
void CheckNoLiveJobs(const nlohmann::json& before, const std::filesystem::path& dir) {
  std::string ids;
  for (const char* k : {"array_job", "merge_job"})
    if (before.contains(k) && before[k].is_string()) ids += (ids.empty() ? "" : ",") + before[k].get<std::string>();
  if (ids.empty() || FindOnPath("squeue").empty()) return;
  const Captured q = RunCapture({"squeue", "--noheader", "--format=%i %T", "--jobs=" + ids,
                                "--states=PENDING,RUNNING,CONFIGURING,COMPLETING,SUSPENDED,REQUEUED,RESIZING"});
  // squeue exits 1 for job ids it no longer knows (ended and purged): nothing live.
  if (q.code == 0 && q.out.find_first_not_of(" \n") != std::string::npos)
    throw InputError(dir.string() + ": jobs of the last submission are still queued or running (squeue: " + q.out.substr(0, q.out.find_last_not_of(" \n") + 1) +
                     "); wait for them or scancel them, then submit again");
}

int RunSlurm(const SlurmOptions& o) {
  if (o.tasks < 1) throw InputError("--tasks " + std::to_string(o.tasks) + ": must be >= 1");
  if (o.out.empty()) throw InputError("--out: an empty folder name");
  if (!o.partition.empty()) CheckSbatchValue("--partition", o.partition);
  if (!o.time.empty()) CheckSbatchValue("--time", o.time);
  const std::filesystem::path sbatch = o.submit ? FindOnPath("sbatch") : std::filesystem::path();
  if (o.submit && sbatch.empty())
    throw InputError("--submit: sbatch is not on PATH (install Slurm's client commands, e.g. Debian's slurm-client, "
                     "or run without --submit and submit the scripts on a login node)");

  // The run every shard is a part of: checked here as pickbench run checks it, so that bad input
  // fails now and not in N queued tasks.
  CampaignOptions c;
  c.backend = MakeBackendByName("sim");
  c.cell = CellOption(o.cell);
  c.detector = o.detector;
  c.box_file = o.box_file;
  for (const auto& in : o.inputs) c.inputs.push_back(Absolute(in));
  if (c.inputs.empty()) c.inputs.push_back(DefaultSuitePath());
  c.planners = SplitComma(o.planners);
  c.trials = o.trials;
  for (const auto& m : o.models) c.model_dirs.push_back(Absolute(m));
  if (o.seed) c.seed = ParseSeedOption("--seed", *o.seed);
  c.min_success = o.min_success;
  if (o.trial_timeout) c.trial_timeout = *o.trial_timeout;
  if (!o.perturb.empty()) c.perturb = ParsePerturbation(o.perturb, o.draws.value_or(8));
  const int all = CampaignTaskCount(c);
  if (o.tasks > all)
    throw InputError("--tasks " + std::to_string(o.tasks) + ": the campaign has " + std::to_string(all) +
                     " trials, so at most --tasks " + std::to_string(all) + " (each array task runs at least one)");

  // `pickbench run` of every task, with absolute paths: the tasks start on other nodes, in the
  // folder this command ran in (shared storage), so the run's identity is the same as here.
  std::vector<std::string> run = {"run"};
  for (const auto& in : c.inputs) run.push_back(in.string());
  auto add = [&](const std::string& opt, const std::string& value) { run.push_back(opt), run.push_back(value); };
  if (!o.planners.empty()) add("--planner", o.planners);
  if (!c.cell.empty()) add("--cell", Absolute(c.cell).string());
  if (o.detector != "auto") add("--detector", o.detector);
  if (!o.box_file.empty()) add("--box-file", Absolute(o.box_file).string());
  for (const auto& m : c.model_dirs) add("--models", m.string());
  if (o.trials) add("--trials", std::to_string(*o.trials));
  if (o.seed) add("--seed", *o.seed);
  if (o.min_success) add("--min-success", nlohmann::json(*o.min_success).dump());
  if (o.trial_timeout) add("--trial-timeout", nlohmann::json(*o.trial_timeout).dump());
  if (!o.perturb.empty()) add("--perturb", o.perturb);
  if (o.draws) add("--draws", std::to_string(*o.draws));

  const std::filesystem::path dir = Absolute(o.out);
  const std::filesystem::path cwd = std::filesystem::current_path();
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe");
  // #SBATCH lines split at blanks, and --output expands %.
  for (const auto& [what, p] : {std::pair{"--out", dir}, std::pair{"the current folder", cwd}})
    if (p.string().find_first_of(" \t\n%") != std::string::npos)
      throw InputError(std::string(what) + " " + p.string() + ": Slurm's #SBATCH lines take no blanks or % in a path");
  nlohmann::json job = {{"tasks", o.tasks}, {"run", run}, {"chdir", cwd.string()}};

  // Resubmitted: the same campaign, nothing of it live, only the shards that are not complete.
  PrepareOutputFolder(dir, "--out");
  nlohmann::json before;
  if (InputFileProblem(dir / "slurm" / "job.json") != "no such file") {
    before = ReadJobJson(dir);
    nlohmann::json asked = before;
    for (const char* k : {"pickbench", "array_job", "merge_job", "array"}) asked.erase(k);
    if (asked != job)
      throw InputError(dir.string() + " holds another Slurm campaign (slurm/job.json: " + asked.dump() +
                       "); resubmit it with the same inputs, options and --tasks from " +
                       before.value("chdir", std::string("?")) + ", or choose a fresh --out");
    if (o.submit) CheckNoLiveJobs(before, dir);
  }
  const std::vector<int> todo = IncompleteShards(dir, o.tasks, false);
  for (const char* sub : {"slurm/logs", "shards"}) CreateDirectories(dir / sub);

  auto header = [&](const std::string& name) {
    std::string h = "#!/bin/bash\n";
    h += "#SBATCH --job-name=" + name + "\n";
    h += "#SBATCH --chdir=" + cwd.string() + "\n";
    h += "#SBATCH --ntasks=1\n";
    if (!o.partition.empty()) h += "#SBATCH --partition=" + o.partition + "\n";
    if (!o.time.empty()) h += "#SBATCH --time=" + o.time + "\n";
    return h;
  };
  const std::string n = std::to_string(o.tasks);
  std::string cmd;
  for (const auto& a : run) cmd += " " + ShellQuote(a);
  const std::string array_list = todo.empty() ? "" : ArrayList(todo);
  std::string array = header("pickbench-shards");
  array += "#SBATCH --array=" + (todo.empty() ? "1-" + n : array_list) + "\n";
  array += "#SBATCH --cpus-per-task=" + std::to_string(o.cpus) + "\n";
  array += "#SBATCH --output=" + (dir / "slurm/logs/shard-%a-job%A.out").string() + "\n";
  array += "# Written by `pickbench slurm`: array task I runs shard I/" + n +
           " of the campaign into shards/I (resuming what is there).\n";
  array += "set -u\nPICKBENCH=" + ShellQuote(exe.string()) + "\nOUT=" + ShellQuote(dir.string()) + "\n";
  array += "I=\"${SLURM_ARRAY_TASK_ID:?not started as a task of a Slurm array}\"\n";
  array += "\"$PICKBENCH\"" + cmd + " --shard \"$I/" + n + "\" --out \"$OUT/shards/$I\" --resume --jobs \"${SLURM_CPUS_PER_TASK:-1}\"\n";
  array += "rc=$?\n";
  array += "# Exit 1 is also a shard's share that missed a success threshold: the merged run judges\n"
           "# that; the task failed only when the shard is not complete.\n";
  array += "if [ \"$rc\" -eq 1 ] && \"$PICKBENCH\" slurm-status \"$OUT\" --shard \"$I\"; then rc=0; fi\n";
  array += "exit \"$rc\"\n";
  std::string merge = header("pickbench-merge");
  merge += "#SBATCH --cpus-per-task=1\n#SBATCH --kill-on-invalid-dep=yes\n";
  merge += "#SBATCH --output=" + (dir / "slurm/logs/merge-job%j.out").string() + "\n";
  merge += "# Written by `pickbench slurm`: merges the " + n + " shards into merged/ once the array ended well.\n";
  merge += "set -u\nOUT=" + ShellQuote(dir.string()) + "\n";
  merge += "exec " + ShellQuote(exe.string()) + " merge";
  for (int i = 1; i <= o.tasks; ++i) merge += " \"$OUT/shards/" + std::to_string(i) + "\"";
  merge += " --out \"$OUT/merged\"\n";
  const auto array_file = dir / "slurm/array.sbatch", merge_file = dir / "slurm/merge.sbatch";
  WriteFileAtomically(array_file, array);
  WriteFileAtomically(merge_file, merge);
  std::filesystem::permissions(array_file, std::filesystem::perms::owner_exec | std::filesystem::perms::group_exec,
                               std::filesystem::perm_options::add);
  std::filesystem::permissions(merge_file, std::filesystem::perms::owner_exec | std::filesystem::perms::group_exec,
                               std::filesystem::perm_options::add);
  job["pickbench"] = exe.string();
  job["array"] = array_list;

  // Before sbatch: a submission that fails half-way still leaves the folder's campaign named.
  WriteFileAtomically(dir / "slurm/job.json", job.dump(2) + "\n");
  if (!o.submit) {
    std::printf("wrote %s (shards %s of %d) and %s; submit them with\n", array_file.string().c_str(),
                todo.empty() ? "none" : array_list.c_str(), o.tasks, merge_file.string().c_str());
    if (todo.empty())
      std::printf("  sbatch %s\n", merge_file.string().c_str());
    else
      std::printf("  jid=$(sbatch --parsable %s) && sbatch --dependency=afterok:${jid%%%%;*} %s\n",
                  array_file.string().c_str(), merge_file.string().c_str());
    return kExitOk;
  }
  std::string array_id;
  if (!todo.empty()) {
    const Captured a = RunCapture({sbatch.string(), "--parsable", array_file.string()});
    if (a.code != 0) throw IoError("sbatch " + array_file.string() + ": exit " + std::to_string(a.code) + " (its message above)");
    array_id = ParseJobId(a.out, array_file.string());
    job["array_job"] = array_id;
  }
  std::vector<std::string> margs = {sbatch.string(), "--parsable"};
  if (!array_id.empty()) margs.push_back("--dependency=afterok:" + array_id);
  margs.push_back(merge_file.string());
  const Captured m = RunCapture(margs);
  if (m.code != 0) {
    WriteFileAtomically(dir / "slurm/job.json", job.dump(2) + "\n");  // the array's id, for squeue
    throw IoError("sbatch " + merge_file.string() + ": exit " + std::to_string(m.code) + " (its message above)");
  }
  const std::string merge_id = ParseJobId(m.out, merge_file.string());
  job["merge_job"] = merge_id;
  WriteFileAtomically(dir / "slurm/job.json", job.dump(2) + "\n");
  if (todo.empty())
    std::printf("every shard of %s is complete: submitted merge job %s; merged results in %s\n", dir.string().c_str(),
                merge_id.c_str(), (dir / "merged").string().c_str());
  else
    std::printf("submitted array job %s (shards %s of %d) and merge job %s after it; merged results in %s\n",
                array_id.c_str(), array_list.c_str(), o.tasks, merge_id.c_str(), (dir / "merged").string().c_str());
  return kExitOk;
}

// Exit 0 when every shard (or shard --shard) is complete, 1 when one is not.
int RunSlurmStatus(const std::filesystem::path& dir, int only) {
  const int count = ReadJobJson(dir).at("tasks").get<int>();
  if (only > count) throw InputError("--shard " + std::to_string(only) + ": " + dir.string() + " has " + std::to_string(count) + " shards");
  const std::vector<int> left = IncompleteShards(dir, count, true, only);
  if (!only) std::printf("%s\n", left.empty() ? "every shard is complete" : ("incomplete: " + ArrayList(left)).c_str());
  return left.empty() ? kExitOk : kExitFailure;
}

}  // namespace

CommandRunner AddSlurmCommands(CLI::App& app) {
  auto o = std::make_shared<SlurmOptions>();
  CLI::App* s = app.add_subcommand(
      "slurm", "write (and with --submit, submit) a Slurm job array of the shards of a campaign and a merge job after it");
  s->add_option("inputs", o->inputs, "suite or scenario YAML files (default: scenarios/default_suite.yaml)");
  s->add_option("--tasks", o->tasks, "array tasks: shard I of N runs in task I")->required();
  s->add_option("--out", o->out, "folder for the scripts, logs, shards/I and merged/ (on shared storage)")->required();
  s->add_option("--partition", o->partition, "Slurm partition (default: the cluster's)");
  s->add_option("--time", o->time, "time limit of each task, in Slurm's format (e.g. 30:00, 2-00:00:00)");
  s->add_option("--cpus-per-task", o->cpus, "CPUs of each task; its run uses as many workers (default 1)")
      ->check(CLI::Range(1, 1024));
  s->add_flag("--submit", o->submit, "submit both jobs with sbatch (resubmitted: only the incomplete shards)");
  s->add_option("--planner", o->planners, "planners, comma-separated (default: the suite's)");
  s->add_option("--cell", o->cell, "cell file for every scenario instead of its own");
  s->add_option("--detector", o->detector, "detector of gmm_handles: auto | truth_box | histogram | box_file");
  s->add_option("--box-file", o->box_file, "the boxes of detector box_file");
  s->add_option("--models", o->models, "folders of trained models (*_gmm.json)");
  s->add_option("--trials", o->trials, "trials per scenario and planner (default: the suite's)")->check(CLI::Range(1, 1000000));
  s->add_option("--seed", o->seed, "base seed of the trial seeds (default: the suite's)");
  s->add_option("--min-success", o->min_success, "minimum success rate 0-1 for every scenario")->check(CLI::Range(0.0, 1.0));
  s->add_option("--trial-timeout", o->trial_timeout, "s of wall clock per trial (as pickbench run)")->check(CLI::Range(0.0, 1e6));
  s->add_option("--perturb", o->perturb, "perturbed draws of each trial (as pickbench run)");
  s->add_option("--draws", o->draws, "perturbed draws per trial with --perturb (default 8)");
  auto status_dir = std::make_shared<std::filesystem::path>();
  auto status_shard = std::make_shared<int>(0);
  CLI::App* st = app.add_subcommand("slurm-status", "how far the shards of a `pickbench slurm` folder are (exit 1: one is not complete)");
  st->add_option("dir", *status_dir, "the --out folder of pickbench slurm")->required();
  st->add_option("--shard", *status_shard, "only shard I")->check(CLI::Range(1, 1 << 30));
  return [s, st, o, status_dir, status_shard]() -> int {
    if (s->parsed()) return RunSlurm(*o);
    if (st->parsed()) return RunSlurmStatus(*status_dir, *status_shard);
    return -1;
  };
}

}  // namespace pb
