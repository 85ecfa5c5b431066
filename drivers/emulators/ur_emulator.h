// A loopback emulation of a UR10 CB3 controller for tests and the twin: the RTDE server
// (streams at the controller rate, accepts output and input recipes and input packages), the
// secondary script port (accepts URScript programs and runs them with the interpreter of
// urscript_interpreter.h, one controller step per motion call, with speed scaling, stopj and
// rtde_set_watchdog), and the dashboard server. The arm behind it is an EmulatedArmModel
// (kinematic by default; the twin passes a MuJoCo-backed one).
//
// Everything binds to 127.0.0.1; a port of 0 picks a free one (see the accessors). Faults can
// be scheduled by options (seconds after a program's first servo motion) or injected by call:
// dropped connections, a stale stream, a protective stop, an e-stop, a malformed packet. The
// destructor stops all threads and closes all sockets.
//
// What the emulator decides itself (not UR facts): servoj moves the command linearly to the
// target over t / (speed_scaling * speed_slider) seconds (so a slow controller lags, as the
// real one does); a servo target implying more than 1.5x a joint's maximum speed raises a
// protective stop; protective and emergency stops brake at fixed decelerations; an e-stop
// leaves the robot in POWER_OFF; a program that runs 100 ms of wall time without a motion
// call or sync() is stopped with a runtime error.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Geometry>

#include "drivers/emulators/models.h"
#include "drivers/ur/rtde_protocol.h"
#include "drivers/ur/ur_types.h"

namespace pb {

class TcpServer;
class TcpStream;
class WakeEvent;

// Each fault fires once, this many seconds (of controller time) after the first servoj of a
// program; < 0 = never.
struct UrFaultOptions {
  double drop_connection_after_s = -1.0;  // all RTDE, secondary and dashboard connections
  double stale_stream_after_s = -1.0;     // RTDE data packages stop (the sockets stay open)
  double stale_stream_for_s = -1.0;       // how long; < 0 = for good
  double protective_stop_after_s = -1.0;
  double emergency_stop_after_s = -1.0;   // robot e-stop (safety_mode 7)
  double malformed_packet_after_s = -1.0;  // one data package one byte short
};

struct UrEmulatorOptions {
  std::string host = "127.0.0.1";
  uint16_t rtde_port = 0;       // real: 30004
  uint16_t secondary_port = 0;  // real: 30002
  uint16_t dashboard_port = 0;  // real: 29999
  rtde::ControllerVersion version{3, 15, 7, 106};  // a CB3 (major < 5: 125 Hz, 8 ms)
  double period_s = 0.008;
  // Controller uptime at start: URCL waits for timestamp >= 40 s before it trusts the robot.
  double start_timestamp_s = 100.0;
  Ur10Joints initial_q = (Ur10Joints() << 0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0).finished();
  bool start_running = true;  // powered on, brakes released (robot_mode RUNNING)
  double speed_slider = 1.0;  // initial target_speed_fraction
  double speed_scaling = 1.0;  // the controller's own scaling (speed_scaling output)
  double unlock_delay_s = 5.0;  // a protective stop can be unlocked this long after it
  double power_on_delay_s = 0.3;
  double brake_release_delay_s = 0.3;
  double protective_stop_deceleration = 10.0;  // rad/s^2
  double emergency_stop_deceleration = 20.0;   // rad/s^2
  double script_yield_timeout_s = 0.1;
  Eigen::Isometry3d X_FT = Eigen::Isometry3d::Identity();  // TCP in the flange frame
  UrFaultOptions faults;
};

struct UrEmulatorStatus {
  double timestamp = 0.0;  // s, controller clock
  uint64_t steps = 0;
  Ur10Joints q = Ur10Joints::Zero(), qd = Ur10Joints::Zero(), q_command = Ur10Joints::Zero();
  UrRobotMode robot_mode = UrRobotMode::kRunning;
  UrSafetyMode safety_mode = UrSafetyMode::kNormal;
  UrRuntimeState runtime_state = UrRuntimeState::kStopped;
  std::string program;            // name of the running (or last) program
  std::string last_program_error;  // syntax or runtime error, empty if none
  uint64_t programs_started = 0;
  uint64_t watchdog_stops = 0;
  uint64_t servo_steps = 0;       // controller steps spent in servoj
  double speed_slider = 1.0;
  double speed_scaling = 1.0;
  std::size_t rtde_clients = 0;
  std::string server_errors;  // handler exceptions of the RTDE/script/dashboard servers (bugs)
  std::vector<int32_t> input_int, output_int;      // 48 each
  std::vector<double> input_double, output_double;  // 48 each
};

class UrEmulator {
 public:
  // Starts the servers and the controller thread. `arm` defaults to a KinematicArmModel at
  // options.initial_q. Throws NetworkError if a given port is taken.
  explicit UrEmulator(UrEmulatorOptions options = {}, std::unique_ptr<EmulatedArmModel> arm = nullptr);
  ~UrEmulator();
  UrEmulator(const UrEmulator&) = delete;
  UrEmulator& operator=(const UrEmulator&) = delete;

  const std::string& host() const { return options_.host; }
  uint16_t rtde_port() const;
  uint16_t secondary_port() const;
  uint16_t dashboard_port() const;
  const UrEmulatorOptions& options() const { return options_; }

  UrEmulatorStatus Status() const;
  // Events in order: programs started and ended, errors, faults, dashboard commands.
  std::vector<std::string> Log() const;
  // Blocks until `steps` more controller steps have run (for tests).
  void WaitSteps(uint64_t steps) const;

  // Fault injection, effective at the next controller step.
  void TriggerProtectiveStop(const std::string& reason = "injected protective stop");
  void TriggerEmergencyStop();
  // The person releases the e-stop button: safety NORMAL, robot still POWER_OFF.
  void ReleaseEmergencyStop();
  void DropConnections();
  void SetStaleStream(bool stale);
  void SendMalformedPacket();
  void SetSpeedScaling(double scaling);  // [0, 1]

  // Runs a program as if it had arrived on the script port; returns the syntax error ("" if
  // it was accepted and started).
  std::string RunProgram(const std::string& text);

  // The twin's scene reset (not a UR function): between two controller steps, calls `reset`
  // (which puts the arm model somewhere else at rest and returns where) and makes that the
  // controller's command, so the servo holds the arm there. Refused (returns why) while a
  // servo motion runs or the arm still moves; "" when done.
  std::string ResetArm(const std::function<Ur10Joints()>& reset);

  struct Impl;

 private:
  UrEmulatorOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pb
