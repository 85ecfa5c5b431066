// Client of the UR dashboard server (TCP 29999): newline-terminated text commands with one
// reply line each, after a banner line on connect. Reads the robot, safety and program state
// and stops programs.
//
// Safety rule: PowerOn(), BrakeRelease() and UnlockProtectiveStop() change the state of a
// real arm and exist only to be called on a person's explicit request (a command-line flag,
// a confirmed prompt). Nothing in drivers/ calls them by itself: no driver, no motion
// routine, no error path powers on, releases brakes or unlocks a protective stop.
//
// Errors are pb::DashboardError naming host:port, the command and the reply.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>

#include "drivers/ur/ur_types.h"

namespace pb {

class TcpStream;

class DashboardError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct DashboardOptions {
  std::string host;  // no default
  uint16_t port = 29999;
  double connect_timeout_s = 2.0;
  double reply_timeout_s = 2.0;
};

// "programState" reply: state and the loaded program's name.
struct UrProgramState {
  UrRuntimeState state = UrRuntimeState::kStopped;  // STOPPED, PLAYING or PAUSED
  std::string program;
};

// Reply parsers, exposed for the tests; each throws DashboardError quoting the reply.
UrRobotMode ParseRobotModeReply(const std::string& reply);      // "Robotmode: RUNNING"
UrSafetyMode ParseSafetyModeReply(const std::string& reply);    // "Safetymode: NORMAL"
UrProgramState ParseProgramStateReply(const std::string& reply);  // "PLAYING prog.urp"
bool ParseRunningReply(const std::string& reply);                 // "Program running: true"

class DashboardClient {
 public:
  // Connects and reads the banner; throws DashboardError if it does not start with
  // "Connected: Universal Robots Dashboard Server".
  explicit DashboardClient(DashboardOptions options);
  ~DashboardClient();
  DashboardClient(const DashboardClient&) = delete;
  DashboardClient& operator=(const DashboardClient&) = delete;

  const std::string& banner() const { return banner_; }
  const std::string& endpoint() const { return endpoint_; }

  // Sends one command line and returns the reply line.
  std::string Send(const std::string& command);

  UrRobotMode RobotMode();
  UrSafetyMode SafetyMode();
  UrProgramState ProgramState();
  bool Running();
  // Stops the running program ("stop" -> "Stopped"); the arm decelerates and holds.
  void Stop();

  // Only on explicit request (see the header comment). Each checks the documented reply
  // ("Powering on", "Brake releasing", "Protective stop releasing") and throws otherwise;
  // none waits for the mode change: poll RobotMode()/SafetyMode() for that.
  void PowerOn();
  void BrakeRelease();
  void UnlockProtectiveStop();
  void CloseSafetyPopup();

 private:
  std::string Expect(const std::string& command, const std::string& reply_prefix);

  DashboardOptions options_;
  std::string endpoint_;
  std::unique_ptr<TcpStream> stream_;
  std::string banner_;
};

}  // namespace pb
