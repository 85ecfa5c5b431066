// RTDE client for a UR controller (TCP 30004, protocol v2): negotiates the protocol, reads the
// controller version, sets up the output recipe the harness needs at the controller rate and
// two input recipes (a block of input int/double registers, and the speed slider), then
// streams. A reader thread keeps the newest state with its local arrival time; a caller can
// wait for the next package and ask whether the stream is stale.
//
// Nothing here moves the arm by itself: the registers only mean something to the control
// program (drivers/ur/urscript.h) that UrMotionDriver sends.
//
// Errors are pb::RtdeError whose message starts with "host:port: ".
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "drivers/ur/rtde_protocol.h"
#include "pipeline/robot/ur10_kinematics.h"

namespace pb {

class TcpStream;
class WakeEvent;

class RtdeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RtdeClientOptions {
  std::string host;  // no default: the controller's address must be given
  uint16_t port = 30004;
  // Output rate (Hz). A CB3 (major version < 5) streams at most 125 Hz, an e-Series 500 Hz;
  // a higher request is refused before it is sent.
  double frequency_hz = 125.0;
  double connect_timeout_s = 2.0;
  double reply_timeout_s = 1.0;  // per setup reply; the official client waits 1 s too
  double write_timeout_s = 0.2;
  // First register of the harness's block. 24-47 is the "upper range" left free by fieldbus
  // adapters and other RTDE clients (DRIVER_FACTS.md); 0 selects the lower range.
  int register_base = 24;
  int input_int_count = 2;      // input_int_register_[base, base + n)
  int input_double_count = 6;   // input_double_register_[base, base + n)
  int output_int_count = 2;     // output_int_register_[base, base + n)
  int output_double_count = 0;  // output_double_register_[base, base + n)
  // Set up the speed slider inputs (one client at a time may hold them: IN_USE otherwise).
  bool speed_slider = true;
  // Late by more than this many periods (age > (1 + stale_periods) periods) = stale.
  double stale_periods = 3.0;
  // More output fields, kept as raw values in UrRobotState::extra in this order.
  std::vector<std::string> extra_outputs;
};

// One output package, converted. Units SI: rad, rad/s, m, s.
struct UrRobotState {
  double timestamp = 0.0;  // s, controller uptime
  Ur10Joints actual_q = Ur10Joints::Zero();
  Ur10Joints actual_qd = Ur10Joints::Zero();
  Ur10Joints target_q = Ur10Joints::Zero();
  rtde::Vector6d actual_tcp_pose{};  // x, y, z (m), rx, ry, rz (axis-angle, rad) in the base
  int32_t robot_mode = 0;            // UrRobotMode
  int32_t safety_mode = 0;           // UrSafetyMode
  uint32_t safety_status_bits = 0;
  uint32_t robot_status_bits = 0;
  uint32_t runtime_state = 0;  // UrRuntimeState
  double speed_scaling = 0.0;          // [0, 1], the controller's own slowdown
  double target_speed_fraction = 0.0;  // [0, 1], the speed slider
  std::vector<int32_t> output_int;     // output_int_register_[base ...]
  std::vector<double> output_double;   // output_double_register_[base ...]
  std::vector<rtde::FieldValue> extra;
  std::chrono::steady_clock::time_point received;  // local arrival time
  uint64_t sequence = 0;                           // 1 for the first package, then +1

  // speed_scaling * target_speed_fraction: how fast the controller's motion time runs.
  double SpeedFraction() const;
};

// The output fields every state has, in recipe order (before the registers and extras).
const std::vector<std::string>& RtdeStateFieldNames();

class RtdeClient {
 public:
  // Connects and sets everything up (V, v, O, I, I); throws RtdeError naming host:port and
  // the step (refused protocol, a too-high frequency, NOT_FOUND / IN_USE fields, timeouts).
  explicit RtdeClient(RtdeClientOptions options);
  // Pauses (best effort) and closes; joins the reader thread.
  ~RtdeClient();
  RtdeClient(const RtdeClient&) = delete;
  RtdeClient& operator=(const RtdeClient&) = delete;

  const RtdeClientOptions& options() const { return options_; }
  const std::string& endpoint() const { return endpoint_; }  // "host:port"
  const rtde::ControllerVersion& controller_version() const { return version_; }
  const rtde::Recipe& output_recipe() const { return output_recipe_; }
  const rtde::Recipe& register_recipe() const { return register_recipe_; }
  const rtde::Recipe& speed_slider_recipe() const { return slider_recipe_; }
  double period_s() const { return 1.0 / options_.frequency_hz; }

  // Starts / pauses the output stream (S / P); throws RtdeError if refused or on timeout.
  void Start();
  void Pause();

  // The newest state, if any arrived.
  std::optional<UrRobotState> Latest() const;
  // Waits up to timeout_s for a state with sequence > after; nullopt on timeout. Throws
  // RtdeError when the stream has failed (closed, malformed, ...).
  std::optional<UrRobotState> WaitNext(uint64_t after, double timeout_s) const;

  // Seconds since the newest package arrived (infinity before the first).
  double Age(std::chrono::steady_clock::time_point now = std::chrono::steady_clock::now()) const;
  // Late by more than stale_periods periods.
  bool IsStale(std::chrono::steady_clock::time_point now = std::chrono::steady_clock::now()) const;
  double stale_after_s() const { return (1.0 + options_.stale_periods) * period_s(); }

  // Why the stream stopped (empty while healthy).
  bool failed() const { return failed_.load(); }
  std::string failure() const;

  // One package of the register recipe: input_count ints, then doubles. Throws RtdeError on a
  // count mismatch, a non-finite double or a write failure.
  void SendRegisters(std::span<const int32_t> ints, std::span<const double> doubles);
  // The speed slider: fraction in [0, 1] (else RtdeError; also without the slider recipe).
  void SetSpeedSlider(double fraction);

  // Text messages the controller sent ('M'), oldest first; clears them.
  std::vector<rtde::TextMessage> TakeTextMessages();

 private:
  void Send(const rtde::Message& m);
  rtde::Message ReadReplySync(rtde::MessageType type, const char* step);
  bool AwaitControlReply(rtde::MessageType type, const char* step);
  void ReaderLoop();
  void Handle(const rtde::Message& m);
  void Fail(const std::string& why);

  RtdeClientOptions options_;
  std::string endpoint_;
  std::unique_ptr<TcpStream> stream_;
  std::unique_ptr<WakeEvent> wake_;
  rtde::MessageSplitter splitter_;
  rtde::ControllerVersion version_;
  rtde::Recipe output_recipe_, register_recipe_, slider_recipe_;

  std::mutex write_mutex_;
  mutable std::mutex mutex_;
  mutable std::condition_variable cv_;
  std::optional<UrRobotState> latest_;
  uint64_t sequence_ = 0;
  std::deque<rtde::TextMessage> texts_;
  std::deque<std::pair<rtde::MessageType, bool>> control_replies_;
  std::string failure_;
  std::atomic<bool> failed_{false};
  std::atomic<bool> stopping_{false};
  std::thread reader_;
};

}  // namespace pb
