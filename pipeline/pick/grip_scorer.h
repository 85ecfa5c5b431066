// Scoring that needs no truth: the verdict a backend without a physics model (the real cell)
// can reach from the gripper alone. A pick that ran to the end succeeded when the RG2 still
// reports a grip after the lift and the hold at a width above a minimum (a grip at ~0 mm means
// the fingers closed on each other, or on a sliver). Every earlier ending keeps the cycle's
// failure class. The checks used are named, so a record says what scored it.
#pragma once

#include <string>
#include <vector>

#include "pipeline/pick/pick_cycle.h"

namespace pb {

struct GripScoreConfig {
  double min_width = 0.005;  // m, the smallest width at which a reported grip counts as an object
};

struct GripVerdict {
  std::string outcome;               // one of kOutcomes (pipeline/core/outcome.h)
  std::string message;               // why, when it is not a success
  std::vector<std::string> checks;   // e.g. "gripper: grip detected after the hold"
};

GripVerdict ScoreByGrip(const PickCycleResult& cycle, const GripScoreConfig& config = {});

}  // namespace pb
