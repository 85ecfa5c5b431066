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
    {"too_small", "the target is too small or too low for the gripper: every grasp of it would put a pad into the bin floor, or it is thinner than the pads hold (the object's and the cell's finding, not the planner's)"},
    {"too_large", "the target is wider than the gripper opens in every direction (the object's finding, not the planner's)"},
    {"unreachable", "no handle had reachable, collision-free motions (IK, joint limits, clearance to the cell and to the observed scene)"},
    {"collision", "the robot touched the cell or pushed a neighbour beyond scoring.push_limit before the close"},
    {"missed", "the fingers closed without the target or any other object between both pads"},
    {"wrong_object", "another object was between both pads after the close and the target was not"},
    {"slipped", "the target was gripped between both pads and rose, but was not held at the end"},
    {"lift_short", "the target was held to the end and left the bin, but rose less than scoring.min_lift"},
    {"held_in_bin", "the target was held to the end and rose, but was still inside the bin"},
    {"stopped", "a motion was stopped without a collision (protective or emergency stop, Stop(), a safety limit)"},
    {"fault", "the backend could not go on (a dropped connection, a controller fault, a failed capture)"},
    {"timeout", "a motion, the gripper or the camera did not finish within its timeout"},
    {"sim_unstable", "the simulation became invalid (NaN, blow-up, MuJoCo instability)"},
    {"unsettled", "the seeded scene did not come to rest before the pick (the record names the object)"},
    {"target_hidden", "the named target shows less than target.min_visible of its surface to the camera in the settled scene: the scenario's error, no pick was tried"},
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
inline constexpr std::array<const char*, 8> kNoAttemptOutcomes = {
    "no_detection", "no_grasp", "planner_error", "too_small", "too_large", "unreachable", "target_hidden", "error"};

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
