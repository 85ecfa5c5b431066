// The URScript control program that lets the PC stream a joint trajectory to a UR controller,
// and the secondary-interface client (TCP 30002) that sends it.
//
// Scheme (the reason is in drivers/README.md): the program runs one loop iteration per
// controller step. Each iteration reads the command and the set-point that the PC writes
// every step through RTDE input registers and, in SERVO, calls servoj(q, t = one period), so
// the PC owns the timing (it slows trajectory progress by the controller's speed fraction)
// and the robot only ever moves to the newest set-point. The program reports that it runs
// with a token in an output register and echoes the last set-point sequence number it
// consumed, and it arms rtde_set_watchdog on the sequence register with action "stop": if
// the PC stops writing, the controller stops the program and the arm. Before that, the
// program itself halts on stale set-points: when the sequence number has not changed for more
// than stale_steps controller steps while servoing, it stops the arm with stopj (a controlled
// deceleration instead of servoing to the last set-point) and ignores servo commands until the
// PC has sent a hold; it reports that in its state register.
//
// Registers, with b = register_base (24 by default, the upper range):
//   input_int_register_b        command: 0 hold (stopj if moving, then wait), 1 servo, 2 exit
//   input_int_register_b+1      set-point sequence number (watched by the watchdog)
//   input_double_register_b..b+5  joint set-point, rad
//   output_int_register_b       token while the program runs, 0 after it exits
//   output_int_register_b+1     sequence number of the last set-point consumed
//   output_int_register_b+2     state: 0 hold, 1 servo, 2 stopped on stale set-points
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

namespace pb {

class TcpStream;
class WakeEvent;

enum class UrControlCommand : int32_t { kHold = 0, kServo = 1, kExit = 2 };
enum class UrControlState : int32_t { kHolding = 0, kServoing = 1, kStaleStopped = 2 };

struct UrControlProgramOptions {
  std::string name = "pickbench_control";  // the def's name: [a-z_][a-z0-9_]*
  int register_base = 24;                  // 0..42 (the block needs 6 doubles, 3 int outputs)
  int32_t token = 0;                       // must be set != 0 (UrMotionDriver picks one)
  double period_s = 0.008;                 // servoj t: the controller step (CB3 8 ms)
  double lookahead_time_s = 0.1;           // servoj, 0.03-0.2 s (UR's range)
  double gain = 300.0;                     // servoj, 100-2000 (UR's range)
  double watchdog_hz = 10.0;               // min input rate before the program stops (ur_rtde's default)
  // Steps without a new set-point while servoing before the program stops the arm: "more than
  // three periods late", as the PC side's staleness rule.
  int stale_steps = 3;
  double stop_deceleration = 4.0;          // rad/s^2, stopj on hold, exit and stop
};

// The program text: "def name():" ... "end" with '\n' line ends, ASCII only. Throws
// pb::CheckError naming the option that is out of range.
std::string MakeControlProgram(const UrControlProgramOptions& options);

// A connection to the secondary interface. Programs are sent as text; a program replaces the
// one running. The controller streams state packages on this socket (10 Hz); a thread reads
// and discards them so the controller never sees a client that stopped reading, and the
// connection stays open as UR recommends (closing right after sending may drop the script).
class SecondaryClient {
 public:
  // Throws pb::NetworkError naming host:port.
  SecondaryClient(const std::string& host, uint16_t port = 30002, double timeout_s = 2.0);
  ~SecondaryClient();
  SecondaryClient(const SecondaryClient&) = delete;
  SecondaryClient& operator=(const SecondaryClient&) = delete;

  // Sends one program (a '\n' is appended if missing). Throws pb::NetworkError.
  void SendProgram(const std::string& program);
  // Bytes received from the controller so far (its state stream).
  uint64_t bytes_received() const { return received_.load(); }
  // Whether the controller closed the connection.
  bool closed() const { return closed_.load(); }
  const std::string& endpoint() const { return endpoint_; }

 private:
  void DrainLoop();

  std::string endpoint_;
  double timeout_s_;
  std::unique_ptr<TcpStream> stream_;
  std::unique_ptr<WakeEvent> wake_;
  std::atomic<uint64_t> received_{0};
  std::atomic<bool> closed_{false};
  std::atomic<bool> stopping_{false};
  std::thread drain_;
};

}  // namespace pb
