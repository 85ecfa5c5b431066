// The command line under bad input and faults (issue 13): every case ends within its timeout
// with exit 0, 1 or 2 and a message that names what - never a signal, a hang or a success for
// results that were not written. Full disks: a file-size limit (RLIMIT_FSIZE, EFBIG) always,
// and a real one (a 1 MB tmpfs in a private mount namespace, ENOSPC) where the test may mount.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <climits>
#include <fstream>
#include <sstream>
#include <tuple>

#include "pipeline/core/folder_lock.h"
#include "pipeline/results/results.h"
#include "tests/drivers/process_util.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using testing::ProcessResult;
using testing::RunProcess;

constexpr const char* kFastBox = R"(name: fast_box
placement: {mode: packed, margin: 0.06}
pick: {hold_time: 0.3}
objects:
  - {name: red_box, shape: box, size: [0.07, 0.055, 0.13], mass: 0.3, color: [0.8, 0.15, 0.12]}
target: red_box
)";

std::filesystem::path Write(const std::filesystem::path& dir, const std::string& name, const std::string& text) {
  std::ofstream(dir / name) << text;
  return dir / name;
}

ProcessResult Pickbench(const std::vector<std::string>& args, double timeout_s = 120) {
  std::vector<std::string> argv{PICKBENCH_BINARY};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunProcess(argv, timeout_s);
}

// `pickbench ARGS` through bash with SIGXFSZ ignored and a file-size limit of `kb` KiB: every
// write past it fails with EFBIG, as on a full disk.
ProcessResult PickbenchWithFileLimit(int kb, const std::string& args, double timeout_s = 180) {
  return RunProcess({"bash", "-c", "trap '' XFSZ; ulimit -f " + std::to_string(kb) + "; exec " +
                                       std::string(PICKBENCH_BINARY) + " " + args},
                    timeout_s);
}

// The same in a private mount namespace whose DIR is a tmpfs of `kb` KiB (ENOSPC), or nullopt
// where this process may not mount.
std::optional<ProcessResult> PickbenchOnFullTmpfs(const std::filesystem::path& dir, int kb, const std::string& args) {
  if (!testing::OnPath("unshare") || RunProcess({"unshare", "-m", "true"}, 10).exit_code != 0) return std::nullopt;
  return RunProcess({"unshare", "-m", "bash", "-c",
                     "mount -t tmpfs -o size=" + std::to_string(kb) + "k tmpfs " + dir.string() + " && exec " +
                         std::string(PICKBENCH_BINARY) + " " + args},
                    180);
}

bool Has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

#define EXPECT_EXIT_CODE(result, code)                                                  \
  do {                                                                                  \
    EXPECT_FALSE((result).timed_out) << "hung: " << (result).output;                    \
    EXPECT_EQ((result).exit_code, code) << (result).output;                             \
  } while (false)

// Before: /dev/zero (or a link to it) grew past 3 GB; a FIFO blocked for ever.
TEST(ReliabilityCli, InputsThatAreNotRegularFilesAreRefusedAtOnce) {
  const auto dir = testing::ScratchDir("rcli_inputs");
  std::filesystem::create_symlink("/dev/zero", dir / "zero.yaml");
  ASSERT_EQ(mkfifo((dir / "fifo.yaml").c_str(), 0644), 0);
  std::filesystem::create_symlink(dir / "loop.yaml", dir / "loop.yaml");
  for (const std::string& in : std::vector<std::string>{"/dev/zero", (dir / "zero.yaml").string(),
                                                        (dir / "fifo.yaml").string(), (dir / "loop.yaml").string(),
                                                        dir.string()}) {
    const ProcessResult r = Pickbench({"render", in, "--out", (dir / "out").string()}, 30);
    EXPECT_EXIT_CODE(r, 2);
    EXPECT_TRUE(Has(r.output, "error: " + in + ": scenario file: ")) << r.output;
  }
  // A perception suite whose library is /dev/zero.
  Write(dir, "suite.yaml", "library: /dev/zero\ngmm_model: m.json\n");
  const ProcessResult lib = Pickbench({"train-gmm", (dir / "suite.yaml").string(), "--out", (dir / "m.json").string()}, 30);
  EXPECT_EXIT_CODE(lib, 2);
  EXPECT_TRUE(Has(lib.output, "suite.yaml:1: library: scenario file /dev/zero: is a character device, expected a regular file")) << lib.output;
  // --model pointing at a folder.
  const ProcessResult model = Pickbench({"eval-perception", testing::RepoPath("tests/data/perception_tiny.yaml").string(),
                                         "--model", dir.string(), "--out", (dir / "eval").string()},
                                        120);
  EXPECT_EXIT_CODE(model, 2);
  EXPECT_TRUE(Has(model.output, dir.string() + ": gmm model file: is a folder, expected a regular file")) << model.output;
}

// Before: --hold -5, nan and --grip-force inf exit 0; --seed -1 became 2^64 - 1; --seed ''
// fell back to the default; --lift 1e6 ran on without end.
TEST(ReliabilityCli, CommandLineNumbersGetTheYamlKeysChecks) {
  const auto dir = testing::ScratchDir("rcli_numbers");
  const std::string box = Write(dir, "box.yaml", kFastBox).string(), out = (dir / "out").string();
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"pick", box, "--hold", "-5"}, "--hold: hold_time: must be in [0, 60], got -5"},
      {{"pick", box, "--hold", "nan"}, "--hold: hold_time: must be finite"},
      {{"pick", box, "--hold", "1e9"}, "--hold: hold_time: must be in [0, 60]"},
      {{"pick", box, "--grip-force", "inf"}, "--grip-force: grip_force: "},
      {{"pick", box, "--lift", "1e6"}, "--lift: lift_height: must be in [0, 1], got 1e+06"},
      {{"pick", box, "--speed", "0"}, "--speed: joint_speed_scale: must be in [0.01, 1]"},
      {{"pick", box, "--pregrasp", "-1"}, "--pregrasp: pregrasp_offset: must be in [0, 0.5]"},
      {{"pick", box, "--seed", "-1"}, "--seed: seed: expected a non-negative integer below 2^64, got '-1'"},
      {{"render", box, "--seed", ""}, "--seed: seed: "},
      {{"run", box, "--seed", "18446744073709551616"}, "--seed: seed: expected a non-negative integer below 2^64"},
  };
  for (const auto& [args, message] : cases) {
    std::vector<std::string> a = args;
    a.insert(a.end(), {"--out", out});
    const ProcessResult r = Pickbench(a, 60);
    EXPECT_EXIT_CODE(r, 2);
    EXPECT_TRUE(Has(r.output, message)) << args[0] << " " << args[2] << " " << args[3] << ": " << r.output;
  }
}

// Before: exit 1 with no path, or exit 0 writing nothing (--out '').
TEST(ReliabilityCli, AnOutputFolderThatIsNotAFolderIsBadInput) {
  const auto dir = testing::ScratchDir("rcli_out");
  const std::string box = Write(dir, "box.yaml", kFastBox).string();
  Write(dir, "file", "x");
  const std::string too_long(PATH_MAX + 20, 'a');
  for (const std::string& cmd : {std::string("render"), std::string("pick"), std::string("run")}) {
    for (const std::string& out :
         std::vector<std::string>{(dir / "file").string(), std::string("/dev/null"), std::string(""), too_long}) {
      const ProcessResult r = Pickbench({cmd, box, "--out", out}, 60);
      EXPECT_EXIT_CODE(r, 2);
      EXPECT_TRUE(Has(r.output, "--out")) << cmd << " " << out.substr(0, 40) << ": " << r.output;
    }
    // A folder that cannot be made (under /proc): a run-time failure with the path and errno.
    const ProcessResult ro = Pickbench({cmd, box, "--out", "/proc/pickbench_no/out"}, 60);
    EXPECT_EXIT_CODE(ro, 1);
    EXPECT_TRUE(Has(ro.output, "/proc/pickbench_no/out: cannot create the folder: ")) << ro.output;
  }
}

// Before: a PLY face index out of range ended render (and the whole run) with SIGSEGV.
TEST(ReliabilityCli, ABadMeshIsBadInputInRenderAndInARun) {
  const auto dir = testing::ScratchDir("rcli_mesh");
  Write(dir, "m.ply",
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 4\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n0.05 0 0\n0 0.05 0\n0 0 0.05\n"
        "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 70000000\n");
  const std::string scenario = Write(dir, "mesh.yaml",
                                     "objects:\n  - {name: m, shape: mesh, mesh: m.ply, pose: {xyz: [0, 0, 0.05]}}\n")
                                   .string();
  const ProcessResult r = Pickbench({"render", scenario, "--out", (dir / "out").string()}, 60);
  EXPECT_EXIT_CODE(r, 2);
  EXPECT_TRUE(Has(r.output, "mesh.yaml:2: objects[0].mesh")) << r.output;
  EXPECT_TRUE(Has(r.output, "mesh " + (dir / "m.ply").string() + ": cannot read: Validation failed")) << r.output;
  EXPECT_TRUE(Has(r.output, "out of range")) << r.output;
  const ProcessResult run = Pickbench({"run", scenario, "--trials", "2", "--jobs", "1", "--out", (dir / "run").string()}, 60);
  EXPECT_EXIT_CODE(run, 2);  // bad input found in the worker stops the run
  EXPECT_TRUE(Has(run.output, "mesh.yaml:2: objects[0].mesh")) << run.output;
}

// Before: bad input that exited 1 with no file, line or key; run left an empty trials.jsonl.
TEST(ReliabilityCli, BadScenariosNameFileLineAndKey) {
  const auto dir = testing::ScratchDir("rcli_scenarios");
  std::string many = "objects:\n";
  for (int i = 0; i < 3000; ++i)
    many += "  - {name: o" + std::to_string(i) + ", shape: sphere, radius: 0.01, texture: {type: stripes}}\n";
  // The text, where the message must point (file and line), and what it must say.
  const std::vector<std::tuple<std::string, std::string, std::string>> cases = {
      {"objects:\n  - {name: " + std::string(70, 'n') + ", shape: sphere, radius: 0.03, pose: {xyz: [0, 0, 0.03]}}\n",
       "bad.yaml:2: ", "objects[0].name: at most 64 characters"},
      {"objects:\n  - {name: caf\xe9, shape: sphere, radius: 0.03, pose: {xyz: [0, 0, 0.03]}}\n", "bad.yaml:2: ",
       "invalid UTF-8 or a NUL byte"},
      {"? [a, b]\n: 1\n", "bad.yaml:1: ", "a mapping key must be a plain name"},
      {"name: \"x\nobjects: []\n", "bad.yaml:", "a quoted string is not closed before the end of the file"},
      {many, "bad.yaml:", "objects: expected 1 to 100 entries, got 3000"},
  };
  for (const auto& [text, where, message] : cases) {
    Write(dir, "bad.yaml", text);
    for (const std::string cmd : {"render", "run"}) {
      const ProcessResult r = Pickbench({cmd, (dir / "bad.yaml").string(), "--out", (dir / cmd).string()}, 60);
      EXPECT_EXIT_CODE(r, 2);
      EXPECT_TRUE(Has(r.output, where)) << cmd << ": " << r.output;
      EXPECT_TRUE(Has(r.output, message)) << cmd << ": " << r.output;
      EXPECT_FALSE(std::filesystem::exists(dir / cmd / "trials.jsonl")) << cmd;
    }
  }
}

// Before: render exited 0 with truth.json cut short or empty (and PCL's writer could SIGBUS).
TEST(ReliabilityCli, RenderOnAFullDiskExitsOneNamingTheFileAndTheErrno) {
  const auto dir = testing::ScratchDir("rcli_render_full");
  const std::string scenario = testing::RepoPath("scenarios/single_box.yaml").string();
  for (int kb : {0, 300, 1500}) {  // fails on the first file, mid-way, at the clouds
    const ProcessResult r = PickbenchWithFileLimit(kb, "render " + scenario + " --out " + (dir / std::to_string(kb)).string());
    EXPECT_EXIT_CODE(r, 1);
    EXPECT_TRUE(Has(r.output, "cannot write: File too large")) << kb << ": " << r.output;
    EXPECT_FALSE(Has(r.output, "rendered ")) << r.output;
  }
  std::filesystem::create_directories(dir / "tmpfs");
  if (const auto r = PickbenchOnFullTmpfs(dir / "tmpfs", 1024, "render " + scenario + " --out " + (dir / "tmpfs" / "out").string())) {
    EXPECT_EXIT_CODE(*r, 1);
    EXPECT_TRUE(Has(r->output, "cannot write: No space left on device")) << r->output;
    EXPECT_FALSE(Has(r->output, "rendered ")) << r->output;
  }
}

// Before: "3 of 3 trials succeeded", exit 0, and an empty trials.jsonl.
TEST(ReliabilityCli, PickTrialsOnAFullDiskExitOneAndPrintNoSuccessThatWasNotWritten) {
  const auto dir = testing::ScratchDir("rcli_pick_full");
  const std::string box = Write(dir, "box.yaml", kFastBox).string();
  // Seeds 1-3: every trial succeeds, so no failed trial's images are written before the first
  // record is appended (seed 0's box slips off a grasp at its top edges).
  const ProcessResult r =
      PickbenchWithFileLimit(1, "pick " + box + " --trials 3 --seed 1 --out " + (dir / "out").string());
  EXPECT_EXIT_CODE(r, 1);
  EXPECT_TRUE(Has(r.output, "trials.jsonl: cannot append: File too large")) << r.output;
  EXPECT_FALSE(Has(r.output, "succeeded")) << r.output;
  // The file holds whole records only (a failed append is cut back), and the output claims
  // no trial beyond them.
  const auto recs = ReadTrialsJsonl(dir / "out" / "trials.jsonl", false).records;
  int claimed = 0;
  std::istringstream lines(r.output);
  for (std::string line; std::getline(lines, line);) claimed += line.rfind("trial ", 0) == 0;
  EXPECT_EQ(claimed, static_cast<int>(recs.size())) << r.output;
}

// Before: run reported it without the errno and left trials.jsonl.tmp behind.
TEST(ReliabilityCli, RunOnAFullDiskNamesTheErrnoAndLeavesNoTemporaryFile) {
  const auto dir = testing::ScratchDir("rcli_run_full");
  const std::string box = Write(dir, "box.yaml", kFastBox).string();
  const ProcessResult r =
      PickbenchWithFileLimit(4, "run " + box + " --trials 3 --jobs 1 --out " + (dir / "out").string());
  EXPECT_EXIT_CODE(r, 1);
  EXPECT_TRUE(Has(r.output, "File too large")) << r.output;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir / "out"))
    EXPECT_NE(e.path().extension(), ".tmp") << e.path();
  std::filesystem::create_directories(dir / "tmpfs");
  if (const auto t = PickbenchOnFullTmpfs(dir / "tmpfs", 48,
                                          "run " + box + " --trials 3 --jobs 1 --out " + (dir / "tmpfs" / "out").string())) {
    EXPECT_EXIT_CODE(*t, 1);
    EXPECT_TRUE(Has(t->output, "No space left on device")) << t->output;
  }
}

// Before: no lock; --resume into a live run ran 4 of its 6 trials again.
TEST(ReliabilityCli, ASecondRunIntoALiveRunIsRefused) {
  const auto dir = testing::ScratchDir("rcli_lock");
  // Long enough to be still running while the second run tries (it is killed below).
  const std::string box = Write(dir, "box.yaml", kFastBox).string();
  const std::string out = (dir / "out").string();
  const pid_t pid = fork();
  if (pid == 0) {
    execl(PICKBENCH_BINARY, PICKBENCH_BINARY, "run", box.c_str(), "--trials", "500", "--jobs", "1", "--out", out.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // The first run holds the folder once it has written run.json.
  for (int i = 0; i < 600 && !std::filesystem::exists(dir / "out" / "run.json"); ++i) usleep(50000);
  for (const std::vector<std::string>& extra :
       std::vector<std::vector<std::string>>{std::vector<std::string>{}, std::vector<std::string>{"--resume"}}) {
    std::vector<std::string> args{"run", box, "--trials", "500", "--jobs", "1", "--out", out};
    args.insert(args.end(), extra.begin(), extra.end());
    const ProcessResult r = Pickbench(args, 60);
    EXPECT_EXIT_CODE(r, 2);
    EXPECT_TRUE(Has(r.output, out + " is in use by another pickbench process (pid " + std::to_string(pid) + ")"))
        << r.output;
  }
  kill(pid, SIGKILL);  // stopped by its pid; its workers follow it (PR_SET_PDEATHSIG)
  int status = 0;
  waitpid(pid, &status, 0);
  // Killed, it holds nothing: the kernel released the lock, and --resume may take the folder.
  EXPECT_NO_THROW(FolderLock again(dir / "out"));
}

}  // namespace
}  // namespace pb
