// A small threaded TCP server for the loopback emulators: one accept thread, one thread per
// connection running a handler. Stop() (and the destructor) wakes every thread, shuts the
// connections down and joins them, so no thread or descriptor outlives the server.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "drivers/net/tcp.h"

namespace pb {

class TcpServer {
 public:
  // The handler runs in the connection's thread and returns when it is done with the
  // connection. It must return soon after `stopping` becomes true or `wake` is signalled
  // (pass `wake` to TcpStream::ReadSome); a NetworkError it throws just ends the connection.
  using Handler = std::function<void(TcpStream& stream, const std::atomic<bool>& stopping,
                                     WakeEvent& wake)>;

  // Binds host:port (port 0 = a free port, see port()) and starts accepting. `name` appears
  // in errors. Throws NetworkError if the port is taken.
  TcpServer(std::string name, const std::string& host, uint16_t port, Handler handler);
  ~TcpServer();
  TcpServer(const TcpServer&) = delete;
  TcpServer& operator=(const TcpServer&) = delete;

  uint16_t port() const { return listener_.port(); }
  const std::string& name() const { return name_; }
  void Stop();
  // Shuts every current connection down (fault injection: "dropped connection"); new ones are
  // still accepted.
  void DropConnections();
  std::size_t connections() const;
  uint64_t accepted() const { return accepted_.load(); }
  // The last exception other than NetworkError that ended a handler ("" if none): a bug in
  // the emulator, surfaced for tests.
  std::string last_handler_error() const;

 private:
  struct Connection {
    TcpStream stream;
    std::unique_ptr<WakeEvent> wake;
    std::thread thread;
    std::atomic<bool> done{false};
  };
  void AcceptLoop();
  void ReapFinished();

  std::string name_;
  TcpListener listener_;
  Handler handler_;
  WakeEvent wake_;
  std::atomic<bool> stopping_{false};
  std::atomic<uint64_t> accepted_{0};
  mutable std::mutex mutex_;
  std::list<std::unique_ptr<Connection>> connections_;
  std::string last_handler_error_;
  std::thread accept_thread_;
};

}  // namespace pb
