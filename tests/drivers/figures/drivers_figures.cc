// Prints the figures quoted in drivers/README.md, measured against the loopback emulator:
//   RTDE period jitter at 125 Hz: the spread of package arrival intervals at the client;
//   command-to-motion latency: from writing a servo set-point to the first package whose
//   actual_q has moved, and to the package that acknowledges the set-point's sequence number.
// Usage: drivers_figures [seconds=10] [steps=200]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "drivers/emulators/ur_emulator.h"
#include "drivers/net/tcp.h"
#include "drivers/ur/rtde_client.h"
#include "drivers/ur/urscript.h"

namespace {

using Clock = std::chrono::steady_clock;

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double idx = p / 100.0 * (v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(idx));
  const auto hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (idx - lo);
}

void Print(const char* what, const std::vector<double>& ms) {
  std::printf("%-44s n=%zu  p50 %.3f ms  p99 %.3f ms  max %.3f ms\n", what, ms.size(),
              Percentile(ms, 50), Percentile(ms, 99), *std::max_element(ms.begin(), ms.end()));
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 10.0;
  const int steps = argc > 2 ? std::atoi(argv[2]) : 200;
  pb::UrEmulator emu;
  pb::RtdeClientOptions o;
  o.host = "127.0.0.1";
  o.port = emu.rtde_port();
  pb::RtdeClient rtde(o);
  rtde.Start();

  // 1. Arrival intervals.
  std::vector<double> intervals;
  uint64_t seen = 0;
  Clock::time_point last{};
  const auto t_end = Clock::now() + pb::Seconds(seconds);
  uint64_t skipped = 0;
  double last_ts = -1.0;
  while (Clock::now() < t_end) {
    const auto s = rtde.WaitNext(seen, 1.0);
    if (!s) continue;
    if (seen != 0) intervals.push_back(std::chrono::duration<double, std::milli>(s->received - last).count());
    if (last_ts >= 0.0) skipped += static_cast<uint64_t>(std::lround((s->timestamp - last_ts) / 0.008)) - 1;
    last_ts = s->timestamp;
    last = s->received;
    seen = s->sequence;
  }
  std::printf("RTDE at 125 Hz against the emulator, %.0f s, %llu controller steps without a package\n",
              seconds, static_cast<unsigned long long>(skipped));
  Print("package arrival interval (nominal 8 ms)", intervals);
  std::vector<double> jitter;
  for (double x : intervals) jitter.push_back(std::abs(x - 8.0));
  Print("|interval - 8 ms|", jitter);

  // 2. Command-to-motion latency through the control program.
  pb::SecondaryClient script("127.0.0.1", emu.secondary_port());
  pb::UrControlProgramOptions p;
  p.token = 4242;
  script.SendProgram(pb::MakeControlProgram(p));
  auto s = rtde.WaitNext(seen, 1.0);
  int32_t seq = 0;
  const pb::Ur10Joints q0 = s->actual_q;
  auto send = [&](pb::UrControlCommand cmd, const pb::Ur10Joints& q) {
    const int32_t ints[2] = {static_cast<int32_t>(cmd), ++seq};
    double d[6];
    for (int i = 0; i < 6; ++i) d[i] = q[i];
    rtde.SendRegisters(ints, d);
  };
  // Hold until the program runs.
  while (!(s->output_int[0] == p.token)) {
    send(pb::UrControlCommand::kHold, q0);
    s = rtde.WaitNext(s->sequence, 1.0);
  }
  std::vector<double> to_motion, to_ack;
  int missed = 0;
  pb::Ur10Joints target = q0;
  for (int k = 0; k < steps; ++k) {
    if (!s) break;
    // A few steps of holding the current set-point, then a 1 mrad step on joint 6.
    for (int i = 0; i < 3; ++i) {
      send(pb::UrControlCommand::kServo, target);
      s = rtde.WaitNext(s->sequence, 1.0);
    }
    const pb::Ur10Joints before = s->actual_q;
    target[5] += (k % 2 == 0 ? 1e-3 : -1e-3);
    send(pb::UrControlCommand::kServo, target);
    const auto t_sent = Clock::now();
    const int32_t step_seq = seq;
    bool moved = false, acked = false;
    for (int wait = 0; !(moved && acked); ++wait) {
      s = rtde.WaitNext(s->sequence, 1.0);
      if (!s) break;
      if (wait > 50) {
        // The program stopped on late set-points (this process was descheduled): a hold
        // clears that; the step does not count.
        ++missed;
        send(pb::UrControlCommand::kHold, s->actual_q);
        target = s->actual_q;
        break;
      }
      const double dt = std::chrono::duration<double, std::milli>(s->received - t_sent).count();
      if (!moved && std::abs(s->actual_q[5] - before[5]) > 0.5e-3) {
        moved = true;
        to_motion.push_back(dt);
      }
      if (!acked && s->output_int[1] >= step_seq) {
        acked = true;
        to_ack.push_back(dt);
      }
      if (!(moved && acked)) send(pb::UrControlCommand::kServo, target);
    }
  }
  send(pb::UrControlCommand::kExit, target);
  std::printf("command-to-motion through servoj (%d steps of 1 mrad, %d not measured)\n", steps, missed);
  Print("set-point written -> actual_q moved", to_motion);
  Print("set-point written -> sequence acknowledged", to_ack);
  const auto st = emu.Status();
  std::printf("emulator: %llu steps, watchdog stops %llu, program error '%s'\n",
              static_cast<unsigned long long>(st.steps), static_cast<unsigned long long>(st.watchdog_stops),
              st.last_program_error.c_str());
  return 0;
}
