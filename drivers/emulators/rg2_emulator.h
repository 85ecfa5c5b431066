// A loopback emulation of an OnRobot Compute Box with one RG2 (Modbus TCP server through
// libmodbus, unit 65): the holding registers of drivers/rg2/rg2_modbus.h, busy while the
// fingers move, grip detected when they stop on an object, commands ignored while busy or
// after a safety error, exception 0x0B (gateway target failed) for another unit, and illegal
// address / function exceptions outside the RG2's map. Writing 2 to register 0 of unit 63
// power-cycles the tool and clears a safety error (DRIVER_FACTS.md section 4).
//
// The fingers are an EmulatedGripperModel (kinematic by default; the twin passes the MuJoCo
// fingers). Faults, from options or by call: a safety error (status bit 6) some time after
// the first grip, slow replies, missing replies, dropped connections. One server thread;
// the destructor stops it and closes every socket.
//
// Modelling choices (not RG2 facts): the width with offset is width - 2 x fingertip offset;
// a grip-with-offset command targets width = target + 2 x offset; out-of-range targets are
// clamped to 0-1100 / 0-400.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "drivers/emulators/models.h"

// libmodbus's types (modbus.h stays in the .cc).
struct _modbus;
struct _modbus_mapping_t;

namespace pb {

struct Rg2FaultOptions {
  double safety_error_after_s = -1.0;  // after the first accepted grip; < 0 = never
  double reply_delay_s = 0.0;          // every reply this late
  bool drop_replies = false;           // requests get no reply at all
};

struct Rg2EmulatorOptions {
  std::string host = "127.0.0.1";
  uint16_t port = 0;  // real: 502; 0 = a free port
  int unit = 65;
  double fingertip_offset_m = 0.0045;  // per finger; a chosen value
  double initial_width_m = 0.1;
  double finger_speed_m_s = 0.1;
  uint16_t product_code = 0x20;  // RG2
  double step_s = 0.005;         // finger model step
  Rg2FaultOptions faults;
};

struct Rg2EmulatorStatus {
  double width_m = 0.0;
  bool busy = false;
  bool grip_detected = false;
  bool safety_error = false;
  double target_width_m = 0.0;
  double target_force_n = 0.0;
  uint64_t requests = 0;
  uint64_t commands_accepted = 0;
  uint64_t commands_ignored = 0;  // while busy or in a safety error
  std::size_t clients = 0;
};

class Rg2Emulator {
 public:
  explicit Rg2Emulator(Rg2EmulatorOptions options = {},
                       std::unique_ptr<EmulatedGripperModel> model = nullptr);
  ~Rg2Emulator();
  Rg2Emulator(const Rg2Emulator&) = delete;
  Rg2Emulator& operator=(const Rg2Emulator&) = delete;

  uint16_t port() const { return port_; }
  const std::string& host() const { return options_.host; }
  Rg2EmulatorStatus Status() const;

  void SetSafetyError(bool on);
  void SetReplyDelay(double seconds);
  void SetDropReplies(bool on);
  void DropConnections();
  // Runs `f` on the gripper model in the server's lock (e.g. to place an object).
  void WithModel(const std::function<void(EmulatedGripperModel&)>& f);

 private:
  void Loop();
  void Handle(int fd, const uint8_t* query, int length);
  void UpdateReadRegisters();

  Rg2EmulatorOptions options_;
  std::unique_ptr<EmulatedGripperModel> model_;
  ::_modbus* ctx_ = nullptr;
  ::_modbus_mapping_t* mapping_ = nullptr;
  int listen_fd_ = -1;
  int wake_fd_ = -1;
  uint16_t port_ = 0;

  mutable std::mutex mutex_;
  EmulatedGripperState state_;
  bool safety_error_ = false;
  double fingertip_offset_m_ = 0.0;
  double target_width_ = 0.0, target_force_ = 0.0;
  double first_grip_at_ = -1.0;
  bool safety_fault_fired_ = false;
  uint64_t requests_ = 0, accepted_ = 0, ignored_ = 0;
  std::size_t clients_ = 0;
  bool drop_pending_ = false;
  double clock_ = 0.0;  // s since start (steady clock)

  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace pb
