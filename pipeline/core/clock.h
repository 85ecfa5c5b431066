// Wall-clock time for the timings of trials and stages (never for anything a result depends on).
#pragma once

#include <chrono>

namespace pb {

// Seconds of a monotonic wall clock.
inline double WallSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace pb
