// Prints the figures of drivers/README.md measured through the MuJoCo twin (sim/twin/twin.h)
// instead of the kinematic emulator: RTDE package arrival intervals at 125 Hz while the twin
// steps the cluttered-or-not scene and renders its camera stream, and command-to-motion
// latency of a servo set-point through the control program and the simulated UR10's servo.
// Usage: twin_figures [scenario=scenarios/single_cylinder.yaml] [seconds=10] [steps=100]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "drivers/twin_control.h"
#include "drivers/ur/rtde_client.h"
#include "drivers/ur/urscript.h"
#include "pipeline/core/check.h"
#include "sim/twin/twin.h"
#include "tests/test_data.h"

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
  if (ms.empty()) {
    std::printf("%-48s n=0\n", what);
    return;
  }
  std::printf("%-48s n=%zu  p50 %.3f ms  p99 %.3f ms  max %.3f ms\n", what, ms.size(), Percentile(ms, 50),
              Percentile(ms, 99), *std::max_element(ms.begin(), ms.end()));
}

}  // namespace

int main(int argc, char** argv) {
  const std::string scenario = argc > 1 ? argv[1] : "scenarios/single_cylinder.yaml";
  const double seconds = argc > 2 ? std::atof(argv[2]) : 10.0;
  const int steps = argc > 3 ? std::atoi(argv[3]) : 100;
  const auto dir = pb::testing::ScratchDir("twin_figures");
  const pb::Scenario sc = pb::LoadScenario(pb::testing::RepoPath(scenario));
  pb::TwinOptions o;
  pb::ParseTwinPorts("0", o.ports);
  o.camera_dir = dir / "camera";
  pb::Twin twin(sc, o);
  // The camera stream runs as during a pick (renders at 4 Hz, fakenect ticks at 10 Hz).
  pb::TwinControlClient control("127.0.0.1", static_cast<uint16_t>(twin.ports().control));
  control.Request({{"cmd", "camera"}, {"source", "kinect"}});

  pb::RtdeClientOptions ro;
  ro.host = "127.0.0.1";
  ro.port = static_cast<uint16_t>(twin.ports().rtde);
  pb::RtdeClient rtde(ro);
  rtde.Start();

  // 1. Arrival intervals.
  std::vector<double> intervals;
  uint64_t seen = 0, skipped = 0;
  Clock::time_point last{};
  double last_ts = -1.0;
  const auto t_end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  while (Clock::now() < t_end) {
    const auto s = rtde.WaitNext(seen, 1.0);
    if (!s) continue;
    if (seen != 0) intervals.push_back(std::chrono::duration<double, std::milli>(s->received - last).count());
    if (last_ts >= 0.0) skipped += static_cast<uint64_t>(std::lround((s->timestamp - last_ts) / 0.008)) - 1;
    last_ts = s->timestamp;
    last = s->received;
    seen = s->sequence;
  }
  std::printf("RTDE at 125 Hz through the MuJoCo twin (%s, camera streaming), %.0f s, %llu controller steps "
              "without a package\n",
              sc.name.c_str(), seconds, static_cast<unsigned long long>(skipped));
  Print("package arrival interval (nominal 8 ms)", intervals);
  std::vector<double> jitter;
  for (double x : intervals) jitter.push_back(std::abs(x - 8.0));
  Print("|interval - 8 ms|", jitter);

  // 2. Command-to-motion through the control program and the simulated servo.
  pb::SecondaryClient script("127.0.0.1", static_cast<uint16_t>(twin.ports().script));
  pb::UrControlProgramOptions p;
  p.token = 4242;
  p.stale_steps = 25;  // this process may be descheduled: only count steps that ran
  p.watchdog_hz = 2.0;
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
  while (s && s->output_int[0] != p.token) {
    send(pb::UrControlCommand::kHold, q0);
    s = rtde.WaitNext(s->sequence, 1.0);
  }
  std::vector<double> first_motion, half_way, to_ack;
  int missed = 0;
  pb::Ur10Joints target = q0;
  for (int k = 0; k < steps && s; ++k) {
    // Hold the current set-point until the servo has settled, then a 1 mrad step on joint 6.
    for (int i = 0; i < 25; ++i) {
      send(pb::UrControlCommand::kServo, target);
      s = rtde.WaitNext(s->sequence, 1.0);
      if (!s) break;
    }
    if (!s) break;
    const pb::Ur10Joints before = s->actual_q;
    target[5] += (k % 2 == 0 ? 1e-3 : -1e-3);
    send(pb::UrControlCommand::kServo, target);
    const auto t_sent = Clock::now();
    const int32_t step_seq = seq;
    bool moved = false, half = false, acked = false;
    for (int wait = 0; !(moved && half && acked); ++wait) {
      s = rtde.WaitNext(s->sequence, 1.0);
      if (!s) break;
      if (wait > 60) {
        ++missed;
        break;
      }
      const double dt = std::chrono::duration<double, std::milli>(s->received - t_sent).count();
      const double d = std::abs(s->actual_q[5] - before[5]);
      if (!moved && d > 0.05e-3) moved = true, first_motion.push_back(dt);
      if (!half && d > 0.5e-3) half = true, half_way.push_back(dt);
      if (!acked && s->output_int[1] >= step_seq) acked = true, to_ack.push_back(dt);
      send(pb::UrControlCommand::kServo, target);
    }
  }
  send(pb::UrControlCommand::kExit, target);
  std::printf("command-to-motion through servoj and the simulated UR10 servo (%d steps of 1 mrad, %d not measured)\n",
              steps, missed);
  Print("set-point written -> actual_q moved 0.05 mrad", first_motion);
  Print("set-point written -> actual_q half way (0.5 mrad)", half_way);
  Print("set-point written -> sequence acknowledged", to_ack);
  const auto st = twin.ur().Status();
  std::printf("twin: %llu controller steps, watchdog stops %llu, %llu camera renders, program error '%s'\n",
              static_cast<unsigned long long>(st.steps), static_cast<unsigned long long>(st.watchdog_stops),
              static_cast<unsigned long long>(twin.camera().renders()), st.last_program_error.c_str());
  return 0;
}
