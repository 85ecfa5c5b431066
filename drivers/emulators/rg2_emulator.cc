#include "drivers/emulators/rg2_emulator.h"

#include <arpa/inet.h>
#include <modbus.h>
#include <netinet/in.h>
#include <sys/eventfd.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <vector>

#include "drivers/net/tcp.h"
#include "drivers/rg2/rg2_modbus.h"
#include "pipeline/core/check.h"

namespace pb {

namespace {

using Clock = std::chrono::steady_clock;

constexpr int kToolPowerUnit = 63;  // writing 2 to its register 0 power-cycles the tools
constexpr int kMapSize = kRg2RegProductCode + 1;

bool Inside(int addr, int count, int lo, int hi) { return addr >= lo && addr + count - 1 <= hi; }

uint16_t TenthMm(double m) {
  return static_cast<uint16_t>(std::clamp(std::lround(m * 1e4), 0L, 65535L));
}

}  // namespace

Rg2Emulator::Rg2Emulator(Rg2EmulatorOptions options, std::unique_ptr<EmulatedGripperModel> model)
    : options_(std::move(options)),
      model_(model ? std::move(model)
                   : std::make_unique<KinematicGripperModel>(options_.initial_width_m,
                                                             options_.finger_speed_m_s)),
      fingertip_offset_m_(options_.fingertip_offset_m) {
  PB_CHECK(options_.unit >= 0 && options_.unit <= 255, "unit " << options_.unit);
  PB_CHECK(options_.step_s > 0.0 && options_.step_s <= 0.1, "step_s " << options_.step_s);
  const std::string where = options_.host + ":" + std::to_string(options_.port);
  ctx_ = modbus_new_tcp(options_.host.c_str(), options_.port);
  if (ctx_ == nullptr) {
    throw NetworkError(NetworkError::Kind::kConnect,
                       where + ": RG2 emulator: modbus_new_tcp: " + modbus_strerror(errno));
  }
  listen_fd_ = modbus_tcp_listen(ctx_, 8);
  if (listen_fd_ < 0) {
    const std::string why = modbus_strerror(errno);
    modbus_free(ctx_);
    throw NetworkError(NetworkError::Kind::kConnect, where + ": RG2 emulator: listen: " + why);
  }
  sockaddr_in addr{};
  socklen_t len = sizeof(addr);
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  mapping_ = modbus_mapping_new_start_address(0, 0, 0, 0, 0, kMapSize, 0, 0);
  PB_CHECK(mapping_ != nullptr, "modbus_mapping_new_start_address failed");
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  state_ = model_->State();
  target_width_ = state_.width_m;
  UpdateReadRegisters();
  thread_ = std::thread([this] { Loop(); });
}

Rg2Emulator::~Rg2Emulator() {
  stop_.store(true);
  const uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof(one));
  if (thread_.joinable()) thread_.join();
  ::close(listen_fd_);
  ::close(wake_fd_);
  modbus_mapping_free(mapping_);
  modbus_free(ctx_);
}

Rg2EmulatorStatus Rg2Emulator::Status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Rg2EmulatorStatus s;
  s.width_m = state_.width_m;
  s.busy = state_.moving;
  s.grip_detected = state_.grip_detected;
  s.safety_error = safety_error_;
  s.target_width_m = target_width_;
  s.target_force_n = target_force_;
  s.requests = requests_;
  s.commands_accepted = accepted_;
  s.commands_ignored = ignored_;
  s.clients = clients_;
  return s;
}

void Rg2Emulator::SetSafetyError(bool on) {
  std::lock_guard<std::mutex> lock(mutex_);
  safety_error_ = on;
  if (on) {
    model_->Stop();
    state_ = model_->State();
  }
}

void Rg2Emulator::SetReplyDelay(double s) {
  std::lock_guard<std::mutex> lock(mutex_);
  options_.faults.reply_delay_s = std::max(0.0, s);
}

void Rg2Emulator::SetDropReplies(bool on) {
  std::lock_guard<std::mutex> lock(mutex_);
  options_.faults.drop_replies = on;
}

void Rg2Emulator::DropConnections() {
  std::lock_guard<std::mutex> lock(mutex_);
  drop_pending_ = true;
}

void Rg2Emulator::WithModel(const std::function<void(EmulatedGripperModel&)>& f) {
  std::lock_guard<std::mutex> lock(mutex_);
  f(*model_);
  state_ = model_->State();
}

void Rg2Emulator::UpdateReadRegisters() {
  uint16_t* r = mapping_->tab_registers;
  uint16_t status = 0;
  if (state_.moving) status |= kRg2StatusBusy;
  if (state_.grip_detected) status |= kRg2StatusGripDetected;
  if (safety_error_) status |= kRg2StatusSafetyError;
  r[kRg2RegFingertipOffset] = static_cast<uint16_t>(static_cast<int16_t>(std::lround(fingertip_offset_m_ * 1e4)));
  r[kRg2RegWidth] = TenthMm(state_.width_m);
  r[kRg2RegStatus] = status;
  r[kRg2RegWidthWithOffset] = TenthMm(std::max(0.0, state_.width_m - 2.0 * fingertip_offset_m_));
  r[kRg2RegProductCode] = options_.product_code;
}

void Rg2Emulator::Loop() {
  std::vector<int> clients;
  auto close_all = [&] {
    for (int fd : clients) ::close(fd);
    clients.clear();
  };
  const auto t0 = Clock::now();
  auto last = t0;
  while (!stop_.load()) {
    fd_set rd;
    FD_ZERO(&rd);
    FD_SET(listen_fd_, &rd);
    FD_SET(wake_fd_, &rd);
    int maxfd = std::max(listen_fd_, wake_fd_);
    for (int fd : clients) {
      FD_SET(fd, &rd);
      maxfd = std::max(maxfd, fd);
    }
    timeval tv{0, static_cast<suseconds_t>(options_.step_s * 1e6)};
    const int n = ::select(maxfd + 1, &rd, nullptr, nullptr, &tv);
    if (stop_.load()) break;
    {
      // Fingers: advance in fixed steps up to now.
      std::lock_guard<std::mutex> lock(mutex_);
      const auto now = Clock::now();
      double elapsed = std::chrono::duration<double>(now - last).count();
      int sub = 0;
      while (elapsed >= options_.step_s && sub < 200) {
        state_ = model_->Step(options_.step_s);
        elapsed -= options_.step_s;
        last += Seconds(options_.step_s);
        ++sub;
      }
      if (sub == 200) last = now;
      clock_ = std::chrono::duration<double>(now - t0).count();
      const double after = options_.faults.safety_error_after_s;
      if (after >= 0.0 && !safety_fault_fired_ && first_grip_at_ >= 0.0 && clock_ - first_grip_at_ >= after) {
        safety_fault_fired_ = true;
        safety_error_ = true;
        model_->Stop();
        state_ = model_->State();
      }
      if (drop_pending_) {
        drop_pending_ = false;
        close_all();
        clients_ = 0;
        continue;
      }
    }
    if (n <= 0) continue;
    if (FD_ISSET(listen_fd_, &rd)) {
      const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd >= 0) {
        if (fd >= FD_SETSIZE) {
          ::close(fd);
        } else {
          clients.push_back(fd);
        }
      }
    }
    for (auto it = clients.begin(); it != clients.end();) {
      const int fd = *it;
      if (!FD_ISSET(fd, &rd)) {
        ++it;
        continue;
      }
      uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
      modbus_set_socket(ctx_, fd);
      const int rc = modbus_receive(ctx_, query);
      if (rc > 0) {
        Handle(fd, query, rc);
        ++it;
      } else if (rc == 0) {
        ++it;  // not for us (libmodbus filtered it)
      } else {
        ::close(fd);
        it = clients.erase(it);
      }
    }
    std::lock_guard<std::mutex> lock(mutex_);
    clients_ = clients.size();
  }
  close_all();
}

void Rg2Emulator::Handle(int fd, const uint8_t* q, int length) {
  const int h = modbus_get_header_length(ctx_);  // 7 for TCP: unit id is q[h - 1]
  if (length < h + 1) return;
  const int unit = q[h - 1];
  const int fc = q[h];
  const int addr = length >= h + 3 ? (q[h + 1] << 8) | q[h + 2] : -1;
  int count = 1;
  if ((fc == MODBUS_FC_READ_HOLDING_REGISTERS || fc == MODBUS_FC_WRITE_MULTIPLE_REGISTERS) && length >= h + 5) {
    count = (q[h + 3] << 8) | q[h + 4];
  }
  double delay = 0.0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++requests_;
    if (options_.faults.drop_replies) return;
    delay = options_.faults.reply_delay_s;
  }
  if (delay > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(delay));
  modbus_set_socket(ctx_, fd);

  if (unit == kToolPowerUnit && unit != options_.unit) {
    // Tool power: writing 2 to register 0 power-cycles the tool (clears a latched safety error).
    if ((fc == MODBUS_FC_WRITE_SINGLE_REGISTER || fc == MODBUS_FC_WRITE_MULTIPLE_REGISTERS) && addr == 0) {
      const int value_at = fc == MODBUS_FC_WRITE_SINGLE_REGISTER ? h + 3 : h + 6;
      const int value = length >= value_at + 2 ? (q[value_at] << 8) | q[value_at + 1] : -1;
      modbus_mapping_t* m = modbus_mapping_new(0, 0, 1, 0);
      modbus_reply(ctx_, q, length, m);
      modbus_mapping_free(m);
      if (value == 2) {
        std::lock_guard<std::mutex> lock(mutex_);
        safety_error_ = false;
        model_->Stop();
        state_ = model_->State();
      }
      return;
    }
    modbus_reply_exception(ctx_, q, MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);
    return;
  }
  if (unit != options_.unit) {
    modbus_reply_exception(ctx_, q, MODBUS_EXCEPTION_GATEWAY_TARGET);
    return;
  }
  const bool is_read = fc == MODBUS_FC_READ_HOLDING_REGISTERS;
  const bool is_write = fc == MODBUS_FC_WRITE_SINGLE_REGISTER || fc == MODBUS_FC_WRITE_MULTIPLE_REGISTERS;
  if (!is_read && !is_write) {
    modbus_reply_exception(ctx_, q, MODBUS_EXCEPTION_ILLEGAL_FUNCTION);
    return;
  }
  const bool ok =
      addr >= 0 && count >= 1 &&
      (is_read ? (Inside(addr, count, 0, 2) || Inside(addr, count, kRg2RegFingertipOffset, kRg2RegWidthWithOffset) ||
                  Inside(addr, count, 1031, 1031) || Inside(addr, count, kRg2RegProductCode, kRg2RegProductCode))
               : (Inside(addr, count, 0, 2) || Inside(addr, count, 1031, 1031)));
  if (!ok) {
    modbus_reply_exception(ctx_, q, MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);
    return;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  UpdateReadRegisters();
  if (modbus_reply(ctx_, q, length, mapping_) < 0 || !is_write) return;
  uint16_t* r = mapping_->tab_registers;
  if (Inside(1031, 1, addr, addr + count - 1)) {
    fingertip_offset_m_ = static_cast<int16_t>(r[1031]) * 1e-4;
  }
  if (!Inside(kRg2RegControl, 1, addr, addr + count - 1)) return;
  const uint16_t control = r[kRg2RegControl];
  r[kRg2RegControl] = 0;
  if (control == kRg2ControlStop) {
    model_->Stop();
    ++accepted_;
  } else if (control == kRg2ControlGrip || control == kRg2ControlGripWithOffset) {
    if (safety_error_ || state_.moving) {
      ++ignored_;  // the RG2 ignores commands while busy or in a safety error
    } else {
      target_force_ = std::min<int>(r[kRg2RegTargetForce], kRg2MaxForceTenthN) * 0.1;
      double width = std::min<int>(r[kRg2RegTargetWidth], kRg2MaxWidthTenthMm) * 1e-4;
      if (control == kRg2ControlGripWithOffset) width += 2.0 * fingertip_offset_m_;
      target_width_ = width;
      model_->Command(width, target_force_);
      ++accepted_;
      if (first_grip_at_ < 0.0) first_grip_at_ = clock_;
    }
  }
  state_ = model_->State();
  UpdateReadRegisters();
}

}  // namespace pb
