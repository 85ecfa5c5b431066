// Shared by the sim tests that compare two states step for step.
#pragma once

#include <cstring>

#include "sim/sim_state.h"

namespace pb::testing {

// Moves the arm away from the observe pose and closes the gripper for n steps, as a pick would.
inline void DriveArmAndGripper(SimState& s, int n) {
  Ur10Joints q = s.scene().observe_q();
  q[1] += 0.2;
  q[2] -= 0.3;
  s.SetArmTarget(q);
  s.gripper().Command(0.0, 20.0);
  s.Step(n);
}

inline bool SameBits(const mjtNum* a, const mjtNum* b, int n) {
  return std::memcmp(a, b, sizeof(mjtNum) * n) == 0;
}

}  // namespace pb::testing
