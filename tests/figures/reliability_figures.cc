// Figures for the reliability notes (README "Reliability"), not a test: peak memory of one
// worker for bins of N objects, each measured in its own forked process (the kernel's peak
// resident set of that process), with MuJoCo's contact and constraint buffers and their
// measured peaks.
//
//   build/tests/reliability_figures memory [--only box|cylinder|sphere] [--settle-only] [N | SCENARIO.yaml ...]
//   (default 20 60 90, a third each of boxes, cylinders and spheres)
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "pipeline/campaign/scenario.h"
#include "pipeline/campaign/trial.h"
#include "pipeline/core/clock.h"
#include "sim/scene.h"
#include "sim/sim_backend.h"
#include "sim/sim_state.h"

namespace pb {
namespace {

// N small objects (a third each boxes, cans and balls, or all of `only`) dropped into the
// default bin.
std::string g_only;
bool g_settle_only = false;
std::string ManyObjects(int n) {
  std::ostringstream y;
  y << "name: many_" << n << "\nplacement: {mode: drop, settle_time: 10}\nobjects:\n";
  for (int i = 0; i < n; ++i) {
    const double c = 0.2 + 0.06 * ((i * 37) % 10);
    y << "  - {name: obj" << i << ", mass: 0.1, color: [" << c << ", 0.4, 0.5], ";
    const int kind = g_only == "box" ? 0 : g_only == "cylinder" ? 1 : g_only == "sphere" ? 2 : i % 3;
    if (kind == 0) y << "shape: box, size: [0.04, 0.03, 0.06]}\n";
    else if (kind == 1) y << "shape: cylinder, radius: 0.018, height: 0.05}\n";
    else y << "shape: sphere, radius: 0.02}\n";
  }
  y << "target: random\n";
  return y.str();
}

// In a child process: build, settle and pick once; print one line.
int MeasureMemory(int n, const std::string& file) {
  const double t0 = WallSeconds();
  std::string line;
  try {
    const Scenario sc = file.empty() ? ParseScenario(ManyObjects(n), "many_" + std::to_string(n) + ".yaml")
                                     : LoadScenario(file);
    n = static_cast<int>(sc.objects.size());
    auto scene = SimScene::Build(sc);
    int maxuse_con = 0, maxuse_efc = 0;
    std::string settled = "settled";
    {
      SimState state(scene);
      try {
        PlaceAndSettle(state, 1);
      } catch (const SceneNotSettledError& e) {
        settled = "not settled";
      }
      maxuse_con = state.data()->maxuse_con;
      maxuse_efc = state.data()->maxuse_efc;
    }
    // One pick with the oracle (the pick's own contacts, the renderer, the planner).
    std::string pick = "not run";
    if (!g_settle_only) {
      auto instance = MakeSimBackend()->Open(sc);
      pick = RunTrial(*instance, sc, 1, TrialConfigFor(sc), 0).outcome;
    }
    char b[512];
    std::snprintf(b, sizeof b, "%3d objects: nconmax %5d (settle peak %5d), njmax %5d (settle peak %5d), %s, pick: %s",
                  n, scene->model()->nconmax, maxuse_con, scene->model()->njmax, maxuse_efc, settled.c_str(),
                  pick.c_str());
    line = b;
  } catch (const std::exception& e) {
    line = std::to_string(n) + " objects: " + e.what();
  }
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  // The data segment at the end (what the workers' RLIMIT_DATA limit counts, worker_guard.h).
  long data_kb = 0;
  std::ifstream status("/proc/self/status");
  for (std::string l; std::getline(status, l);)
    if (l.rfind("VmData:", 0) == 0) data_kb = std::atol(l.c_str() + 7);
  std::printf("%s; peak RSS %.0f MB; data segment %.0f MB; %.1f s\n", line.c_str(), ru.ru_maxrss / 1024.0,
              data_kb / 1024.0, WallSeconds() - t0);
  std::fflush(stdout);
  return 0;
}

}  // namespace
}  // namespace pb

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "memory") != 0) {
    std::fprintf(stderr, "usage: %s memory [N ...]\n", argv[0]);
    return 2;
  }
  std::vector<int> counts;
  std::vector<std::string> files;
  for (int i = 2; i < argc; ++i) {
    if (std::strcmp(argv[i], "--only") == 0 && i + 1 < argc) pb::g_only = argv[++i];
    else if (std::strcmp(argv[i], "--settle-only") == 0) pb::g_settle_only = true;
    else if (std::string(argv[i]).find(".yaml") != std::string::npos) files.push_back(argv[i]);
    else counts.push_back(std::atoi(argv[i]));
  }
  if (counts.empty() && files.empty()) counts = {20, 60, 90};
  std::vector<std::pair<int, std::string>> runs;
  for (int n : counts) runs.emplace_back(n, "");
  for (const auto& f : files) runs.emplace_back(0, f);
  for (const auto& [n, file] : runs) {
    std::fflush(stdout);
    const pid_t pid = fork();
    if (pid == 0) _exit(pb::MeasureMemory(n, file));
    int status = 0;
    waitpid(pid, &status, 0);
    if (!WIFEXITED(status)) std::printf("%d objects: the measuring process died (status %d)\n", n, status);
  }
  return 0;
}
