#include "drivers/net/tcp_server.h"

namespace pb {

TcpServer::TcpServer(std::string name, const std::string& host, uint16_t port, Handler handler)
    : name_(std::move(name)), listener_(host, port), handler_(std::move(handler)) {
  accept_thread_ = std::thread([this] { AcceptLoop(); });
}

TcpServer::~TcpServer() { Stop(); }

void TcpServer::Stop() {
  if (stopping_.exchange(true)) {
    if (accept_thread_.joinable()) accept_thread_.join();
    return;
  }
  wake_.Signal();
  if (accept_thread_.joinable()) accept_thread_.join();
  std::list<std::unique_ptr<Connection>> conns;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    conns.swap(connections_);
  }
  for (auto& c : conns) {
    c->wake->Signal();
    c->stream.Shutdown();
  }
  for (auto& c : conns) {
    if (c->thread.joinable()) c->thread.join();
  }
}

void TcpServer::DropConnections() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& c : connections_) {
    c->stream.Shutdown();
    c->wake->Signal();
  }
}

std::size_t TcpServer::connections() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::size_t n = 0;
  for (const auto& c : connections_) n += c->done.load() ? 0 : 1;
  return n;
}

std::string TcpServer::last_handler_error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_handler_error_;
}

void TcpServer::ReapFinished() {
  std::list<std::unique_ptr<Connection>> finished;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = connections_.begin(); it != connections_.end();) {
      if ((*it)->done.load()) {
        finished.push_back(std::move(*it));
        it = connections_.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (auto& c : finished) {
    if (c->thread.joinable()) c->thread.join();
  }
}

void TcpServer::AcceptLoop() {
  while (!stopping_.load()) {
    std::optional<TcpStream> s;
    try {
      s = listener_.Accept(0.2, &wake_);
    } catch (const NetworkError&) {
      continue;
    }
    ReapFinished();
    if (!s || stopping_.load()) continue;
    auto conn = std::make_unique<Connection>();
    conn->stream = std::move(*s);
    conn->wake = std::make_unique<WakeEvent>();
    Connection* c = conn.get();
    ++accepted_;
    std::lock_guard<std::mutex> lock(mutex_);
    connections_.push_back(std::move(conn));
    c->thread = std::thread([this, c] {
      try {
        handler_(c->stream, stopping_, *c->wake);
      } catch (const NetworkError&) {
        // The peer went away or a write timed out: the connection ends.
      } catch (const std::exception& e) {
        // A handler bug must not take the emulator down; the connection ends, the error stays.
        std::lock_guard<std::mutex> lock(mutex_);
        last_handler_error_ = name_ + " handler: " + e.what();
      }
      c->stream.Shutdown();
      c->done.store(true);
    });
  }
}

}  // namespace pb
