#include "pipeline/robot/robot.h"

namespace pb {

std::string ToString(MotionStatus status) {
  switch (status) {
    case MotionStatus::kOk: return "ok";
    case MotionStatus::kTimeout: return "timeout";
    case MotionStatus::kStopped: return "stopped";
    case MotionStatus::kFault: return "fault";
  }
  return "?";
}

std::string ToString(StopCause cause) {
  switch (cause) {
    case StopCause::kNone: return "none";
    case StopCause::kContact: return "contact";
    case StopCause::kProtectiveStop: return "protective_stop";
    case StopCause::kEmergencyStop: return "emergency_stop";
    case StopCause::kStopRequested: return "stop_requested";
    case StopCause::kSafetyLimit: return "safety_limit";
    case StopCause::kConnectionLost: return "connection_lost";
    case StopCause::kStaleData: return "stale_data";
    case StopCause::kControllerFault: return "controller_fault";
    case StopCause::kStartMismatch: return "start_mismatch";
  }
  return "?";
}

}  // namespace pb
