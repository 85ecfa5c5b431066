// The UR controller's mode codes as RTDE reports them (robot_mode, safety_mode,
// runtime_state, status bits) and as the dashboard names them, shared by the clients and the
// emulated controller. Values from URCL's datatypes.h / data_package.h (DRIVER_FACTS.md,
// section 1), CB3 numbering.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace pb {

enum class UrRobotMode : int32_t {
  kNoController = -1,
  kDisconnected = 0,
  kConfirmSafety = 1,
  kBooting = 2,
  kPowerOff = 3,
  kPowerOn = 4,
  kIdle = 5,
  kBackdrive = 6,
  kRunning = 7,
  kUpdatingFirmware = 8,
};

enum class UrSafetyMode : int32_t {
  kNormal = 1,
  kReduced = 2,
  kProtectiveStop = 3,
  kRecovery = 4,
  kSafeguardStop = 5,
  kSystemEmergencyStop = 6,
  kRobotEmergencyStop = 7,
  kViolation = 8,
  kFault = 9,
  kValidateJointId = 10,
  kUndefined = 11,
};

enum class UrRuntimeState : uint32_t {
  kStopping = 0,
  kStopped = 1,
  kPlaying = 2,
  kPausing = 3,
  kPaused = 4,
  kResuming = 5,
};

// robot_status_bits and safety_status_bits (RTDE outputs, UINT32).
inline constexpr uint32_t kUrRobotStatusPowerOn = 1u << 0;
inline constexpr uint32_t kUrRobotStatusProgramRunning = 1u << 1;
inline constexpr uint32_t kUrSafetyStatusNormal = 1u << 0;
inline constexpr uint32_t kUrSafetyStatusReduced = 1u << 1;
inline constexpr uint32_t kUrSafetyStatusProtectiveStopped = 1u << 2;
inline constexpr uint32_t kUrSafetyStatusRecovery = 1u << 3;
inline constexpr uint32_t kUrSafetyStatusSafeguardStopped = 1u << 4;
inline constexpr uint32_t kUrSafetyStatusSystemEmergencyStopped = 1u << 5;
inline constexpr uint32_t kUrSafetyStatusRobotEmergencyStopped = 1u << 6;
inline constexpr uint32_t kUrSafetyStatusEmergencyStopped = 1u << 7;
inline constexpr uint32_t kUrSafetyStatusViolation = 1u << 8;
inline constexpr uint32_t kUrSafetyStatusFault = 1u << 9;
inline constexpr uint32_t kUrSafetyStatusStoppedDueToSafety = 1u << 10;

// Dashboard spellings: "RUNNING", "PROTECTIVE_STOP", "PLAYING", ... Unknown codes print as
// "UNKNOWN(<n>)".
std::string ToString(UrRobotMode mode);
std::string ToString(UrSafetyMode mode);
std::string ToString(UrRuntimeState state);
std::optional<UrRobotMode> ParseUrRobotMode(std::string_view name);
std::optional<UrSafetyMode> ParseUrSafetyMode(std::string_view name);

// A mode code with its name, e.g. "3 (PROTECTIVE_STOP)".
std::string DescribeRobotMode(int32_t code);
std::string DescribeSafetyMode(int32_t code);
std::string DescribeRuntimeState(uint32_t code);

// The two e-stop safety modes (system and robot).
inline bool IsEmergencyStop(int32_t safety_mode) {
  return safety_mode == static_cast<int32_t>(UrSafetyMode::kSystemEmergencyStop) ||
         safety_mode == static_cast<int32_t>(UrSafetyMode::kRobotEmergencyStop);
}

}  // namespace pb
