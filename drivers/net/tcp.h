// TCP plumbing shared by the drivers and the loopback emulators: a stream with deadlines on
// connect, read and write, a listener, and a wake-up event, all over POSIX sockets (IPv4).
//
// Every error is a pb::NetworkError whose message starts with "host:port: " and says what
// failed (connect, read, write, timeout, closed by peer) with the OS reason. The socket headers
// stay in tcp.cc; this header only holds file descriptors.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace pb {

// A network failure: refused, reset, closed, timed out. The message names host:port.
class NetworkError : public std::runtime_error {
 public:
  enum class Kind { kConnect, kTimeout, kClosed, kIo };
  NetworkError(Kind kind, const std::string& what) : std::runtime_error(what), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

// An eventfd: one thread Signal()s, another's poll wakes up. Used to stop blocking loops.
class WakeEvent {
 public:
  WakeEvent();
  ~WakeEvent();
  WakeEvent(const WakeEvent&) = delete;
  WakeEvent& operator=(const WakeEvent&) = delete;
  void Signal();
  // Clears the pending signal (non-blocking).
  void Clear();
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

// A connected TCP stream. Move-only; the destructor closes the socket.
class TcpStream {
 public:
  TcpStream() = default;
  ~TcpStream();
  TcpStream(TcpStream&& other) noexcept;
  TcpStream& operator=(TcpStream&& other) noexcept;
  TcpStream(const TcpStream&) = delete;
  TcpStream& operator=(const TcpStream&) = delete;

  // Connects to host:port (numeric IPv4 or a resolvable name) within timeout_s seconds.
  // Sets TCP_NODELAY (small control messages must not wait for Nagle).
  static TcpStream Connect(const std::string& host, uint16_t port, double timeout_s);

  bool is_open() const { return fd_ >= 0; }
  const std::string& peer() const { return peer_; }  // "host:port"
  int fd() const { return fd_; }

  // Writes all bytes within timeout_s seconds, or throws (kTimeout, kClosed, kIo).
  void WriteAll(const void* data, std::size_t size, double timeout_s);
  void WriteAll(const std::string& text, double timeout_s) {
    WriteAll(text.data(), text.size(), timeout_s);
  }

  // Reads what is available (at most `capacity` bytes), waiting at most timeout_s seconds for
  // the first byte. Returns 0 on timeout; throws kClosed when the peer closed the stream. If
  // `wake` is given and signalled while waiting, returns 0 at once.
  std::size_t ReadSome(void* buffer, std::size_t capacity, double timeout_s,
                       const WakeEvent* wake = nullptr);

  // Reads one '\n'-terminated line (without the '\n' and a trailing '\r'), waiting at most
  // timeout_s in all. Throws kTimeout, kClosed, or kIo if the line exceeds max_length.
  std::string ReadLine(double timeout_s, std::size_t max_length = 4096);

  // Shuts both directions down (a blocked reader in another thread wakes up); keeps the fd.
  void Shutdown();
  void Close();

 private:
  friend class TcpListener;
  TcpStream(int fd, std::string peer) : fd_(fd), peer_(std::move(peer)) {}

  int fd_ = -1;
  std::string peer_;
  std::string line_buffer_;  // bytes read past the last line by ReadLine
};

// A listening socket on 127.0.0.1 (or another local address).
class TcpListener {
 public:
  // Binds and listens; port 0 picks a free port (see port()). Throws NetworkError naming
  // host:port when the port is taken.
  TcpListener(const std::string& host, uint16_t port);
  ~TcpListener();
  TcpListener(const TcpListener&) = delete;
  TcpListener& operator=(const TcpListener&) = delete;

  uint16_t port() const { return port_; }
  const std::string& host() const { return host_; }
  int fd() const { return fd_; }

  // Waits up to timeout_s for a connection; nullopt on timeout or when `wake` is signalled.
  std::optional<TcpStream> Accept(double timeout_s, const WakeEvent* wake = nullptr);

 private:
  int fd_ = -1;
  std::string host_;
  uint16_t port_ = 0;
};

// Seconds as a steady_clock duration.
inline std::chrono::steady_clock::duration Seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(s));
}

}  // namespace pb
