#include "drivers/ur/urscript.h"

#include <array>
#include <charconv>
#include <cmath>
#include <sstream>

#include "drivers/net/tcp.h"
#include "pipeline/core/check.h"

namespace pb {

namespace {

// Shortest decimal that reads back as the same double, always with a '.' so URScript sees a
// float.
std::string Num(double x) {
  std::array<char, 32> buf{};
  auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), x);
  PB_CHECK(ec == std::errc(), "cannot format " << x);
  std::string s(buf.data(), end);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

bool ValidName(const std::string& n) {
  if (n.empty() || n.size() > 64) return false;
  if (!(std::islower(static_cast<unsigned char>(n[0])) || n[0] == '_')) return false;
  for (char c : n) {
    if (!(std::islower(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c)) ||
          c == '_')) {
      return false;
    }
  }
  return true;
}

}  // namespace

std::string MakeControlProgram(const UrControlProgramOptions& o) {
  PB_CHECK(ValidName(o.name), "control program name '" << o.name << "' must match [a-z_][a-z0-9_]*");
  PB_CHECK(o.register_base >= 0 && o.register_base + 6 <= 48,
           "register_base " << o.register_base << " must leave 6 registers below 48");
  PB_CHECK(o.token != 0, "token must be non-zero (0 means 'not running')");
  PB_CHECK(o.period_s >= 0.002 && o.period_s <= 0.1, "period_s " << o.period_s << " outside [0.002, 0.1] s");
  PB_CHECK(o.lookahead_time_s >= 0.03 && o.lookahead_time_s <= 0.2,
           "lookahead_time_s " << o.lookahead_time_s << " outside UR's [0.03, 0.2] s");
  PB_CHECK(o.gain >= 100 && o.gain <= 2000, "gain " << o.gain << " outside UR's [100, 2000]");
  PB_CHECK(o.watchdog_hz > 0 && o.watchdog_hz <= 1.0 / o.period_s,
           "watchdog_hz " << o.watchdog_hz << " must be in (0, 1 / period_s]");
  PB_CHECK(o.stale_steps >= 1 && o.stale_steps <= 1000, "stale_steps " << o.stale_steps << " outside [1, 1000]");
  PB_CHECK(o.stop_deceleration > 0 && o.stop_deceleration <= 40,
           "stop_deceleration " << o.stop_deceleration << " outside (0, 40] rad/s^2");

  const int b = o.register_base;
  const std::string cmd_reg = std::to_string(b);
  const std::string seq_reg = std::to_string(b + 1);
  std::ostringstream s;
  s << "def " << o.name << "():\n";
  s << "  # pickbench streamed-set-point control program (drivers/ur/urscript.h).\n";
  s << "  # in:  input_int_register_" << b << " command (0 hold, 1 servo, 2 exit),\n";
  s << "  #      input_int_register_" << b + 1 << " sequence, input_double_register_" << b
    << ".." << b + 5 << " q (rad)\n";
  s << "  # out: output_int_register_" << b << " token " << o.token
    << " while running, output_int_register_" << b + 1 << " last sequence consumed,\n";
  s << "  #      output_int_register_" << b + 2
    << " state (0 hold, 1 servo, 2 stopped on stale set-points)\n";
  const std::string state_reg = std::to_string(b + 2);
  s << "  write_output_integer_register(" << state_reg << ", 0)\n";
  s << "  last_seq = read_input_integer_register(" << seq_reg << ")\n";
  s << "  write_output_integer_register(" << b + 1 << ", last_seq)\n";
  s << "  rtde_set_watchdog(\"input_int_register_" << seq_reg << "\", " << Num(o.watchdog_hz)
    << ", \"stop\")\n";
  s << "  servoing = False\n";
  s << "  unchanged = 0\n";
  s << "  stale = False\n";
  s << "  write_output_integer_register(" << b << ", " << o.token << ")\n";
  s << "  textmsg(\"pickbench control program running, token \", " << o.token << ")\n";
  s << "  while True:\n";
  s << "    cmd = read_input_integer_register(" << cmd_reg << ")\n";
  s << "    seq = read_input_integer_register(" << seq_reg << ")\n";
  s << "    # Robot-side staleness: servo only on fresh set-points.\n";
  s << "    if seq == last_seq:\n";
  s << "      unchanged = unchanged + 1\n";
  s << "    else:\n";
  s << "      unchanged = 0\n";
  s << "    end\n";
  s << "    last_seq = seq\n";
  s << "    if cmd == 1 and unchanged > " << o.stale_steps << ":\n";
  s << "      stale = True\n";
  s << "    end\n";
  s << "    if cmd != 1:\n";
  s << "      stale = False\n";
  s << "    end\n";
  s << "    if cmd == 1 and not stale:\n";
  s << "      q = [";
  for (int i = 0; i < 6; ++i) s << (i ? ", " : "") << "read_input_float_register(" << b + i << ")";
  s << "]\n";
  s << "      write_output_integer_register(" << b + 1 << ", seq)\n";
  s << "      write_output_integer_register(" << state_reg << ", 1)\n";
  s << "      servoj(q, t=" << Num(o.period_s) << ", lookahead_time=" << Num(o.lookahead_time_s)
    << ", gain=" << Num(o.gain) << ")\n";
  s << "      servoing = True\n";
  s << "    elif cmd == 2:\n";
  s << "      break\n";
  s << "    else:\n";
  s << "      if stale:\n";
  s << "        write_output_integer_register(" << state_reg << ", 2)\n";
  s << "      else:\n";
  s << "        write_output_integer_register(" << state_reg << ", 0)\n";
  s << "      end\n";
  s << "      if servoing:\n";
  s << "        stopj(" << Num(o.stop_deceleration) << ")\n";
  s << "        servoing = False\n";
  s << "      end\n";
  s << "      write_output_integer_register(" << b + 1 << ", seq)\n";
  s << "      sync()\n";
  s << "    end\n";
  s << "  end\n";
  s << "  stopj(" << Num(o.stop_deceleration) << ")\n";
  s << "  write_output_integer_register(" << state_reg << ", 0)\n";
  s << "  write_output_integer_register(" << b << ", 0)\n";
  s << "  textmsg(\"pickbench control program exits\")\n";
  s << "end\n";
  return s.str();
}

// ---------------------------------------------------------------------------------------------
SecondaryClient::SecondaryClient(const std::string& host, uint16_t port, double timeout_s)
    : endpoint_(host + ":" + std::to_string(port)),
      timeout_s_(timeout_s),
      stream_(std::make_unique<TcpStream>(TcpStream::Connect(host, port, timeout_s))),
      wake_(std::make_unique<WakeEvent>()) {
  drain_ = std::thread([this] { DrainLoop(); });
}

SecondaryClient::~SecondaryClient() {
  stopping_.store(true);
  wake_->Signal();
  if (drain_.joinable()) drain_.join();
}

void SecondaryClient::SendProgram(const std::string& program) {
  if (closed_.load()) {
    throw NetworkError(NetworkError::Kind::kClosed,
                       endpoint_ + ": secondary interface: connection closed by the controller");
  }
  std::string text = program;
  if (text.empty() || text.back() != '\n') text += '\n';
  stream_->WriteAll(text, timeout_s_);
}

void SecondaryClient::DrainLoop() {
  char buf[4096];
  try {
    while (!stopping_.load()) {
      received_ += stream_->ReadSome(buf, sizeof(buf), 1.0, wake_.get());
    }
  } catch (const NetworkError&) {
    closed_.store(true);
  }
}

}  // namespace pb
