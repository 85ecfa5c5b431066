#include "pipeline/campaign/worker_guard.h"

#include <algorithm>
#include <fstream>

namespace pb {

TaskTimeLimit TaskTimeLimitFor(const Scenario& sc, const PickConfig& pick, double fixed_wall_s) {
  const PlacementConfig& pl = sc.placement;
  const double n = static_cast<double>(sc.objects.size());
  // Placing: a drop lets each object fall for up to 1 s before the next; then the settle.
  const double place = (pl.mode == PlacementMode::kDrop ? n * 1.0 : 0.0) + pl.settle_time;
  const double pick_cycle = kArmMotionsPerPick * pick.move_timeout + kGripperMotionsPerPick * pick.gripper_timeout +
                            pick.capture_timeout + pick.hold_time;
  double picks = 1;
  if (sc.campaign.declutter) picks = sc.campaign.max_picks > 0 ? sc.campaign.max_picks : 2 * n + 1;
  TaskTimeLimit t;
  // Each pick of a round is followed by a settle of the rest (at most settle_time).
  t.sim_budget_s = kPlacementAttempts * place + picks * (pick_cycle + (sc.campaign.declutter ? pl.settle_time : 0.0));
  t.wall_s = fixed_wall_s > 0 ? fixed_wall_s : std::max(kWatchdogFloor, kWatchdogFactor * t.sim_budget_s);
  return t;
}

std::string ForkHazard() {
  int threads = 0;
  std::error_code ec;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task", ec)) {
    std::ifstream comm(task.path() / "comm");
    std::string name;
    std::getline(comm, name);
    if (name.rfind("llvmpipe", 0) == 0) ++threads;
  }
  if (threads == 0) return "";
  return "this process has " + std::to_string(threads) + " llvmpipe (OSMesa) rendering thread" +
         (threads > 1 ? "s" : "");
}

}  // namespace pb
