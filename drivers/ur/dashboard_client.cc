#include "drivers/ur/dashboard_client.h"

#include <algorithm>

#include "drivers/net/tcp.h"

namespace pb {

namespace {

constexpr const char* kBanner = "Connected: Universal Robots Dashboard Server";

std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s.substr(0, 120)) {
    const auto u = static_cast<unsigned char>(c);
    out += (u >= 0x20 && u < 0x7f) ? c : '?';
  }
  if (s.size() > 120) out += "...";
  return out + "'";
}

bool StartsWith(const std::string& s, const std::string& prefix) {
  return s.size() >= prefix.size() && std::equal(prefix.begin(), prefix.end(), s.begin());
}

// "Key: VALUE" -> "VALUE" (trimmed); throws naming the expected key.
std::string ValueAfter(const std::string& reply, const std::string& key) {
  if (!StartsWith(reply, key)) {
    throw DashboardError("dashboard: expected a reply starting with '" + key + "', got " +
                         Quote(reply));
  }
  std::string v = reply.substr(key.size());
  const auto b = v.find_first_not_of(' ');
  const auto e = v.find_last_not_of(' ');
  return b == std::string::npos ? std::string() : v.substr(b, e - b + 1);
}

}  // namespace

UrRobotMode ParseRobotModeReply(const std::string& reply) {
  const std::string v = ValueAfter(reply, "Robotmode:");
  if (auto m = ParseUrRobotMode(v)) return *m;
  throw DashboardError("dashboard: unknown robot mode in " + Quote(reply));
}

UrSafetyMode ParseSafetyModeReply(const std::string& reply) {
  const std::string v = ValueAfter(reply, "Safetymode:");
  if (auto m = ParseUrSafetyMode(v)) return *m;
  throw DashboardError("dashboard: unknown safety mode in " + Quote(reply));
}

UrProgramState ParseProgramStateReply(const std::string& reply) {
  const auto space = reply.find(' ');
  const std::string state = reply.substr(0, space);
  UrProgramState ps;
  if (state == "STOPPED") {
    ps.state = UrRuntimeState::kStopped;
  } else if (state == "PLAYING") {
    ps.state = UrRuntimeState::kPlaying;
  } else if (state == "PAUSED") {
    ps.state = UrRuntimeState::kPaused;
  } else {
    throw DashboardError("dashboard: programState reply must start with STOPPED, PLAYING or "
                         "PAUSED, got " + Quote(reply));
  }
  if (space != std::string::npos) ps.program = reply.substr(space + 1);
  return ps;
}

bool ParseRunningReply(const std::string& reply) {
  const std::string v = ValueAfter(reply, "Program running:");
  if (v == "true" || v == "True") return true;
  if (v == "false" || v == "False") return false;
  throw DashboardError("dashboard: expected true or false in " + Quote(reply));
}

DashboardClient::DashboardClient(DashboardOptions options)
    : options_(std::move(options)), endpoint_(options_.host + ":" + std::to_string(options_.port)) {
  if (options_.host.empty()) throw DashboardError("dashboard: no controller host given");
  try {
    stream_ = std::make_unique<TcpStream>(
        TcpStream::Connect(options_.host, options_.port, options_.connect_timeout_s));
    banner_ = stream_->ReadLine(options_.reply_timeout_s);
  } catch (const NetworkError& e) {
    throw DashboardError(std::string("dashboard connect: ") + e.what());
  }
  if (!StartsWith(banner_, kBanner)) {
    throw DashboardError(endpoint_ + ": dashboard: unexpected banner " + Quote(banner_) +
                         " (not a UR dashboard server?)");
  }
}

DashboardClient::~DashboardClient() = default;

std::string DashboardClient::Send(const std::string& command) {
  if (command.empty() || command.find('\n') != std::string::npos) {
    throw DashboardError(endpoint_ + ": dashboard: a command is one non-empty line, got " +
                         Quote(command));
  }
  try {
    stream_->WriteAll(command + "\n", options_.reply_timeout_s);
    return stream_->ReadLine(options_.reply_timeout_s);
  } catch (const NetworkError& e) {
    throw DashboardError(std::string("dashboard '") + command + "': " + e.what());
  }
}

std::string DashboardClient::Expect(const std::string& command, const std::string& prefix) {
  const std::string reply = Send(command);
  if (!StartsWith(reply, prefix)) {
    throw DashboardError(endpoint_ + ": dashboard '" + command + "' failed: expected '" + prefix +
                         "', got " + Quote(reply));
  }
  return reply;
}

UrRobotMode DashboardClient::RobotMode() {
  const std::string reply = Send("robotmode");
  try {
    return ParseRobotModeReply(reply);
  } catch (const DashboardError& e) {
    throw DashboardError(endpoint_ + ": " + e.what());
  }
}

UrSafetyMode DashboardClient::SafetyMode() {
  const std::string reply = Send("safetymode");
  try {
    return ParseSafetyModeReply(reply);
  } catch (const DashboardError& e) {
    throw DashboardError(endpoint_ + ": " + e.what());
  }
}

UrProgramState DashboardClient::ProgramState() {
  const std::string reply = Send("programState");
  try {
    return ParseProgramStateReply(reply);
  } catch (const DashboardError& e) {
    throw DashboardError(endpoint_ + ": " + e.what());
  }
}

bool DashboardClient::Running() {
  const std::string reply = Send("running");
  try {
    return ParseRunningReply(reply);
  } catch (const DashboardError& e) {
    throw DashboardError(endpoint_ + ": " + e.what());
  }
}

void DashboardClient::Stop() { Expect("stop", "Stopped"); }
void DashboardClient::PowerOn() { Expect("power on", "Powering on"); }
void DashboardClient::BrakeRelease() { Expect("brake release", "Brake releasing"); }
void DashboardClient::UnlockProtectiveStop() {
  Expect("unlock protective stop", "Protective stop releasing");
}
void DashboardClient::CloseSafetyPopup() { Expect("close safety popup", "closing safety popup"); }

}  // namespace pb
