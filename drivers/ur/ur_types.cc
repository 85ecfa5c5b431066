#include "drivers/ur/ur_types.h"

#include <array>
#include <utility>

namespace pb {

namespace {

constexpr std::array<std::pair<int32_t, std::string_view>, 10> kRobotModes = {{
    {-1, "NO_CONTROLLER"},
    {0, "DISCONNECTED"},
    {1, "CONFIRM_SAFETY"},
    {2, "BOOTING"},
    {3, "POWER_OFF"},
    {4, "POWER_ON"},
    {5, "IDLE"},
    {6, "BACKDRIVE"},
    {7, "RUNNING"},
    {8, "UPDATING_FIRMWARE"},
}};

constexpr std::array<std::pair<int32_t, std::string_view>, 11> kSafetyModes = {{
    {1, "NORMAL"},
    {2, "REDUCED"},
    {3, "PROTECTIVE_STOP"},
    {4, "RECOVERY"},
    {5, "SAFEGUARD_STOP"},
    {6, "SYSTEM_EMERGENCY_STOP"},
    {7, "ROBOT_EMERGENCY_STOP"},
    {8, "VIOLATION"},
    {9, "FAULT"},
    {10, "VALIDATE_JOINT_ID"},
    {11, "UNDEFINED_SAFETY_MODE"},
}};

constexpr std::array<std::pair<int32_t, std::string_view>, 6> kRuntimeStates = {{
    {0, "STOPPING"},
    {1, "STOPPED"},
    {2, "PLAYING"},
    {3, "PAUSING"},
    {4, "PAUSED"},
    {5, "RESUMING"},
}};

template <std::size_t N>
std::string Name(const std::array<std::pair<int32_t, std::string_view>, N>& table, int64_t code) {
  for (const auto& [c, n] : table) {
    if (c == code) return std::string(n);
  }
  return "UNKNOWN(" + std::to_string(code) + ")";
}

template <std::size_t N>
std::optional<int32_t> Code(const std::array<std::pair<int32_t, std::string_view>, N>& table,
                            std::string_view name) {
  for (const auto& [c, n] : table) {
    if (n == name) return c;
  }
  return std::nullopt;
}

}  // namespace

std::string ToString(UrRobotMode mode) { return Name(kRobotModes, static_cast<int32_t>(mode)); }
std::string ToString(UrSafetyMode mode) { return Name(kSafetyModes, static_cast<int32_t>(mode)); }
std::string ToString(UrRuntimeState state) {
  return Name(kRuntimeStates, static_cast<int64_t>(state));
}

std::optional<UrRobotMode> ParseUrRobotMode(std::string_view name) {
  if (auto c = Code(kRobotModes, name)) return static_cast<UrRobotMode>(*c);
  return std::nullopt;
}

std::optional<UrSafetyMode> ParseUrSafetyMode(std::string_view name) {
  // CB3 dashboards print the undefined mode as "UNDEFINED_SAFETY_MODE"; accept "UNDEFINED".
  if (name == "UNDEFINED") return UrSafetyMode::kUndefined;
  if (auto c = Code(kSafetyModes, name)) return static_cast<UrSafetyMode>(*c);
  return std::nullopt;
}

std::string DescribeRobotMode(int32_t code) {
  return std::to_string(code) + " (" + Name(kRobotModes, code) + ")";
}
std::string DescribeSafetyMode(int32_t code) {
  return std::to_string(code) + " (" + Name(kSafetyModes, code) + ")";
}
std::string DescribeRuntimeState(uint32_t code) {
  return std::to_string(code) + " (" + Name(kRuntimeStates, code) + ")";
}

}  // namespace pb
