// The loopback twin's control port (`pickbench twin`, sim/twin/): what the twin needs beyond
// the real controllers' protocols, and nothing a real cell has. One JSON object per line each
// way over TCP on 127.0.0.1; every reply has "ok" (true, or false with "error" and "message").
//
//   {"cmd": "scene", "seed": S}       place and settle the seeded scene, arm at its observe
//                                     pose, gripper open -> {"target", "objects", "settle_wall_s"};
//                                     error "unsettled" when it does not come to rest
//   {"cmd": "pick", "target": T, "seed": S}
//                                     a pick of T begins: the twin's physics monitors (contacts,
//                                     the target's rise) start, the camera uses the pick's seed
//   {"cmd": "verdict", "failure": F, "grip_after_close": B}
//                                     the twin scores the pick from its physics as the
//                                     simulator does -> {"outcome", "lift_height", "final_rise",
//                                     "held_at_end", "target_out_of_bin", "displacement",
//                                     "scored_by", "message"}
//   {"cmd": "camera"}                 a fresh camera stream for this client -> {"source",
//                                     "folder"} (a live fakenect recording or a frame stream)
//   {"cmd": "status"}                 the twin's state (for tests and people)
//
// The real backend uses it only when the cell file has a `real.twin` section.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace pb {

class TcpStream;

// A failure of the twin's control connection or a refused request; names host:port.
class TwinControlError : public std::runtime_error {
 public:
  TwinControlError(const std::string& error, const std::string& what)
      : std::runtime_error(what), error_(error) {}
  // The reply's "error" ("unsettled", "input", "state", ...), or "connection".
  const std::string& error() const { return error_; }

 private:
  std::string error_;
};

class TwinControlClient {
 public:
  // Connects (within connect_timeout_s); throws TwinControlError "connection".
  TwinControlClient(std::string host, uint16_t port, double connect_timeout_s = 2.0);
  ~TwinControlClient();
  TwinControlClient(const TwinControlClient&) = delete;
  TwinControlClient& operator=(const TwinControlClient&) = delete;

  // Sends one request and returns the reply when it has "ok": true; throws TwinControlError
  // with the reply's error otherwise, or "connection" when the twin does not answer within
  // timeout_s. Thread-safe (one request at a time).
  nlohmann::json Request(const nlohmann::json& request, double timeout_s = 60.0);
  const std::string& endpoint() const { return endpoint_; }

 private:
  std::string host_;
  uint16_t port_;
  std::string endpoint_;
  std::mutex mutex_;
  std::unique_ptr<TcpStream> stream_;
};

}  // namespace pb
