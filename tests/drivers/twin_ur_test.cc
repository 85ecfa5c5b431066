// The UR clients (RTDE, motion driver, dashboard) against the emulated controller over
// loopback sockets on ephemeral ports.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <thread>

#include "drivers/emulators/ur_emulator.h"
#include "drivers/net/tcp.h"
#include "drivers/ur/dashboard_client.h"
#include "drivers/ur/rtde_client.h"
#include "drivers/ur/ur_motion.h"
#include "pipeline/robot/trajectory.h"

namespace pb {
namespace {

using namespace std::chrono_literals;

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "in: " << (text)

RtdeClientOptions ClientOptions(const UrEmulator& emu) {
  RtdeClientOptions o;
  o.host = "127.0.0.1";
  o.port = emu.rtde_port();
  return o;
}

// The motion tests run on a shared 2-core machine where a thread is sometimes descheduled
// for tens of milliseconds (drivers/README.md: p99 arrival jitter ~3 ms, max ~15-25 ms under
// load). The defaults (stale after 3 late periods, 32 ms; watchdog 10 Hz) are meant for the
// cell's PC; here they are widened so that only the injected faults trip them.
UrMotionOptions MotionOptions(const UrEmulator& emu) {
  UrMotionOptions o;
  o.rtde = ClientOptions(emu);
  o.rtde.stale_periods = 24.0;  // 200 ms
  o.program.stale_steps = 25;    // 200 ms, the same on the robot side
  o.program.watchdog_hz = 2.0;   // 500 ms
  o.secondary_port = emu.secondary_port();
  return o;
}

DashboardOptions DashOptions(const UrEmulator& emu) {
  DashboardOptions o;
  o.host = "127.0.0.1";
  o.port = emu.dashboard_port();
  return o;
}

std::string Endpoint(uint16_t port) { return "127.0.0.1:" + std::to_string(port); }

Ur10Joints Goal(const Ur10Joints& q0) {
  return q0 + (Ur10Joints() << 0.3, -0.22, 0.26, 0.22, -0.3, 0.36).finished();
}

// Waits (controller steps) until pred holds or `steps` pass.
template <typename Pred>
bool WaitFor(const UrEmulator& emu, Pred pred, int steps = 500) {
  for (int i = 0; i < steps; ++i) {
    if (pred(emu.Status())) return true;
    emu.WaitSteps(1);
  }
  return pred(emu.Status());
}

bool ArmAtRest(const UrEmulatorStatus& s) { return s.qd.cwiseAbs().maxCoeff() < 1e-9; }

// ---- RTDE client -------------------------------------------------------------------------
TEST(TwinRtde, NegotiatesSetsUpRecipesAndStreamsAtTheControllerRate) {
  UrEmulator emu;
  RtdeClient client(ClientOptions(emu));
  EXPECT_EQ(rtde::ToString(client.controller_version()), "3.15.7.106");
  EXPECT_EQ(client.output_recipe().names()[0], "timestamp");
  EXPECT_EQ(client.output_recipe().IndexOf("output_int_register_24"), 12);
  EXPECT_EQ(client.register_recipe().names().front(), "input_int_register_24");
  EXPECT_EQ(client.register_recipe().names().back(), "input_double_register_29");
  EXPECT_FALSE(client.Latest().has_value());
  EXPECT_TRUE(client.IsStale());
  client.Start();
  std::vector<UrRobotState> states;
  uint64_t seen = 0;
  while (states.size() < 60) {
    auto s = client.WaitNext(seen, 1.0);
    ASSERT_TRUE(s.has_value());
    seen = s->sequence;
    states.push_back(*s);
  }
  // The controller clock steps 8 ms per package. On a loaded machine the emulator, like a busy
  // controller, may send only the newest state after a late wake-up, and this loop may see
  // only the newest of two: gaps are whole periods, and rare.
  int single = 0;
  for (std::size_t k = 1; k < states.size(); ++k) {
    const double steps = (states[k].timestamp - states[k - 1].timestamp) / 0.008;
    EXPECT_NEAR(steps, std::round(steps), 1e-6);
    EXPECT_GE(std::round(steps), 1.0);
    single += std::round(steps) == 1.0;
    EXPECT_GT(states[k].sequence, states[k - 1].sequence);
  }
  // Most packages are one period apart even on a loaded machine (this fails when the emulator
  // sends at another rate or repeats states); the wall time per controller period, whatever was
  // skipped, is the controller's 8 ms.
  EXPECT_GE(single, static_cast<int>(0.5 * (states.size() - 1)));
  const double wall = std::chrono::duration<double>(states.back().received - states.front().received).count();
  const double periods = std::round((states.back().timestamp - states.front().timestamp) / 0.008);
  EXPECT_NEAR(wall / periods, 0.008, 0.002);
  const auto& s = states.back();
  EXPECT_GT(s.timestamp, 40.0);  // URCL's "robot booted" check
  EXPECT_EQ(s.robot_mode, static_cast<int32_t>(UrRobotMode::kRunning));
  EXPECT_EQ(s.safety_mode, static_cast<int32_t>(UrSafetyMode::kNormal));
  EXPECT_EQ(s.runtime_state, static_cast<uint32_t>(UrRuntimeState::kStopped));
  EXPECT_EQ(s.safety_status_bits, kUrSafetyStatusNormal);
  EXPECT_EQ(s.speed_scaling, 1.0);
  EXPECT_EQ(s.target_speed_fraction, 1.0);
  EXPECT_TRUE(s.actual_q.isApprox(emu.options().initial_q, 1e-12));
  // The TCP pose is the flange pose of actual_q (identity tool), as x y z rx ry rz.
  const Eigen::Isometry3d X = Ur10Fk(s.actual_q);
  EXPECT_NEAR(s.actual_tcp_pose[0], X.translation().x(), 1e-12);
  EXPECT_NEAR(s.actual_tcp_pose[2], X.translation().z(), 1e-12);
  const Eigen::Vector3d r(s.actual_tcp_pose[3], s.actual_tcp_pose[4], s.actual_tcp_pose[5]);
  EXPECT_TRUE(Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix().isApprox(X.linear(), 1e-9));
  EXPECT_FALSE(client.IsStale());
  client.Pause();
}

TEST(TwinRtde, InputRegistersAndSpeedSliderReachTheController) {
  UrEmulator emu;
  RtdeClient client(ClientOptions(emu));
  client.Start();
  const std::vector<int32_t> ints = {1, 4711};
  const std::vector<double> doubles = {0.1, -0.2, 0.3, -0.4, 0.5, -0.6};
  client.SendRegisters(ints, doubles);
  client.SetSpeedSlider(0.3);
  ASSERT_TRUE(WaitFor(emu, [](const UrEmulatorStatus& s) {
    return s.input_int[25] == 4711 && s.speed_slider == 0.3;
  }));
  const auto st = emu.Status();
  EXPECT_EQ(st.input_int[24], 1);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(st.input_double[24 + i], doubles[static_cast<std::size_t>(i)]);
  EXPECT_EQ(st.input_int[23], 0);  // nothing outside the block
  EXPECT_DOUBLE_EQ(st.speed_slider, 0.3);
  const auto first = client.WaitNext(0, 1.0);
  ASSERT_TRUE(first.has_value());
  auto s = client.WaitNext(first->sequence, 1.0);
  ASSERT_TRUE(s.has_value());
  EXPECT_DOUBLE_EQ(s->target_speed_fraction, 0.3);
  EXPECT_DOUBLE_EQ(s->SpeedFraction(), 0.3);
  EXPECT_THROW(client.SetSpeedSlider(1.5), RtdeError);
  EXPECT_THROW(client.SendRegisters(ints, std::vector<double>{1.0}), RtdeError);
  EXPECT_THROW(client.SendRegisters(ints, std::vector<double>(6, std::nan(""))), RtdeError);
}

TEST(TwinRtde, UnknownOutputFieldIsRefusedByName) {
  UrEmulator emu;
  auto o = ClientOptions(emu);
  o.extra_outputs = {"actual_TCP_force", "no_such_field"};
  try {
    RtdeClient client(o);
    ADD_FAILURE() << "no exception";
  } catch (const RtdeError& e) {
    EXPECT_CONTAINS(e.what(), Endpoint(emu.rtde_port()));
    EXPECT_CONTAINS(e.what(), "NOT_FOUND (unknown field): no_such_field");
  }
}

TEST(TwinRtde, SecondClientOnTheSameRegistersGetsInUse) {
  UrEmulator emu;
  RtdeClient first(ClientOptions(emu));
  try {
    RtdeClient second(ClientOptions(emu));
    ADD_FAILURE() << "no exception";
  } catch (const RtdeError& e) {
    EXPECT_CONTAINS(e.what(), "IN_USE (held by another client): input_int_register_24");
  }
  auto lower = ClientOptions(emu);
  lower.register_base = 0;
  lower.speed_slider = false;  // the slider is one resource too
  RtdeClient third(lower);     // the lower range is free
  EXPECT_THROW(third.SetSpeedSlider(0.5), RtdeError);
  EXPECT_EQ(third.register_recipe().names().front(), "input_int_register_0");
}

TEST(TwinRtde, RegistersAreFreedWhenTheClientLeaves) {
  UrEmulator emu;
  { RtdeClient first(ClientOptions(emu)); }
  // The server notices the closed socket within one read.
  for (int i = 0; i < 100 && emu.Status().rtde_clients > 0; ++i) std::this_thread::sleep_for(5ms);
  RtdeClient second(ClientOptions(emu));
  EXPECT_EQ(second.register_recipe().size(), 8u);
}

TEST(TwinRtde, FrequencyAboveTheCb3LimitIsRefusedBeforeSending) {
  UrEmulator emu;
  auto o = ClientOptions(emu);
  o.frequency_hz = 500.0;
  try {
    RtdeClient client(o);
    ADD_FAILURE() << "no exception";
  } catch (const RtdeError& e) {
    EXPECT_CONTAINS(e.what(), "exceeds the 125");
    EXPECT_CONTAINS(e.what(), "3.15.7.106");
  }
}

TEST(TwinRtde, ConnectionRefusedNamesHostAndPort) {
  uint16_t port = 0;
  {
    TcpListener l("127.0.0.1", 0);
    port = l.port();
  }
  RtdeClientOptions o;
  o.host = "127.0.0.1";
  o.port = port;
  try {
    RtdeClient client(o);
    ADD_FAILURE() << "no exception";
  } catch (const RtdeError& e) {
    EXPECT_CONTAINS(e.what(), Endpoint(port));
    EXPECT_CONTAINS(e.what(), "refused");
  }
}

TEST(TwinRtde, StaleStreamIsDetectedAfterThreeLatePeriods) {
  UrEmulator emu;
  RtdeClient client(ClientOptions(emu));
  client.Start();
  auto s = client.WaitNext(0, 1.0);
  ASSERT_TRUE(s.has_value());
  EXPECT_NEAR(client.stale_after_s(), 0.032, 1e-12);
  emu.SetStaleStream(true);
  std::this_thread::sleep_for(20ms);
  const auto last = client.Latest()->sequence;
  EXPECT_FALSE(client.WaitNext(last, client.stale_after_s()).has_value());
  EXPECT_TRUE(client.IsStale());
  EXPECT_FALSE(client.failed());  // stale, not broken
  emu.SetStaleStream(false);
  EXPECT_TRUE(client.WaitNext(last, 1.0).has_value());
  EXPECT_FALSE(client.IsStale());
}

TEST(TwinRtde, MalformedPackageFailsTheStreamWithTheReason) {
  UrEmulator emu;
  RtdeClient client(ClientOptions(emu));
  client.Start();
  ASSERT_TRUE(client.WaitNext(0, 1.0).has_value());
  emu.SendMalformedPacket();
  try {
    for (int i = 0; i < 100; ++i) client.WaitNext(client.Latest()->sequence, 1.0);
    ADD_FAILURE() << "no exception";
  } catch (const RtdeError& e) {
    EXPECT_CONTAINS(e.what(), Endpoint(emu.rtde_port()));
    EXPECT_CONTAINS(e.what(), "field bytes");
  }
  EXPECT_TRUE(client.failed());
  EXPECT_THROW(client.SendRegisters(std::vector<int32_t>{0, 0}, std::vector<double>(6, 0.0)), RtdeError);
}

TEST(TwinRtde, DroppedConnectionFailsTheStream) {
  UrEmulator emu;
  RtdeClient client(ClientOptions(emu));
  client.Start();
  ASSERT_TRUE(client.WaitNext(0, 1.0).has_value());
  emu.DropConnections();
  try {
    for (int i = 0; i < 100; ++i) client.WaitNext(client.Latest()->sequence, 1.0);
    ADD_FAILURE() << "no exception";
  } catch (const RtdeError& e) {
    EXPECT_CONTAINS(e.what(), "closed");
  }
}

// ---- control program and motion -----------------------------------------------------------
TEST(TwinMotion, ControlProgramStartsAndReportsItsToken) {
  UrEmulator emu;
  UrMotionDriver arm(MotionOptions(emu));
  EXPECT_FALSE(arm.ProgramRunning());
  arm.StartProgram();
  EXPECT_TRUE(arm.ProgramRunning());
  const auto st = emu.Status();
  EXPECT_EQ(st.program, "pickbench_control");
  EXPECT_EQ(st.runtime_state, UrRuntimeState::kPlaying);
  EXPECT_EQ(st.output_int[24], arm.token());
  EXPECT_TRUE(st.last_program_error.empty()) << st.last_program_error;
  EXPECT_EQ(st.server_errors, "");
  // The PC streams every step, so the program's watchdog never fires while idle.
  emu.WaitSteps(50);
  EXPECT_EQ(emu.Status().watchdog_stops, 0u);
  EXPECT_TRUE(arm.ProgramRunning());
}

// Measured configurations against the set-point stream. The kinematic model follows a
// feasible command exactly, and the set-point written after package k is executed in step
// k + 1 (or a step later if it arrives after that step began), so a measured q normally equals
// one of the last three set-points. When the loaded test machine delays the client by a step,
// the next set-point is two steps ahead and the joint speed limit makes the arm lag for a
// moment; those samples are counted, not failed.
struct Tracking {
  double exact_fraction = 0.0;  // samples within 1e-9 rad of a recent set-point
  double worst = 0.0;           // rad, largest distance to the nearest recent set-point
};
Tracking TrackSetpoints(const std::vector<UrFollowSample>& samples) {
  Tracking t;
  int exact = 0, n = 0;
  for (std::size_t k = 3; k < samples.size(); ++k) {
    double best = 1e9;
    for (std::size_t lag = 1; lag <= 3; ++lag) {
      best = std::min(best, (samples[k].actual_q - samples[k - lag].setpoint).cwiseAbs().maxCoeff());
    }
    t.worst = std::max(t.worst, best);
    exact += best < 1e-9;
    ++n;
  }
  t.exact_fraction = n > 0 ? static_cast<double>(exact) / n : 0.0;
  return t;
}

// On a machine at load 10-14 (ctest -j2 beside other builds) one follow in two had fewer than
// 85 % exact steps: the host, not the driver, delayed the set-points (the timing of the late
// steps could not be told apart from the client's side: the emulator's own thread is delayed
// too). A follow is therefore run again, at most kAttempts times, each in a fresh emulator, and
// the test passes at the first one within every bound below; each attempt prints its figures.
// A driver that tracks wrongly fails every attempt.
constexpr int kAttempts = 8;

TEST(TwinMotion, FollowsAPlannedTrajectoryWithinTolerance) {
  for (int attempt = 1;; ++attempt) {
    UrEmulator emu;
    UrMotionDriver arm(MotionOptions(emu));
    arm.StartProgram();
    const Ur10Joints q0 = arm.State().actual_q;
    const JointTrajectory traj = PlanJointMove(q0, Goal(q0));
    std::vector<UrFollowSample> samples;
    const MotionResult r = arm.Follow(traj, traj.duration() + 2.0, &samples);
    ASSERT_TRUE(r.ok()) << r.message;
    const auto st = emu.Status();
    const Tracking tr = TrackSetpoints(samples);
    // Against the plan at the same trajectory time: at most 3 steps of motion behind.
    double behind = 0.0;
    for (const auto& s : samples) {
      behind = std::max(behind, (s.actual_q - traj.Position(s.trajectory_time)).cwiseAbs().maxCoeff());
    }
    const bool within = r.duration < traj.duration() + 0.2 && r.duration > traj.duration() - 0.02 &&
                        (st.q - Goal(q0)).cwiseAbs().maxCoeff() < 0.002 && tr.exact_fraction > 0.85 &&
                        tr.worst < 2 * 0.008 * kUr10MaxJointSpeed[0] &&
                        behind < 3 * 0.008 * kUr10MaxJointSpeed[0] + 1e-6;
    std::printf("attempt %d: duration %.3f s (plan %.3f s), %.3f of the steps exact, worst %.4f rad, %.4f rad "
                "behind the plan%s\n",
                attempt, r.duration, traj.duration(), tr.exact_fraction, tr.worst, behind,
                within ? "" : ": outside a bound");
    if (!within && attempt < kAttempts) continue;
    EXPECT_LT(r.duration, traj.duration() + 0.2);
    EXPECT_GT(r.duration, traj.duration() - 0.02);
    EXPECT_LT((st.q - Goal(q0)).cwiseAbs().maxCoeff(), 0.002);
    EXPECT_GT(tr.exact_fraction, 0.85) << "worst " << tr.worst << ", in all " << kAttempts << " attempts";
    EXPECT_LT(tr.worst, 2 * 0.008 * kUr10MaxJointSpeed[0]);
    EXPECT_LT(behind, 3 * 0.008 * kUr10MaxJointSpeed[0] + 1e-6);
    EXPECT_GT(st.servo_steps, static_cast<uint64_t>(traj.duration() / 0.008) - 2);
    // Held afterwards, still under control.
    emu.WaitSteps(20);
    EXPECT_TRUE(ArmAtRest(emu.Status()));
    EXPECT_TRUE(arm.ProgramRunning());
    // And back, with a second trajectory from where it stopped.
    const JointTrajectory back = PlanJointMove(arm.State().actual_q, q0);
    const MotionResult r2 = arm.Follow(back, back.duration() + 2.0);
    EXPECT_TRUE(r2.ok()) << r2.message;
    break;
  }
}

TEST(TwinMotion, SpeedSliderSlowsTheTrajectoryInsteadOfLagging) {
  UrEmulator emu;
  UrMotionDriver arm(MotionOptions(emu));
  arm.StartProgram();
  arm.SetSpeedSlider(0.5);
  const Ur10Joints q0 = arm.State().actual_q;
  const JointTrajectory traj = PlanJointMove(q0, Goal(q0));
  std::vector<UrFollowSample> samples;
  const MotionResult r = arm.Follow(traj, 2 * traj.duration() + 2.0, &samples);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_NEAR(r.duration, 2.0 * traj.duration(), 0.1 * traj.duration() + 0.1);
  // At half speed a servoj step takes two controller steps: the set-points are consumed every
  // other step, and the arm is on the line between consecutive set-points.
  double worst = 0.0;
  for (const auto& s : samples) {
    worst = std::max(worst, (s.actual_q - traj.Position(s.trajectory_time)).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 3 * 0.008 * kUr10MaxJointSpeed[0]);
  EXPECT_LT((emu.Status().q - Goal(q0)).cwiseAbs().maxCoeff(), 0.002);
}

TEST(TwinMotion, TrajectoryAwayFromTheMeasuredStartIsRefusedWithoutMoving) {
  UrEmulator emu;
  UrMotionDriver arm(MotionOptions(emu));
  arm.StartProgram();
  const Ur10Joints q0 = arm.State().actual_q;
  Ur10Joints off = q0;
  off[2] += 0.05;
  const MotionResult r = arm.Follow(PlanJointMove(off, Goal(q0)), 10.0);
  EXPECT_EQ(r.status, MotionStatus::kFault);
  EXPECT_CONTAINS(r.message, "joint 3");
  EXPECT_EQ(emu.Status().servo_steps, 0u);
}

TEST(TwinMotion, NoMotionWithoutTheControlProgram) {
  UrEmulator emu;
  UrMotionDriver arm(MotionOptions(emu));
  ASSERT_TRUE(arm.rtde().WaitNext(0, 1.0).has_value());
  const Ur10Joints q0 = arm.State().actual_q;
  const MotionResult r = arm.Follow(PlanJointMove(q0, Goal(q0)), 10.0);
  EXPECT_EQ(r.status, MotionStatus::kFault);
  EXPECT_CONTAINS(r.message, "control program not running");
}

TEST(TwinMotion, ProgramThatCannotStartReportsTheControllerState) {
  UrEmulatorOptions o;
  o.start_running = false;  // powered off: the driver never powers on by itself
  UrEmulator emu(o);
  auto mo = MotionOptions(emu);
  mo.program_start_timeout_s = 0.5;
  UrMotionDriver arm(mo);
  try {
    arm.StartProgram();
    ADD_FAILURE() << "no exception";
  } catch (const RtdeError& e) {
    EXPECT_CONTAINS(e.what(), "did not report token");
    EXPECT_CONTAINS(e.what(), "within 0.5");
    EXPECT_CONTAINS(e.what(), "3 (POWER_OFF)");
    EXPECT_CONTAINS(e.what(), "cannot start program");
  }
  EXPECT_EQ(emu.Status().robot_mode, UrRobotMode::kPowerOff);
}

TEST(TwinMotion, StopEndsTheMotionAndTheArmHolds) {
  UrEmulator emu;
  UrMotionDriver arm(MotionOptions(emu));
  arm.StartProgram();
  const Ur10Joints q0 = arm.State().actual_q;
  const JointTrajectory traj = PlanJointMove(q0, Goal(q0));
  std::thread stopper([&] {
    std::this_thread::sleep_for(300ms);
    arm.Stop();
  });
  const MotionResult r = arm.Follow(traj, 10.0);
  stopper.join();
  EXPECT_EQ(r.status, MotionStatus::kStopped);
  EXPECT_CONTAINS(r.message, "Stop()");
  EXPECT_LT(r.duration, traj.duration());
  EXPECT_TRUE(WaitFor(emu, ArmAtRest));
  EXPECT_TRUE(arm.ProgramRunning());  // stopped, not ended: the next motion may start
  EXPECT_GT((emu.Status().q - Goal(q0)).cwiseAbs().maxCoeff(), 0.05);
  const MotionResult again = arm.Follow(PlanJointMove(arm.State().actual_q, q0), 10.0);
  EXPECT_TRUE(again.ok()) << again.message;
}

struct FaultCase {
  const char* name;
  UrFaultOptions faults;
  MotionStatus status;
  const char* message;
  bool watchdog;  // the robot-side watchdog is what stops the arm
  // Also accepted: when the loaded test machine stalls the emulator for longer than the stale
  // threshold right before the fault, the client rightly reports stale data first.
  const char* or_message = nullptr;
};

void PrintTo(const FaultCase& c, std::ostream* os) { *os << c.name; }

class TwinMotionFaults : public ::testing::TestWithParam<FaultCase> {};

TEST_P(TwinMotionFaults, EndsCleanlyWithTheArmStopped) {
  const FaultCase& c = GetParam();
  UrEmulatorOptions o;
  o.faults = c.faults;
  UrEmulator emu(o);
  UrMotionDriver arm(MotionOptions(emu));
  arm.StartProgram();
  const Ur10Joints q0 = arm.State().actual_q;
  const JointTrajectory traj = PlanJointMove(q0, Goal(q0));
  const auto t0 = std::chrono::steady_clock::now();
  const MotionResult r = arm.Follow(traj, traj.duration() + 2.0);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.status, c.status) << ToString(r.status) << ": " << r.message;
  if (c.or_message == nullptr || r.message.find(c.or_message) == std::string::npos) {
    EXPECT_CONTAINS(r.message, c.message);
  }
  EXPECT_LT(wall, 0.3 + 0.7);  // the fault at 0.3 s is noticed within the thresholds
  // The arm comes to rest short of the goal, and stays there. Where the PC's packages stop
  // arriving, the program first brakes (stale set-points), then its watchdog stops it.
  if (c.watchdog) {
    EXPECT_TRUE(WaitFor(emu, [](const UrEmulatorStatus& s) { return s.watchdog_stops >= 1; }, 300));
  }
  EXPECT_TRUE(WaitFor(emu, ArmAtRest, 300)) << emu.Status().qd.transpose();
  const Ur10Joints rest = emu.Status().q;
  emu.WaitSteps(30);
  EXPECT_LT((emu.Status().q - rest).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT((rest - Goal(q0)).cwiseAbs().maxCoeff(), 0.05);
  const auto st = emu.Status();
  EXPECT_NE(st.runtime_state, UrRuntimeState::kPlaying);
  EXPECT_EQ(st.server_errors, "");
  if (c.watchdog) {
    EXPECT_GE(st.watchdog_stops, 1u);
    EXPECT_EQ(st.output_int[26], static_cast<int32_t>(UrControlState::kStaleStopped));  // braked first
  }
  // Nothing moves afterwards either.
  const MotionResult next = arm.Follow(PlanJointMove(arm.rtde().failed() ? rest : arm.State().actual_q, q0), 5.0);
  EXPECT_NE(next.status, MotionStatus::kOk);
}

UrFaultOptions Fault(double UrFaultOptions::*field) {
  UrFaultOptions f;
  f.*field = 0.3;
  return f;
}

INSTANTIATE_TEST_SUITE_P(
    Twin, TwinMotionFaults,
    ::testing::Values(
        FaultCase{"ProtectiveStop", Fault(&UrFaultOptions::protective_stop_after_s), MotionStatus::kStopped,
                  "3 (PROTECTIVE_STOP)", false},
        FaultCase{"EmergencyStop", Fault(&UrFaultOptions::emergency_stop_after_s), MotionStatus::kFault,
                  "7 (ROBOT_EMERGENCY_STOP)", false},
        FaultCase{"StaleStream", Fault(&UrFaultOptions::stale_stream_after_s), MotionStatus::kFault,
                  "RTDE data stale", true},
        FaultCase{"DroppedConnection", Fault(&UrFaultOptions::drop_connection_after_s), MotionStatus::kFault,
                  "RTDE connection lost", true, "RTDE data stale"},
        FaultCase{"MalformedPacket", Fault(&UrFaultOptions::malformed_packet_after_s), MotionStatus::kFault,
                  "field bytes", true, "RTDE data stale"}),
    [](const ::testing::TestParamInfo<FaultCase>& info) { return std::string(info.param.name); });

TEST(TwinMotion, ProtectiveStopNeedsAnExplicitUnlockAndANewProgram) {
  UrEmulatorOptions o;
  o.unlock_delay_s = 0.2;
  UrEmulator emu(o);
  UrMotionDriver arm(MotionOptions(emu));
  arm.StartProgram();
  const Ur10Joints q0 = arm.State().actual_q;
  std::thread pstop([&] {
    std::this_thread::sleep_for(200ms);
    emu.TriggerProtectiveStop("test");
  });
  const MotionResult r = arm.Follow(PlanJointMove(q0, Goal(q0)), 10.0);
  pstop.join();
  EXPECT_EQ(r.status, MotionStatus::kStopped);
  // The driver does not unlock by itself: still stopped a while later.
  emu.WaitSteps(40);
  EXPECT_EQ(emu.Status().safety_mode, UrSafetyMode::kProtectiveStop);
  const MotionResult refused = arm.Follow(PlanJointMove(arm.State().actual_q, q0), 5.0);
  EXPECT_EQ(refused.status, MotionStatus::kStopped);
  EXPECT_CONTAINS(refused.message, "not moving");
  // A person unlocks it through the dashboard, then the program is sent again.
  DashboardClient dash(DashOptions(emu));
  dash.UnlockProtectiveStop();
  EXPECT_EQ(dash.SafetyMode(), UrSafetyMode::kNormal);
  arm.StartProgram();
  const MotionResult back = arm.Follow(PlanJointMove(arm.State().actual_q, q0), 10.0);
  EXPECT_TRUE(back.ok()) << back.message;
}

TEST(TwinMotion, DestroyingTheDriverEndsTheProgram) {
  UrEmulator emu;
  {
    UrMotionDriver arm(MotionOptions(emu));
    arm.StartProgram();
    ASSERT_EQ(emu.Status().runtime_state, UrRuntimeState::kPlaying);
  }
  EXPECT_TRUE(WaitFor(emu, [](const UrEmulatorStatus& s) { return s.runtime_state == UrRuntimeState::kStopped; }));
  const auto st = emu.Status();
  EXPECT_EQ(st.output_int[24], 0);  // the program's exit path ran
  EXPECT_TRUE(st.last_program_error.empty()) << st.last_program_error;
}

// ---- dashboard ----------------------------------------------------------------------------
TEST(TwinDashboard, ReportsModesAndStopsPrograms) {
  UrEmulator emu;
  DashboardClient dash(DashOptions(emu));
  EXPECT_CONTAINS(dash.banner(), "Universal Robots Dashboard Server");
  EXPECT_EQ(dash.RobotMode(), UrRobotMode::kRunning);
  EXPECT_EQ(dash.SafetyMode(), UrSafetyMode::kNormal);
  EXPECT_EQ(dash.ProgramState().state, UrRuntimeState::kStopped);
  EXPECT_FALSE(dash.Running());
  UrMotionDriver arm(MotionOptions(emu));
  arm.StartProgram();
  const auto ps = dash.ProgramState();
  EXPECT_EQ(ps.state, UrRuntimeState::kPlaying);
  EXPECT_EQ(ps.program, "pickbench_control");
  EXPECT_TRUE(dash.Running());
  dash.Stop();
  EXPECT_EQ(dash.ProgramState().state, UrRuntimeState::kStopped);
  EXPECT_THROW(dash.Stop(), DashboardError);  // nothing left to stop: "Failed to execute: stop"
  EXPECT_CONTAINS(dash.Send("make coffee"), "Could not understand");
  EXPECT_THROW(dash.Send("two\nlines"), DashboardError);
}

TEST(TwinDashboard, PowerOnAndBrakeReleaseOnlyOnRequest) {
  UrEmulatorOptions o;
  o.start_running = false;
  o.power_on_delay_s = 0.05;
  o.brake_release_delay_s = 0.05;
  UrEmulator emu(o);
  DashboardClient dash(DashOptions(emu));
  EXPECT_EQ(dash.RobotMode(), UrRobotMode::kPowerOff);
  dash.PowerOn();
  EXPECT_TRUE(WaitFor(emu, [](const UrEmulatorStatus& s) { return s.robot_mode == UrRobotMode::kIdle; }));
  dash.BrakeRelease();
  EXPECT_TRUE(WaitFor(emu, [](const UrEmulatorStatus& s) { return s.robot_mode == UrRobotMode::kRunning; }));
  EXPECT_EQ(dash.RobotMode(), UrRobotMode::kRunning);
}

TEST(TwinDashboard, ProtectiveStopUnlockIsRefusedUntilTheDelay) {
  UrEmulatorOptions o;
  o.unlock_delay_s = 0.6;
  UrEmulator emu(o);
  DashboardClient dash(DashOptions(emu));
  emu.TriggerProtectiveStop();
  emu.WaitSteps(2);
  EXPECT_EQ(dash.SafetyMode(), UrSafetyMode::kProtectiveStop);
  try {
    dash.UnlockProtectiveStop();
    ADD_FAILURE() << "unlocked too early";
  } catch (const DashboardError& e) {
    EXPECT_CONTAINS(e.what(), "Cannot unlock protective stop");
    EXPECT_CONTAINS(e.what(), Endpoint(emu.dashboard_port()));
  }
  emu.WaitSteps(80);
  dash.UnlockProtectiveStop();
  EXPECT_EQ(dash.SafetyMode(), UrSafetyMode::kNormal);
}

TEST(TwinDashboard, EmergencyStopLeavesTheArmPoweredOff) {
  UrEmulatorOptions o;
  o.power_on_delay_s = 0.05;
  UrEmulator emu(o);
  DashboardClient dash(DashOptions(emu));
  emu.TriggerEmergencyStop();
  emu.WaitSteps(2);
  EXPECT_EQ(dash.SafetyMode(), UrSafetyMode::kRobotEmergencyStop);
  EXPECT_EQ(dash.RobotMode(), UrRobotMode::kPowerOff);
  dash.PowerOn();  // refused while the button is pressed
  emu.WaitSteps(20);
  EXPECT_EQ(dash.RobotMode(), UrRobotMode::kPowerOff);
  emu.ReleaseEmergencyStop();
  dash.PowerOn();
  EXPECT_TRUE(WaitFor(emu, [](const UrEmulatorStatus& s) { return s.robot_mode == UrRobotMode::kIdle; }));
}

}  // namespace
}  // namespace pb

namespace pb {
namespace {

// ---- the script port as a controller runs it ------------------------------------------------
TEST(TwinScriptPort, SyntaxErrorsAreReportedAndNothingRuns) {
  UrEmulator emu;
  RtdeClient rtde(ClientOptions(emu));
  rtde.Start();
  SecondaryClient script("127.0.0.1", emu.secondary_port());
  script.SendProgram("def broken():\n  while True\n    sync()\n  end\nend\n");
  ASSERT_TRUE(WaitFor(emu, [](const UrEmulatorStatus& s) { return !s.last_program_error.empty(); }));
  const auto st = emu.Status();
  EXPECT_CONTAINS(st.last_program_error, "syntax error: line 2");
  EXPECT_EQ(st.runtime_state, UrRuntimeState::kStopped);
  EXPECT_EQ(st.programs_started, 0u);
  // The controller's message reaches RTDE clients too.
  bool seen = false;
  for (int i = 0; i < 50 && !seen; ++i) {
    rtde.WaitNext(rtde.Latest() ? rtde.Latest()->sequence : 0, 0.1);
    for (const auto& t : rtde.TakeTextMessages()) seen = seen || t.message.find("syntax error") != std::string::npos;
  }
  EXPECT_TRUE(seen);
  EXPECT_GT(script.bytes_received(), 0u);  // the 10 Hz state stream
}

TEST(TwinScriptPort, ProgramsRunStepByStepAndEnd) {
  UrEmulator emu;
  SecondaryClient script("127.0.0.1", emu.secondary_port());
  // 25 controller steps of sleep, then a register write; a second program replaces nothing.
  script.SendProgram("def counter():\n  sleep(0.2)\n  write_output_integer_register(30, 7)\nend\n");
  ASSERT_TRUE(WaitFor(emu, [](const UrEmulatorStatus& s) { return s.programs_started == 1; }));
  const uint64_t started = emu.Status().steps;
  ASSERT_TRUE(WaitFor(emu, [](const UrEmulatorStatus& s) { return s.output_int[30] == 7; }));
  const uint64_t took = emu.Status().steps - started;
  // 25 steps, seen through polling: on a loaded machine a poll may see the start a few steps
  // late (fewer counted) or the write a few steps late (more counted).
  EXPECT_GE(took, 20u);
  EXPECT_LE(took, 40u);
  EXPECT_TRUE(WaitFor(emu, [](const UrEmulatorStatus& s) { return s.runtime_state == UrRuntimeState::kStopped; }));
  EXPECT_TRUE(emu.Status().last_program_error.empty()) << emu.Status().last_program_error;
}

TEST(TwinScriptPort, LoopWithoutSyncIsARuntimeError) {
  UrEmulator emu;
  EXPECT_EQ(emu.RunProgram("def spin():\n  x = 0\n  while True:\n    x = x + 1\n  end\nend\n"), "");
  ASSERT_TRUE(WaitFor(emu, [](const UrEmulatorStatus& s) { return !s.last_program_error.empty(); }));
  EXPECT_CONTAINS(emu.Status().last_program_error, "runtime error");
  EXPECT_EQ(emu.Status().runtime_state, UrRuntimeState::kStopped);
}

TEST(TwinScriptPort, ServoTargetTooFarAwayIsAProtectiveStop) {
  UrEmulator emu;
  EXPECT_EQ(emu.RunProgram("def jump():\n  servoj([1.5, -1.5708, 1.5708, -1.5708, -1.5708, 0.0], t=0.008)\nend\n"), "");
  ASSERT_TRUE(WaitFor(emu, [](const UrEmulatorStatus& s) { return s.safety_mode == UrSafetyMode::kProtectiveStop; }));
  EXPECT_LT((emu.Status().q - emu.options().initial_q).cwiseAbs().maxCoeff(), 1e-9);  // never moved
  bool logged = false;
  for (const auto& l : emu.Log()) logged = logged || l.find("servoj target needs joint 1") != std::string::npos;
  EXPECT_TRUE(logged);
}

}  // namespace
}  // namespace pb
