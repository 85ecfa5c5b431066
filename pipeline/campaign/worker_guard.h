// What guards a campaign against its workers (pipeline/campaign/campaign.cc):
//
// The watchdog. A worker may spend a bounded wall-clock time on one task (a trial, or a whole
// declutter round); past it the parent kills the worker (SIGKILL, which also ends a stopped
// one), records the task as `timeout` with the reason, and starts a new worker for the rest.
// A worker that stops (SIGSTOP), deadlocks or loops for ever then costs one task, not the run.
// The limit is a factor of the scenario's simulated time budget - every timeout of the pick
// cycle at once, and every settle attempt - with a floor for the scene's build and the
// planner (with --perturb, a plain trial's budget times 1 + its draws, which run in the same
// task): what a task could take at worst if the simulation ran at half of real time (it
// runs 2 to 28 times faster than real time on a 2-core CI machine).
//
// Memory. Each worker runs under a limit of its data segment (RLIMIT_DATA, kDefaultWorkerMemoryMb
// or --worker-memory): a trial that allocates past it fails its allocation, and its task is
// recorded as `error` naming the limit (std::bad_alloc), or the worker dies and the task is an
// `error` naming the signal; the run goes on with a new worker either way.
//
// Fork safety. Workers are forked, and a process that has rendered with OSMesa already has
// llvmpipe's rasteriser threads: a child forked from it has none of them but the same
// llvmpipe screen, and can hang in its first texture upload (mjr_uploadTexture). The campaign
// warns when it forks from such a process (ForkHazard), and the watchdog turns every such hang
// into a `timeout` of that trial whose message names the hazard; the run goes on. With
// LP_NUM_THREADS=0 set before the first render llvmpipe starts no threads and forking is safe.
#pragma once

#include <string>

#include "pipeline/campaign/scenario.h"

namespace pb {

// The memory limit of a worker (RLIMIT_DATA) unless the run sets another (--worker-memory):
// twice what the largest scene (kMaxObjects objects) needs, so that only a runaway trial meets
// it (README "Reliability" has the measured figures).
inline constexpr std::size_t kDefaultWorkerMemoryMb = 2048;

inline constexpr double kWatchdogFactor = 2.0;  // wall-clock seconds per simulated second
inline constexpr double kWatchdogFloor = 60.0;  // s, the least any task gets

// Motions of one pick cycle (pipeline/pick/pick_cycle.cc), each bounded by its timeout.
inline constexpr int kArmMotionsPerPick = 5;      // observe, pre-grasp, approach, lift, retreat
inline constexpr int kGripperMotionsPerPick = 3;  // open, pre-shape, close
// Placements a backend may try before a scene counts as unsettled (sim: kDropAttempts).
inline constexpr int kPlacementAttempts = 8;

struct TaskTimeLimit {
  double sim_budget_s = 0;  // the scenario's simulated time budget of one task
  double wall_s = 0;        // the watchdog's limit
};

// The limit of one task of `scenario` with the pick parameters `pick` (the scenario's, after
// overrides); `fixed_wall_s` > 0 replaces the computed wall-clock limit.
TaskTimeLimit TaskTimeLimitFor(const Scenario& scenario, const PickConfig& pick, double fixed_wall_s = 0);

// Why a worker forked now would hang, or "" when forking is safe: "this process has N llvmpipe
// (OSMesa) rendering threads". Reads /proc/self/task.
std::string ForkHazard();

}  // namespace pb
