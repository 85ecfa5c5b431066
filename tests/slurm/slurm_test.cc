// `pickbench slurm` against a real Slurm: a single-node cluster on localhost (munged,
// slurmctld and slurmd as child processes of the test, their key, sockets, state, spool and logs
// in a scratch folder, ports on 127.0.0.1 that were free) runs a small campaign as a 4-task job
// array with its dependent merge job; the merged records equal an unsplit `pickbench run`.
// A failed task cancels the merge; resubmitted after that shard was fixed and another's
// records cut short, only those two shards run again. Skips only where the daemons cannot start: Slurm or munge not installed, or
// not root (slurmd starts the jobs of any user, so it runs as root; CI does).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fcntl.h>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "tests/drivers/process_util.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using Clock = std::chrono::steady_clock;

std::string ReadText(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string Tail(const std::filesystem::path& file, std::size_t chars = 3000) {
  const std::string t = ReadText(file);
  return t.size() > chars ? t.substr(t.size() - chars) : t;
}

int CountLines(const std::filesystem::path& file) {
  std::ifstream in(file);
  int n = 0;
  for (std::string line; std::getline(in, line);) n += !line.empty();
  return n;
}

// A TCP port on 127.0.0.1 that was free a moment ago (bound to port 0, then closed).
int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  int port = -1;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0)
    port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

// A daemon run in the foreground as a child process, its output into `log`; stopped by its pid
// (SIGTERM, then SIGKILL after 15 s) when this goes out of scope.
class Daemon {
 public:
  Daemon(const std::vector<std::string>& argv, const std::filesystem::path& log, const std::vector<std::string>& env) {
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    std::vector<std::string> env_strings;
    for (char** e = environ; *e != nullptr; ++e) env_strings.emplace_back(*e);
    env_strings.insert(env_strings.end(), env.begin(), env.end());
    std::vector<char*> envp;
    for (auto& e : env_strings) envp.push_back(e.data());
    envp.push_back(nullptr);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(fd, STDOUT_FILENO);
      ::dup2(fd, STDERR_FILENO);
      ::execvpe(args[0], args.data(), envp.data());
      ::_exit(127);
    }
    ::close(fd);
  }
  ~Daemon() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    const auto deadline = Clock::now() + std::chrono::seconds(15);
    int status = 0;
    while (::waitpid(pid_, &status, WNOHANG) == 0) {
      if (Clock::now() > deadline) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;
  // Whether it is still running (not exited).
  bool Alive() {
    int status = 0;
    if (pid_ <= 0) return false;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) pid_ = -1;
    return pid_ > 0;
  }

 private:
  pid_t pid_ = -1;
};

// A single-node Slurm on localhost with its state in `dir`.
class LocalSlurm {
 public:
  // Why the daemons cannot start here, or "" (then Start may be called).
  static std::string WhyNot() {
    for (const char* tool : {"munged", "mungekey", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo", "scancel"})
      if (!testing::OnPath(tool))
        return std::string(tool) + " is not on PATH: install Debian's slurm-wlm and munge (tools/setup does)";
    if (::geteuid() != 0) return "not root: slurmd runs as root to start jobs (SlurmUser=root here)";
    return "";
  }

  // Starts munged, slurmctld and slurmd; returns "" when the node is idle, else what went wrong
  // with the daemons' log tails.
  std::string Start(const std::filesystem::path& dir) {
    dir_ = dir;
    // munged wants its key folder private and the socket's folder open to all.
    ::chmod(dir.c_str(), 0755);
    const auto key_dir = dir / "munge", run_dir = dir / "run";
    std::filesystem::create_directories(key_dir);
    std::filesystem::create_directories(run_dir);
    for (const char* sub : {"state", "spool"}) std::filesystem::create_directories(dir / sub);
    ::chmod(key_dir.c_str(), 0700);
    ::chmod(run_dir.c_str(), 0755);
    const auto key = key_dir / "munge.key", socket = run_dir / "munge.socket";
    const auto made = testing::RunProcess({"mungekey", "--create", "--keyfile=" + key.string()}, 30);
    if (made.exit_code != 0) return "mungekey: " + made.output;
    munged_ = std::make_unique<Daemon>(
        std::vector<std::string>{"munged", "--foreground", "--socket=" + socket.string(), "--key-file=" + key.string(),
                                 "--pid-file=" + (run_dir / "munged.pid").string(),
                                 "--log-file=" + (key_dir / "munged.log").string(),
                                 "--seed-file=" + (key_dir / "munged.seed").string()},
        dir / "munged.out", std::vector<std::string>{});
    for (auto t0 = Clock::now(); !std::filesystem::exists(socket); std::this_thread::sleep_for(std::chrono::milliseconds(50)))
      if (!munged_->Alive() || Clock::now() - t0 > std::chrono::seconds(20))
        return "munged did not create its socket: " + Tail(dir / "munged.out");

    const long cpus = std::max(1L, ::sysconf(_SC_NPROCESSORS_ONLN));
    const int ctld_port = FreePort(), d_port = FreePort();
    conf_ = dir / "slurm.conf";
    std::ofstream(conf_) << "ClusterName=pickbenchtest\n"
                         << "SlurmctldHost=localhost(127.0.0.1)\n"
                         << "SlurmctldPort=" << ctld_port << "\nSlurmdPort=" << d_port << "\n"
                         << "SlurmUser=root\nSlurmdUser=root\n"
                         << "AuthType=auth/munge\nCredType=cred/munge\nAuthInfo=socket=" << socket.string() << "\n"
                         << "StateSaveLocation=" << (dir / "state").string() << "\n"
                         << "SlurmdSpoolDir=" << (dir / "spool").string() << "\n"
                         << "SlurmctldPidFile=" << (run_dir / "slurmctld.pid").string() << "\n"
                         << "SlurmdPidFile=" << (run_dir / "slurmd.pid").string() << "\n"
                         << "SlurmctldLogFile=" << (dir / "slurmctld.log").string() << "\n"
                         << "SlurmdLogFile=" << (dir / "slurmd.log").string() << "\n"
                         << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
                         << "JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n"
                         << "JobCompType=jobcomp/none\nSelectType=select/cons_tres\nSelectTypeParameters=CR_CPU\n"
                         << "SchedulerType=sched/builtin\nReturnToService=2\nMailProg=/bin/true\nMpiDefault=none\n"
                         << "MinJobAge=600\n"
                         << "NodeName=localhost NodeAddr=127.0.0.1 CPUs=" << cpus << " State=UNKNOWN\n"
                         << "PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP\n";
    env_ = {"SLURM_CONF=" + conf_.string()};
    slurmctld_ = std::make_unique<Daemon>(std::vector<std::string>{"slurmctld", "-D", "-f", conf_.string()},
                                          dir / "slurmctld.out", env_);
    slurmd_ = std::make_unique<Daemon>(std::vector<std::string>{"slurmd", "-D", "-N", "localhost", "-f", conf_.string()},
                                       dir / "slurmd.out", env_);
    for (auto t0 = Clock::now();; std::this_thread::sleep_for(std::chrono::milliseconds(250))) {
      if (!slurmctld_->Alive()) return "slurmctld exited: " + Tail(dir / "slurmctld.out");
      if (!slurmd_->Alive()) return "slurmd exited: " + Tail(dir / "slurmd.out");
      const auto s = testing::RunProcess({"sinfo", "--noheader", "--format=%t"}, 10, env_);
      if (s.exit_code == 0 && s.output.rfind("idle", 0) == 0) return "";
      if (Clock::now() - t0 > std::chrono::seconds(60))
        return "the node did not become idle in 60 s (sinfo: " + s.output + "): " + Tail(dir / "slurmctld.log") +
               Tail(dir / "slurmd.log");
    }
  }

  // Cancels what is left of `jobs` (by id), then stops slurmd, slurmctld and munged by pid.
  ~LocalSlurm() {
    if (!cancel_.empty()) testing::RunProcess({"scancel", cancel_}, 20, env_);
    slurmd_.reset();
    slurmctld_.reset();
    munged_.reset();
  }

  const std::vector<std::string>& env() const { return env_; }
  std::string Logs() const { return Tail(dir_ / "slurmctld.log", 2000) + Tail(dir_ / "slurmd.log", 2000); }

  // Waits until every job of `ids` ("A,M") has ended (up to timeout_s); returns each job's (or
  // array task's) final state, e.g. {"5_1 COMPLETED", ...}, or empty after the timeout.
  std::vector<std::string> Wait(const std::string& ids, double timeout_s) {
    cancel_ = ids;
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < deadline) {
      const auto q = testing::RunProcess({"squeue", "--noheader", "--states=all", "--format=%i %T", "--jobs=" + ids}, 20, env_);
      std::vector<std::string> states;
      bool live = q.exit_code != 0;
      std::istringstream in(q.output);
      for (std::string line; std::getline(in, line);) {
        if (line.empty()) continue;
        states.push_back(line);
        for (const char* s : {"PENDING", "RUNNING", "CONFIGURING", "COMPLETING", "SUSPENDED", "REQUEUED", "RESIZING"})
          live = live || line.find(s) != std::string::npos;
      }
      if (!live && !states.empty()) {
        cancel_.clear();
        return states;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    return {};
  }

 private:
  std::filesystem::path dir_, conf_;
  std::vector<std::string> env_;
  std::string cancel_;  // jobs to cancel when the test ends early
  std::unique_ptr<Daemon> munged_, slurmctld_, slurmd_;
};

std::string Pickbench() { return PICKBENCH_BINARY; }

// A small campaign: single objects, two planners, 2 trials each: 8 trials.
std::filesystem::path WriteSuite(const std::filesystem::path& dir) {
  const auto file = dir / "suite.yaml";
  std::ofstream(file) << "name: slurm_test\nseed: 5\ntrials: 2\nplanners: [gmm_handles, oracle]\nscenarios:\n"
                      << "  - {file: " << testing::RepoPath("scenarios/single_cylinder.yaml").string() << "}\n"
                      << "  - {file: " << testing::RepoPath("scenarios/single_sphere.yaml").string() << "}\n";
  return file;
}

nlohmann::json JobJson(const std::filesystem::path& out) {
  return nlohmann::json::parse(ReadText(out / "slurm" / "job.json"));
}

// The array task logs of array job `id`: shard-I-jobID.out, by shard index.
std::set<int> ShardsLogged(const std::filesystem::path& out, const std::string& id) {
  std::set<int> shards;
  for (const auto& e : std::filesystem::directory_iterator(out / "slurm" / "logs")) {
    const std::string name = e.path().filename().string();
    const std::string suffix = "-job" + id + ".out";
    if (name.rfind("shard-", 0) == 0 && name.size() > suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      shards.insert(std::stoi(name.substr(6)));
  }
  return shards;
}

class SlurmTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const std::string why = LocalSlurm::WhyNot(); !why.empty()) GTEST_SKIP() << "no local Slurm: " << why;
    scratch_ = std::make_unique<testing::ScopedScratchDir>("slurm_test");
    slurm_ = std::make_unique<LocalSlurm>();
    const std::string problem = slurm_->Start(*scratch_ / "cluster");
    ASSERT_EQ(problem, "") << "the local Slurm did not start";
  }
  void TearDown() override {
    slurm_.reset();    // daemons stopped by their pids first
    scratch_.reset();  // then the folder removed
  }
  testing::ProcessResult Run(const std::vector<std::string>& argv, double timeout_s = 300) {
    return testing::RunProcess(argv, timeout_s, slurm_->env());
  }
  // Submits (or resubmits) the campaign in `out` and waits for its jobs; every job must complete
  // unless `states` is given (then it gets each job's final state).
  nlohmann::json SubmitAndWait(const std::filesystem::path& suite, const std::filesystem::path& out, int tasks,
                               std::vector<std::string>* states_out = nullptr, bool resubmit_while_live = false) {
    const std::vector<std::string> submit = {Pickbench(), "slurm", suite.string(), "--tasks", std::to_string(tasks),
                                             "--out", out.string(), "--partition", "test", "--time", "20:00", "--submit"};
    const auto sub = Run(submit);
    EXPECT_EQ(sub.exit_code, 0) << sub.output;
    const nlohmann::json job = JobJson(out);
    if (resubmit_while_live) {  // a second array into the same shard folders: refused
      const auto twice = Run(submit);
      EXPECT_EQ(twice.exit_code, 2) << twice.output;
      EXPECT_NE(twice.output.find("still queued or running"), std::string::npos) << twice.output;
      EXPECT_EQ(JobJson(out), job) << "the refused submission changed job.json";
    }
    std::string ids = job.value("merge_job", "");
    if (!job.value("array_job", "").empty()) ids = job["array_job"].get<std::string>() + "," + ids;
    const auto states = slurm_->Wait(ids, 600);
    EXPECT_FALSE(states.empty()) << "the jobs " << ids << " did not end in 600 s\n" << slurm_->Logs();
    if (states_out) *states_out = states;
    else
      for (const auto& s : states) EXPECT_NE(s.find("COMPLETED"), std::string::npos) << s << "\n" << slurm_->Logs();
    return job;
  }

  std::unique_ptr<testing::ScopedScratchDir> scratch_;
  std::unique_ptr<LocalSlurm> slurm_;
};

TEST_F(SlurmTest, ArrayOfShardsMergesToTheUnsplitRunAndResubmitRunsOnlyIncompleteShards) {
  const auto suite = WriteSuite(scratch_->path());
  const auto out = *scratch_ / "campaign";
  // Shard 4 fails: a folder where its trials.jsonl goes (its run exits 2), so the merge job
  // that waits for the whole array is cancelled.
  std::filesystem::create_directories(out / "shards" / "4" / "trials.jsonl");
  std::vector<std::string> states;
  const nlohmann::json job = SubmitAndWait(suite, out, 4, &states, true);
  EXPECT_EQ(job.value("array", ""), "1-4");
  const std::string a1 = job.value("array_job", ""), m1 = job.value("merge_job", "");
  EXPECT_EQ(ShardsLogged(out, a1), (std::set<int>{1, 2, 3, 4}));
  std::set<std::string> expected_states = {a1 + "_1 COMPLETED", a1 + "_2 COMPLETED", a1 + "_3 COMPLETED",
                                           a1 + "_4 FAILED", m1 + " CANCELLED"};
  EXPECT_EQ(std::set<std::string>(states.begin(), states.end()), expected_states) << slurm_->Logs();
  EXPECT_FALSE(std::filesystem::exists(out / "merged" / "trials.jsonl"));
  for (int i = 1; i <= 3; ++i) EXPECT_EQ(CountLines(out / "shards" / std::to_string(i) / "trials.jsonl"), 2) << i;
  auto status = Run({Pickbench(), "slurm-status", out.string()}, 60);
  EXPECT_EQ(status.exit_code, 1) << status.output;
  EXPECT_NE(status.output.find("incomplete: 4"), std::string::npos) << status.output;

  // Shard 4 fixed, shard 2 cut to its first trial (as if killed): only those two run again,
  // shard 2 only its missing trial, and the merge follows.
  std::filesystem::remove_all(out / "shards" / "4");
  {
    const std::string first = ReadText(out / "shards" / "2" / "trials.jsonl");
    std::ofstream(out / "shards" / "2" / "trials.jsonl", std::ios::trunc) << first.substr(0, first.find('\n') + 1);
  }
  const auto kept = std::filesystem::last_write_time(out / "shards" / "1" / "trials.jsonl");
  const nlohmann::json again = SubmitAndWait(suite, out, 4);
  EXPECT_EQ(again.value("array", ""), "2,4");
  const std::string a2 = again.value("array_job", "");
  EXPECT_NE(a2, a1);
  EXPECT_EQ(ShardsLogged(out, a2), (std::set<int>{2, 4}));
  EXPECT_NE(ReadText(out / "slurm" / "logs" / ("shard-2-job" + a2 + ".out")).find("2 trials (1 run now)"),
            std::string::npos);
  EXPECT_EQ(std::filesystem::last_write_time(out / "shards" / "1" / "trials.jsonl"), kept) << "shard 1 ran again";
  ASSERT_EQ(CountLines(out / "merged" / "trials.jsonl"), 8) << ReadText(out / "slurm" / "array.sbatch");
  status = Run({Pickbench(), "slurm-status", out.string()}, 60);
  EXPECT_EQ(status.exit_code, 0) << status.output;

  // The same campaign unsplit, outside Slurm: the same outcomes, seeds, targets and handles.
  const auto unsplit = *scratch_ / "unsplit";
  const auto run = Run({Pickbench(), "run", suite.string(), "--jobs", "2", "--out", unsplit.string()});
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto cmp = Run({Pickbench(), "compare", unsplit.string(), (out / "merged").string()}, 60);
  EXPECT_EQ(cmp.exit_code, 0) << cmp.output;
  EXPECT_NE(cmp.output.find("8 records agree"), std::string::npos) << cmp.output;

  // Nothing left to run: only the merge job is submitted.
  const nlohmann::json third = SubmitAndWait(suite, out, 4);
  EXPECT_EQ(third.value("array", "x"), "");
  EXPECT_EQ(third.value("array_job", ""), "");
  EXPECT_EQ(CountLines(out / "merged" / "trials.jsonl"), 8);
}

// The README's figure: the same campaign as 1 array task and as 4, wall time from submission
// to the merged records, and whether the records are identical. Not part of the suite:
//   build/tests/slurm_tests --gtest_also_run_disabled_tests --gtest_filter='*Figures*'
TEST_F(SlurmTest, DISABLED_FiguresOneTaskAgainstFour) {
  const auto suite = WriteSuite(scratch_->path());
  double wall[2] = {0, 0};
  const int tasks[2] = {1, 4};
  for (int k = 0; k < 2; ++k) {
    const auto out = *scratch_ / ("tasks" + std::to_string(tasks[k]));
    const auto t0 = Clock::now();
    SubmitAndWait(suite, out, tasks[k]);
    wall[k] = std::chrono::duration<double>(Clock::now() - t0).count();
  }
  const auto cmp = Run({Pickbench(), "compare", (*scratch_ / "tasks1" / "merged").string(),
                        (*scratch_ / "tasks4" / "merged").string(), "--fields", "outcome,seed,target,handle,target_shape"},
                       60);
  EXPECT_EQ(cmp.exit_code, 0) << cmp.output;
  double load[3] = {0, 0, 0};
  ::getloadavg(load, 3);
  std::printf("1 array task: %.1f s wall; 4 array tasks: %.1f s wall (submission to merged records); %s"
              "load average %.2f %.2f %.2f on %ld cores\n",
              wall[0], wall[1], cmp.output.c_str(), load[0], load[1], load[2], ::sysconf(_SC_NPROCESSORS_ONLN));
}

}  // namespace
}  // namespace pb
