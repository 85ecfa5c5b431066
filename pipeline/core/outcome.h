// The outcomes of a pick, in one list: what the pick cycle, the backends' scorers, the campaign
// and the summaries all use. Each means exactly one thing (the README's "Outcomes" table is
// this list).
#pragma once

#include <array>
#include <string>
#include <string_view>

namespace pb {

struct OutcomeInfo {
  const char* name;
  const char* meaning;
};

inline constexpr auto kOutcomeInfo = std::to_array<OutcomeInfo>({
    {"success", "the target rose at least scoring.min_lift, left the bin and was held between both pads after the hold"},
    {"no_detection", "the planner did not find the target in the frame"},
    {"no_grasp", "the planner found the target but returned no handle"},
    {"planner_error", "the planner failed: an external planner timed out, crashed, or replied malformed or out-of-range output (the message is the planner's)"},
    {"unreachable", "no handle had reachable, collision-free motions (IK, joint limits, clearance to the cell)"},
    {"collision", "the robot touched the cell or pushed a neighbour beyond scoring.push_limit before the close"},
    {"missed", "the fingers closed on nothing"},
    {"slipped", "the target was gripped and rose, but was not held at the end"},
    {"wrong_object", "another object was gripped or lifted instead of the target"},
    {"stopped", "a motion was stopped without a collision (protective or emergency stop, Stop(), a safety limit)"},
    {"fault", "the backend could not go on (a dropped connection, a controller fault, a failed capture)"},
    {"timeout", "a motion, the gripper or the camera did not finish within its timeout"},
    {"sim_unstable", "the simulation became invalid (NaN, blow-up, MuJoCo instability)"},
    {"unsettled", "the seeded scene did not come to rest before the pick (the record names the object)"},
    {"error", "the trial could not run: its worker died or an internal error (the message says why)"},
    {"dry_run", "the real backend planned and checked every motion without moving (no --execute); not scored"},
});

// The outcome names alone, in the order above.
inline constexpr std::array<const char*, kOutcomeInfo.size()> kOutcomes = [] {
  std::array<const char*, kOutcomeInfo.size()> names{};
  for (std::size_t i = 0; i < kOutcomeInfo.size(); ++i) names[i] = kOutcomeInfo[i].name;
  return names;
}();

// Declutter picks with these outcomes found no grasp to execute: they end the round (VGN's
// "no grasp found") and are not grasp attempts.
inline constexpr std::array<const char*, 5> kNoAttemptOutcomes = {"no_detection", "no_grasp", "planner_error",
                                                                  "unreachable", "error"};

inline bool IsOutcome(std::string_view name) {
  for (const auto& o : kOutcomeInfo)
    if (name == o.name) return true;
  return false;
}

inline bool IsNoAttemptOutcome(std::string_view name) {
  for (const char* o : kNoAttemptOutcomes)
    if (name == o) return true;
  return false;
}

}  // namespace pb
