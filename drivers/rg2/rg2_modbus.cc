#include "drivers/rg2/rg2_modbus.h"

#include <modbus.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <sstream>
#include <thread>

namespace pb {

namespace {

using Clock = std::chrono::steady_clock;

double Elapsed(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void SetTimeout(modbus_t* ctx, double s) {
  const double c = std::clamp(s, 0.001, 60.0);
  const auto sec = static_cast<uint32_t>(c);
  const auto usec = static_cast<uint32_t>((c - sec) * 1e6);
  modbus_set_response_timeout(ctx, sec, usec);
}

}  // namespace

std::string DescribeRg2Status(uint16_t s) {
  std::string out;
  auto add = [&](uint16_t bit, const char* name) {
    if (s & bit) out += std::string(out.empty() ? "" : ", ") + name;
  };
  add(kRg2StatusBusy, "busy");
  add(kRg2StatusGripDetected, "grip detected");
  add(kRg2StatusS1Pushed, "S1 pushed");
  add(kRg2StatusS1Triggered, "S1 triggered");
  add(kRg2StatusS2Pushed, "S2 pushed");
  add(kRg2StatusS2Triggered, "S2 triggered");
  add(kRg2StatusSafetyError, "safety error");
  if (out.empty()) out = "idle";
  return out + " (0x" + [&] {
    char buf[8];
    std::snprintf(buf, sizeof(buf), "%04x", s);
    return std::string(buf);
  }() + ")";
}

Rg2Command MakeRg2Command(double width_m, double force_n, bool with_offset) {
  if (!std::isfinite(width_m) || !std::isfinite(force_n)) {
    std::ostringstream os;
    os << "RG2 command: width " << width_m << " m and force " << force_n << " N must be finite";
    throw Rg2Error(os.str());
  }
  Rg2Command c;
  const double w = std::round(width_m * 1e4);  // 0.1 mm
  const double f = std::round(force_n * 10.0);  // 0.1 N
  const double wc = std::clamp(w, 0.0, static_cast<double>(kRg2MaxWidthTenthMm));
  const double fc = std::clamp(f, 0.0, static_cast<double>(kRg2MaxForceTenthN));
  c.clamped = wc != w || fc != f;
  c.width_tenth_mm = static_cast<uint16_t>(wc);
  c.force_tenth_n = static_cast<uint16_t>(fc);
  c.control = with_offset ? kRg2ControlGripWithOffset : kRg2ControlGrip;
  return c;
}

std::string ToString(Rg2MoveStatus status) {
  switch (status) {
    case Rg2MoveStatus::kReached: return "reached";
    case Rg2MoveStatus::kGripped: return "gripped";
    case Rg2MoveStatus::kTimeout: return "timeout";
    case Rg2MoveStatus::kSafetyError: return "safety error";
    case Rg2MoveStatus::kStoppedShort: return "stopped short";
  }
  return "?";
}

Rg2Client::Rg2Client(Rg2Options options)
    : options_(std::move(options)), endpoint_(options_.host + ":" + std::to_string(options_.port)) {
  if (options_.host.empty()) throw Rg2Error("RG2: no Compute Box host given");
  if (options_.unit < 0 || options_.unit > 255) {
    throw Rg2Error(endpoint_ + ": RG2: unit " + std::to_string(options_.unit) + " outside 0-255");
  }
  ctx_ = modbus_new_tcp(options_.host.c_str(), options_.port);
  if (ctx_ == nullptr) {
    throw Rg2Error(endpoint_ + ": RG2: modbus_new_tcp failed: " + modbus_strerror(errno));
  }
  modbus_set_slave(ctx_, options_.unit);
  SetTimeout(ctx_, options_.response_timeout_s);
  ReadStatus();
}

Rg2Client::~Rg2Client() {
  if (ctx_ != nullptr) {
    modbus_close(ctx_);
    modbus_free(ctx_);
  }
}

void Rg2Client::Reconnect() {
  modbus_close(ctx_);
  if (modbus_connect(ctx_) != 0) {
    throw Rg2Error(endpoint_ + ": RG2 (unit " + std::to_string(options_.unit) +
                   "): connect failed: " + modbus_strerror(errno));
  }
  connected_ = true;
}

void Rg2Client::Fail(const std::string& what, int reg, int count) {
  const int err = errno;
  std::ostringstream os;
  os << endpoint_ << ": RG2 (unit " << options_.unit << "): " << what << " register " << reg;
  if (count > 1) os << ".." << reg + count - 1;
  os << " failed: " << modbus_strerror(err);
  if (err == ETIMEDOUT) os << " (no reply within " << options_.response_timeout_s << " s)";
  // Drop the connection: a late reply must not be taken for the answer to the next request.
  modbus_close(ctx_);
  connected_ = false;
  throw Rg2Error(os.str());
}

Rg2Status Rg2Client::ReadStatus() {
  if (!connected_) Reconnect();
  constexpr int kFirst = kRg2RegFingertipOffset;
  constexpr int kCount = kRg2RegWidthWithOffset - kRg2RegFingertipOffset + 1;  // 18
  uint16_t regs[kCount] = {};
  const int n = modbus_read_registers(ctx_, kFirst, kCount, regs);
  if (n != kCount) Fail("read holding", kFirst, kCount);
  Rg2Status s;
  s.fingertip_offset_m = static_cast<int16_t>(regs[0]) * 1e-4;
  s.width_m = regs[kRg2RegWidth - kFirst] * 1e-4;
  s.status = regs[kRg2RegStatus - kFirst];
  s.width_with_offset_m = regs[kRg2RegWidthWithOffset - kFirst] * 1e-4;
  return s;
}

uint16_t Rg2Client::ReadProductCode() {
  if (!connected_) Reconnect();
  uint16_t code = 0;
  if (modbus_read_registers(ctx_, kRg2RegProductCode, 1, &code) != 1) {
    Fail("read holding", kRg2RegProductCode, 1);
  }
  return code;
}

Rg2Command Rg2Client::SendGrip(double width_m, double force_n, bool with_offset) {
  const Rg2Command c = MakeRg2Command(width_m, force_n, with_offset);
  const Rg2Status s = ReadStatus();
  if (s.busy() || s.safety_error()) {
    throw Rg2Error(endpoint_ + ": RG2 (unit " + std::to_string(options_.unit) +
                   "): grip refused, the gripper would ignore it: status " +
                   DescribeRg2Status(s.status));
  }
  const uint16_t regs[3] = {c.force_tenth_n, c.width_tenth_mm, c.control};
  if (modbus_write_registers(ctx_, kRg2RegTargetForce, 3, regs) != 3) {
    Fail("write holding", kRg2RegTargetForce, 3);
  }
  return c;
}

void Rg2Client::SendStop() {
  if (!connected_) Reconnect();
  if (modbus_write_register(ctx_, kRg2RegControl, kRg2ControlStop) != 1) {
    Fail("write holding", kRg2RegControl, 1);
  }
}

void Rg2Client::PowerCycleTools() {
  if (!connected_) Reconnect();
  constexpr int kToolPowerUnit = 63;
  modbus_set_slave(ctx_, kToolPowerUnit);
  const int rc = modbus_write_register(ctx_, 0, 2);
  const int err = errno;
  modbus_set_slave(ctx_, options_.unit);
  if (rc != 1) {
    errno = err;
    Fail("power-cycle (unit 63) write holding", 0, 1);
  }
}

Rg2MoveResult Rg2Client::Move(double width_m, double force_n, double timeout_s,
                              double width_tolerance_m) {
  const auto t0 = Clock::now();
  Rg2MoveResult r;
  r.command = MakeRg2Command(width_m, force_n, false);
  auto done = [&](Rg2MoveStatus status, const Rg2Status& s, const std::string& msg) {
    r.status = status;
    r.final_status = s;
    r.elapsed_s = Elapsed(t0);
    std::ostringstream os;
    os << "RG2 " << ToString(status) << ": " << msg << "; width " << s.width_m * 1e3
       << " mm, target " << r.command.width_tenth_mm / 10.0 << " mm, status "
       << DescribeRg2Status(s.status) << " after " << r.elapsed_s << " s";
    if (r.command.clamped) os << " (command clamped to the gripper's range)";
    r.message = os.str();
    return r;
  };
  const auto sleep = [&] {
    std::this_thread::sleep_for(std::chrono::duration<double>(options_.poll_interval_s));
  };
  // The gripper ignores commands while busy: wait for it first (and again when it turned busy
  // between that wait and the command, e.g. from another client's command).
  Rg2Status s = ReadStatus();
  for (;;) {
    while (s.busy() && !s.safety_error()) {
      if (Elapsed(t0) > timeout_s) return done(Rg2MoveStatus::kTimeout, s, "still busy from an earlier command");
      sleep();
      s = ReadStatus();
    }
    if (s.safety_error() || s.safety_switch_triggered()) {
      return done(Rg2MoveStatus::kSafetyError, s, "safety error before the command (power-cycle the tool)");
    }
    try {
      r.command = SendGrip(width_m, force_n, false);
      break;
    } catch (const Rg2Error&) {
      s = ReadStatus();  // a Modbus failure throws here too
      if (!s.busy() || Elapsed(t0) > timeout_s) throw;
    }
  }
  const double target = r.command.width_tenth_mm * 1e-4;
  const auto sent = Clock::now();
  bool seen_busy = false;
  for (;;) {
    s = ReadStatus();
    if (s.safety_error() || s.safety_switch_triggered()) {
      return done(Rg2MoveStatus::kSafetyError, s, "safety error during the motion");
    }
    if (s.busy()) {
      seen_busy = true;
    } else if (seen_busy || Elapsed(sent) > 0.1) {
      // Not busy after having moved, or never busy within 0.1 s (already at the target).
      if (s.grip_detected()) return done(Rg2MoveStatus::kGripped, s, "object gripped");
      if (std::abs(s.width_m - target) <= width_tolerance_m) {
        return done(Rg2MoveStatus::kReached, s, "target width reached");
      }
      return done(Rg2MoveStatus::kStoppedShort, s, "stopped away from the target without a grip");
    }
    if (Elapsed(t0) > timeout_s) return done(Rg2MoveStatus::kTimeout, s, "still moving at the timeout");
    sleep();
  }
}

}  // namespace pb
