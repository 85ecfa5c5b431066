// OnRobot RG2 gripper over Modbus TCP through the Compute Box, with libmodbus. Register map
// (holding registers, 0-based PDU addresses, unit 65; DRIVER_FACTS.md section 4):
//   0 target force (0.1 N, 0-400)   1 target width (0.1 mm, 0-1100)   2 control (1 grip,
//   8 stop, 16 grip with offset)   258 fingertip offset (0.1 mm, signed)   267 width (0.1 mm)
//   268 status (bit 0 busy, 1 grip detected, 3 S1 triggered, 5 S2 triggered, 6 safety error)
//   275 width with offset (0.1 mm)
// The gripper ignores commands while busy, so Grip() waits for not-busy first, and Move()
// polls until the motion ended. Units at this API are SI (m, N).
//
// Errors are pb::Rg2Error naming host:port, the unit, the register and the libmodbus reason.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

struct _modbus;

namespace pb {

class Rg2Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr int kRg2DefaultUnit = 65;
inline constexpr int kRg2RegTargetForce = 0;
inline constexpr int kRg2RegTargetWidth = 1;
inline constexpr int kRg2RegControl = 2;
inline constexpr int kRg2RegFingertipOffset = 258;
inline constexpr int kRg2RegWidth = 267;
inline constexpr int kRg2RegStatus = 268;
inline constexpr int kRg2RegWidthWithOffset = 275;
inline constexpr int kRg2RegProductCode = 1536;
inline constexpr uint16_t kRg2ControlGrip = 1;
inline constexpr uint16_t kRg2ControlStop = 8;
inline constexpr uint16_t kRg2ControlGripWithOffset = 16;
inline constexpr uint16_t kRg2StatusBusy = 1u << 0;
inline constexpr uint16_t kRg2StatusGripDetected = 1u << 1;
inline constexpr uint16_t kRg2StatusS1Pushed = 1u << 2;
inline constexpr uint16_t kRg2StatusS1Triggered = 1u << 3;
inline constexpr uint16_t kRg2StatusS2Pushed = 1u << 4;
inline constexpr uint16_t kRg2StatusS2Triggered = 1u << 5;
inline constexpr uint16_t kRg2StatusSafetyError = 1u << 6;
inline constexpr int kRg2MaxWidthTenthMm = 1100;  // 110 mm
inline constexpr int kRg2MaxForceTenthN = 400;    // 40 N

struct Rg2Options {
  std::string host;  // no default: the Compute Box's address
  uint16_t port = 502;
  int unit = kRg2DefaultUnit;
  double response_timeout_s = 0.5;  // per request
  double poll_interval_s = 0.02;    // status polling in Move()
};

// Registers 258..275 in one read.
struct Rg2Status {
  double fingertip_offset_m = 0.0;
  double width_m = 0.0;              // between the aluminium fingers, no offset
  double width_with_offset_m = 0.0;
  uint16_t status = 0;
  bool busy() const { return status & kRg2StatusBusy; }
  bool grip_detected() const { return status & kRg2StatusGripDetected; }
  bool safety_error() const { return status & kRg2StatusSafetyError; }
  bool safety_switch_triggered() const {
    return status & (kRg2StatusS1Triggered | kRg2StatusS2Triggered);
  }
};
// "busy, grip detected, safety error" etc.
std::string DescribeRg2Status(uint16_t status);

// A command after clamping to the gripper's ranges.
struct Rg2Command {
  uint16_t force_tenth_n = 0;
  uint16_t width_tenth_mm = 0;
  uint16_t control = kRg2ControlGrip;
  bool clamped = false;  // width or force was outside the range
};
// Converts and clamps width (m) to 0-1100 (0.1 mm) and force (N) to 0-400 (0.1 N). Throws
// Rg2Error for NaN or infinite values.
Rg2Command MakeRg2Command(double width_m, double force_n, bool with_offset);

enum class Rg2MoveStatus {
  kReached,      // stopped at the target width (within the tolerance), no grip
  kGripped,      // stopped on an object: grip detected
  kTimeout,      // still busy when the timeout passed
  kSafetyError,  // status bit 6 (or a triggered safety switch): needs a power cycle
  kStoppedShort, // not busy, no grip, but away from the target (blocked, or a stop)
};
std::string ToString(Rg2MoveStatus status);

struct Rg2MoveResult {
  Rg2MoveStatus status = Rg2MoveStatus::kReached;
  Rg2Status final_status;
  Rg2Command command;
  double elapsed_s = 0.0;
  std::string message;
};

class Rg2Client {
 public:
  // Connects and reads the status once (which checks the unit answers). Throws Rg2Error.
  explicit Rg2Client(Rg2Options options);
  ~Rg2Client();
  Rg2Client(const Rg2Client&) = delete;
  Rg2Client& operator=(const Rg2Client&) = delete;

  const std::string& endpoint() const { return endpoint_; }

  Rg2Status ReadStatus();
  uint16_t ReadProductCode();  // RG2 0x20, RG6 0x21, RG2-FT 0x22 (register 1536)

  // Writes [force, width, control] to registers 0..2 in one function-16 request. Refuses
  // (Rg2Error) while the gripper reports busy or a safety error, since it would ignore it.
  Rg2Command SendGrip(double width_m, double force_n, bool with_offset = false);
  // Control = 8 (stop), sent whatever the state.
  void SendStop();
  // Writes 2 to register 0 of unit 63: power-cycles the tools, which clears a latched safety
  // error or safety-switch trigger. Like unlocking a protective stop, this is for a person's
  // explicit request after the cause was cleared; nothing in drivers/ calls it by itself.
  void PowerCycleTools();

  // Waits up to timeout_s for not-busy, sends the grip, then polls until the motion ended.
  // Modbus failures (timeouts, closed connection) throw Rg2Error; gripper outcomes are in the
  // result. width_tolerance_m decides kReached vs kStoppedShort.
  Rg2MoveResult Move(double width_m, double force_n, double timeout_s,
                     double width_tolerance_m = 0.002);

 private:
  [[noreturn]] void Fail(const std::string& what, int reg, int count);
  void Reconnect();

  Rg2Options options_;
  std::string endpoint_;
  _modbus* ctx_ = nullptr;
  bool connected_ = false;
};

}  // namespace pb
