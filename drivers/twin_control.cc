#include "drivers/twin_control.h"

#include "drivers/net/tcp.h"

namespace pb {

TwinControlClient::TwinControlClient(std::string host, uint16_t port, double connect_timeout_s)
    : host_(std::move(host)), port_(port), endpoint_(host_ + ":" + std::to_string(port_)) {
  try {
    stream_ = std::make_unique<TcpStream>(TcpStream::Connect(host_, port_, connect_timeout_s));
  } catch (const NetworkError& e) {
    throw TwinControlError("connection", std::string("twin control: ") + e.what() +
                                             " (is `pickbench twin` running with these ports?)");
  }
}

TwinControlClient::~TwinControlClient() = default;

nlohmann::json TwinControlClient::Request(const nlohmann::json& request, double timeout_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string cmd = request.value("cmd", "?");
  nlohmann::json reply;
  try {
    stream_->WriteAll(request.dump() + "\n", 5.0);
    const std::string line = stream_->ReadLine(timeout_s, 1 << 20);
    reply = nlohmann::json::parse(line);
  } catch (const NetworkError& e) {
    throw TwinControlError("connection", "twin control '" + cmd + "': " + e.what());
  } catch (const nlohmann::json::exception& e) {
    throw TwinControlError("connection", endpoint_ + ": twin control '" + cmd + "': malformed reply: " + e.what());
  }
  if (!reply.is_object() || !reply.value("ok", false)) {
    const std::string error = reply.is_object() ? reply.value("error", "refused") : "refused";
    const std::string message = reply.is_object() ? reply.value("message", "") : reply.dump();
    throw TwinControlError(error, endpoint_ + ": twin control '" + cmd + "' refused (" + error + "): " + message);
  }
  return reply;
}

}  // namespace pb
