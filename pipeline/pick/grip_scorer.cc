#include "pipeline/pick/grip_scorer.h"

#include <sstream>

namespace pb {

GripVerdict ScoreByGrip(const PickCycleResult& cycle, const GripScoreConfig& config) {
  GripVerdict v;
  if (!cycle.failure.empty()) {
    v.outcome = cycle.failure;
    v.checks = {"pick cycle: " + cycle.failure + " at " + cycle.stage};
    return v;
  }
  v.checks = {"gripper: grip detected after the hold", "gripper: width after the hold above " +
                                                           std::to_string(config.min_width * 1000) + " mm"};
  if (cycle.grip_after_hold && cycle.width_after_hold >= config.min_width) {
    v.outcome = "success";
    return v;
  }
  std::ostringstream os;
  os << "after the hold the gripper reports " << (cycle.grip_after_hold ? "a grip" : "no grip") << " at "
     << cycle.width_after_hold * 1000 << " mm";
  v.message = os.str();
  // Gripped at the close, lost by the end: it slipped (out of the fingers on the way up).
  v.outcome = cycle.grip_after_close ? "slipped" : "missed";
  return v;
}

}  // namespace pb
