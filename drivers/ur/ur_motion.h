// Moving a UR arm along a planned JointTrajectory through RTDE and the control program of
// drivers/ur/urscript.h: the piece a RealArm (pipeline/robot.h Arm) wraps.
//
// A control loop thread runs for every RTDE package: it writes the command and set-point
// registers each controller step, while idle too, so the program's watchdog only fires when
// the PC really stops. Follow() hands a trajectory to that loop and waits. Trajectory time
// advances by the controller's timestamp step times speed_scaling * target_speed_fraction, so
// a slowed controller (speed slider, reduced mode) slows the trajectory instead of lagging
// behind it.
//
// Safety (on always): motion starts and continues only with robot_mode RUNNING, safety_mode
// NORMAL, the control program running (its token in the output register) and fresh data;
// anything else ends the motion with the reason and holds the arm. Stale data (late by more
// than three periods), a lost connection, a protective stop, an e-stop, a stopped program or a
// timeout all end as a MotionResult, never as a hang. This driver never powers on, releases
// brakes or unlocks a protective stop (see drivers/ur/dashboard_client.h).
#pragma once

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "drivers/ur/rtde_client.h"
#include "drivers/ur/urscript.h"
#include "pipeline/robot/robot.h"
#include "pipeline/robot/trajectory.h"

namespace pb {

struct UrMotionOptions {
  RtdeClientOptions rtde;              // host, port 30004, 125 Hz, registers 24..
  uint16_t secondary_port = 30002;
  UrControlProgramOptions program;     // token 0 here = choose one at random per session
  double program_start_timeout_s = 2.0;  // for the token to appear
  double start_tolerance_rad = 0.01;   // trajectory start vs measured q (MoveIt's default)
  double goal_tolerance_rad = 0.002;   // per joint, at the end
  double settle_speed_rad_s = 0.01;    // per joint, at the end
};

// One sample of a Follow() for analysis: trajectory time, the set-point sent, the measured q.
struct UrFollowSample {
  double controller_time = 0.0;  // s, RTDE timestamp
  double trajectory_time = 0.0;  // s
  Ur10Joints setpoint = Ur10Joints::Zero();
  Ur10Joints actual_q = Ur10Joints::Zero();
};

class UrMotionDriver {
 public:
  // Connects RTDE (streaming) and the secondary interface; sends nothing that moves. Throws
  // RtdeError / NetworkError naming host:port.
  explicit UrMotionDriver(UrMotionOptions options);
  // Sends exit to the program (the arm stops with stopj) and closes everything.
  ~UrMotionDriver();
  UrMotionDriver(const UrMotionDriver&) = delete;
  UrMotionDriver& operator=(const UrMotionDriver&) = delete;

  // Sends the control program and waits until it reports its token. Throws RtdeError with
  // the controller's modes and last text message if it does not start (robot not RUNNING,
  // safety stop, script rejected).
  void StartProgram();
  bool ProgramRunning() const;
  int32_t token() const { return options_.program.token; }

  // Follows the trajectory (which must start at the measured configuration within
  // start_tolerance_rad). Blocks until it ended and settled (kOk), Stop() was called or a
  // protective/safeguard stop or reduced mode happened (kStopped), the timeout of controller
  // time passed (kTimeout), or a fault (kFault: e-stop, robot not RUNNING, program stopped,
  // stale data, connection lost). The arm is told to hold in every case but kOk's.
  // If `samples` is given it receives one entry per controller step.
  MotionResult Follow(const JointTrajectory& trajectory, double timeout_s,
                      std::vector<UrFollowSample>* samples = nullptr);
  // Holds still for `seconds` of controller time, with the same checks.
  MotionResult Hold(double seconds);
  // Ends a Follow()/Hold() in progress with kStopped; thread-safe.
  void Stop();

  // The speed slider, [0, 1] (the cell file's speed fraction goes here).
  void SetSpeedSlider(double fraction);

  // The newest state; throws RtdeError when none arrived or the stream failed.
  UrRobotState State() const;
  RtdeClient& rtde() { return *rtde_; }

  // A ready-to-move check: empty when motion may start, else the reason.
  std::string NotReadyReason(const UrRobotState& s) const;

 private:
  struct Motion;
  void ControlLoop();
  MotionResult Run(std::shared_ptr<Motion> motion);
  void SendCommand(UrControlCommand cmd, const Ur10Joints& q);
  std::string ControllerContext(const UrRobotState& s);

  UrMotionOptions options_;
  std::unique_ptr<RtdeClient> rtde_;
  std::unique_ptr<SecondaryClient> secondary_;
  int32_t sequence_ = 0;
  Ur10Joints hold_q_ = Ur10Joints::Zero();
  bool have_hold_q_ = false;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::shared_ptr<Motion> motion_;
  std::atomic<bool> stop_requested_{false};
  std::atomic<bool> exiting_{false};
  std::string link_failure_;  // set when the stream went stale or failed
  std::thread loop_;
};

}  // namespace pb
