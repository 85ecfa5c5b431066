// The error a planner throws when it cannot plan at all (not "nothing found", which is a
// PlanResult with a reason): an external planner (exec:) timed out, crashed or replied
// malformed or out-of-range output. The pick cycle ends the pick with the outcome
// `planner_error` and this message; nothing else stops.
#pragma once

#include <stdexcept>

namespace pb {

class PlannerError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace pb
