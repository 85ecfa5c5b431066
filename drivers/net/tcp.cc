#include "drivers/net/tcp.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

namespace pb {

namespace {

using Clock = std::chrono::steady_clock;

std::string Endpoint(const std::string& host, uint16_t port) {
  return host + ":" + std::to_string(port);
}

[[noreturn]] void Fail(NetworkError::Kind kind, const std::string& peer, const std::string& what,
                       int err = 0) {
  std::string msg = peer + ": " + what;
  if (err != 0) msg += ": " + std::string(std::strerror(err));
  throw NetworkError(kind, msg);
}

int RemainingMs(Clock::time_point deadline) {
  const auto left = deadline - Clock::now();
  if (left <= Clock::duration::zero()) return 0;
  const double ms = std::chrono::duration<double, std::milli>(left).count();
  return static_cast<int>(std::ceil(std::min(ms, 1e9)));
}

Clock::time_point Deadline(double timeout_s) {
  if (!(timeout_s >= 0.0)) timeout_s = 0.0;
  return Clock::now() + Seconds(std::min(timeout_s, 1e7));
}

void SetNonBlocking(int fd, bool on) {
  const int flags = ::fcntl(fd, F_GETFL, 0);
  ::fcntl(fd, F_SETFL, on ? (flags | O_NONBLOCK) : (flags & ~O_NONBLOCK));
}

// Polls fd for `events` and, if given, the wake event; returns the revents of fd (0 on
// timeout or wake-up). EINTR restarts with the remaining time.
short PollFor(int fd, short events, Clock::time_point deadline, const WakeEvent* wake,
              const std::string& peer) {
  for (;;) {
    pollfd fds[2] = {{fd, events, 0}, {wake ? wake->fd() : -1, POLLIN, 0}};
    const int n = ::poll(fds, wake ? 2 : 1, RemainingMs(deadline));
    if (n < 0) {
      if (errno == EINTR) continue;
      Fail(NetworkError::Kind::kIo, peer, "poll", errno);
    }
    if (n == 0) return 0;
    if (wake && (fds[1].revents & POLLIN)) return 0;
    return fds[0].revents;
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
WakeEvent::WakeEvent() {
  fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (fd_ < 0) throw NetworkError(NetworkError::Kind::kIo, std::string("eventfd: ") + std::strerror(errno));
}

WakeEvent::~WakeEvent() {
  if (fd_ >= 0) ::close(fd_);
}

void WakeEvent::Signal() {
  const uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(fd_, &one, sizeof(one));
}

void WakeEvent::Clear() {
  uint64_t value = 0;
  [[maybe_unused]] const ssize_t n = ::read(fd_, &value, sizeof(value));
}

// ---------------------------------------------------------------------------------------------
TcpStream::~TcpStream() { Close(); }

TcpStream::TcpStream(TcpStream&& other) noexcept
    : fd_(other.fd_), peer_(std::move(other.peer_)), line_buffer_(std::move(other.line_buffer_)) {
  other.fd_ = -1;
}

TcpStream& TcpStream::operator=(TcpStream&& other) noexcept {
  if (this != &other) {
    Close();
    fd_ = other.fd_;
    peer_ = std::move(other.peer_);
    line_buffer_ = std::move(other.line_buffer_);
    other.fd_ = -1;
  }
  return *this;
}

TcpStream TcpStream::Connect(const std::string& host, uint16_t port, double timeout_s) {
  const std::string peer = Endpoint(host, port);
  if (host.empty()) Fail(NetworkError::Kind::kConnect, peer, "no host given");
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const int rc = ::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res);
  if (rc != 0 || res == nullptr) {
    Fail(NetworkError::Kind::kConnect, peer,
         std::string("cannot resolve host: ") + ::gai_strerror(rc));
  }
  sockaddr_in addr{};
  std::memcpy(&addr, res->ai_addr, sizeof(addr));
  ::freeaddrinfo(res);

  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) Fail(NetworkError::Kind::kConnect, peer, "socket", errno);
  TcpStream stream(fd, peer);
  SetNonBlocking(fd, true);
  const auto deadline = Deadline(timeout_s);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    if (errno != EINPROGRESS) Fail(NetworkError::Kind::kConnect, peer, "connect", errno);
    const short rev = PollFor(fd, POLLOUT, deadline, nullptr, peer);
    if (rev == 0) {
      Fail(NetworkError::Kind::kTimeout, peer,
           "connect timed out after " + std::to_string(timeout_s) + " s");
    }
    int err = 0;
    socklen_t len = sizeof(err);
    ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
    if (err != 0) Fail(NetworkError::Kind::kConnect, peer, "connect", err);
  }
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  return stream;
}

void TcpStream::WriteAll(const void* data, std::size_t size, double timeout_s) {
  if (fd_ < 0) Fail(NetworkError::Kind::kClosed, peer_, "write on a closed stream");
  const auto* p = static_cast<const char*>(data);
  const auto deadline = Deadline(timeout_s);
  while (size > 0) {
    const ssize_t n = ::send(fd_, p, size, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      p += n;
      size -= static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      const short rev = PollFor(fd_, POLLOUT, deadline, nullptr, peer_);
      if (rev == 0) {
        Fail(NetworkError::Kind::kTimeout, peer_,
             "write timed out after " + std::to_string(timeout_s) + " s (peer not reading)");
      }
      continue;
    }
    if (n < 0 && (errno == EPIPE || errno == ECONNRESET)) {
      Fail(NetworkError::Kind::kClosed, peer_, "connection closed by peer while writing", errno);
    }
    Fail(NetworkError::Kind::kIo, peer_, "write", errno);
  }
}

std::size_t TcpStream::ReadSome(void* buffer, std::size_t capacity, double timeout_s,
                                const WakeEvent* wake) {
  if (fd_ < 0) Fail(NetworkError::Kind::kClosed, peer_, "read on a closed stream");
  const auto deadline = Deadline(timeout_s);
  for (;;) {
    const ssize_t n = ::recv(fd_, buffer, capacity, MSG_DONTWAIT);
    if (n > 0) return static_cast<std::size_t>(n);
    if (n == 0) Fail(NetworkError::Kind::kClosed, peer_, "connection closed by peer");
    if (errno == EINTR) continue;
    if (errno == ECONNRESET) Fail(NetworkError::Kind::kClosed, peer_, "connection reset", errno);
    if (errno != EAGAIN && errno != EWOULDBLOCK) Fail(NetworkError::Kind::kIo, peer_, "read", errno);
    const short rev = PollFor(fd_, POLLIN, deadline, wake, peer_);
    if (rev == 0) return 0;
  }
}

std::string TcpStream::ReadLine(double timeout_s, std::size_t max_length) {
  const auto deadline = Deadline(timeout_s);
  for (;;) {
    const auto nl = line_buffer_.find('\n');
    if (nl != std::string::npos) {
      std::string line = line_buffer_.substr(0, nl);
      line_buffer_.erase(0, nl + 1);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      return line;
    }
    if (line_buffer_.size() > max_length) {
      Fail(NetworkError::Kind::kIo, peer_,
           "line longer than " + std::to_string(max_length) + " bytes without a newline");
    }
    char chunk[1024];
    const int left_ms = RemainingMs(deadline);
    const std::size_t n = ReadSome(chunk, sizeof(chunk), left_ms / 1000.0);
    if (n == 0) {
      if (Clock::now() >= deadline) {
        Fail(NetworkError::Kind::kTimeout, peer_,
             "no complete line within " + std::to_string(timeout_s) + " s");
      }
      continue;
    }
    line_buffer_.append(chunk, n);
  }
}

void TcpStream::Shutdown() {
  if (fd_ >= 0) ::shutdown(fd_, SHUT_RDWR);
}

void TcpStream::Close() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

// ---------------------------------------------------------------------------------------------
TcpListener::TcpListener(const std::string& host, uint16_t port) : host_(host) {
  const std::string where = Endpoint(host, port);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  if (::inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1) {
    Fail(NetworkError::Kind::kConnect, where, "not a numeric IPv4 address");
  }
  fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) Fail(NetworkError::Kind::kConnect, where, "socket", errno);
  const int one = 1;
  ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    Fail(NetworkError::Kind::kConnect, where, "bind", err);
  }
  if (::listen(fd_, 8) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    Fail(NetworkError::Kind::kConnect, where, "listen", err);
  }
  socklen_t len = sizeof(addr);
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  SetNonBlocking(fd_, true);
}

TcpListener::~TcpListener() {
  if (fd_ >= 0) ::close(fd_);
}

std::optional<TcpStream> TcpListener::Accept(double timeout_s, const WakeEvent* wake) {
  const std::string where = Endpoint(host_, port_);
  const auto deadline = Deadline(timeout_s);
  for (;;) {
    sockaddr_in peer{};
    socklen_t len = sizeof(peer);
    const int fd = ::accept4(fd_, reinterpret_cast<sockaddr*>(&peer), &len, SOCK_CLOEXEC);
    if (fd >= 0) {
      char ip[INET_ADDRSTRLEN] = {};
      ::inet_ntop(AF_INET, &peer.sin_addr, ip, sizeof(ip));
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
      return TcpStream(fd, Endpoint(ip, ntohs(peer.sin_port)));
    }
    if (errno == EINTR || errno == ECONNABORTED) continue;
    if (errno != EAGAIN && errno != EWOULDBLOCK) Fail(NetworkError::Kind::kIo, where, "accept", errno);
    if (PollFor(fd_, POLLIN, deadline, wake, where) == 0) return std::nullopt;
  }
}

}  // namespace pb
