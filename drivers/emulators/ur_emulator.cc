#include "drivers/emulators/ur_emulator.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <list>
#include <sstream>

#include "drivers/emulators/urscript_interpreter.h"
#include "drivers/net/tcp.h"
#include "drivers/net/tcp_server.h"
#include "pipeline/core/check.h"

namespace pb {

namespace {

using Clock = std::chrono::steady_clock;
using urscript::KeywordArgs;
using urscript::ProgramKilled;
using urscript::ScriptError;
using urscript::Value;

constexpr int kRegisters = 48;
constexpr double kStopjDeceleration = 4.0;  // rad/s^2 when a program ends or is stopped
constexpr const char* kDashboardBanner = "Connected: Universal Robots Dashboard Server";

// "prefix_N" -> N, or -1.
int RegisterIndex(const std::string& name, const std::string& prefix) {
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return -1;
  int n = 0;
  for (std::size_t i = prefix.size(); i < name.size(); ++i) {
    if (!std::isdigit(static_cast<unsigned char>(name[i])) || n > 1000) return -1;
    n = n * 10 + (name[i] - '0');
  }
  return n;
}

rtde::Vector6d ToArray(const Ur10Joints& q) {
  rtde::Vector6d a;
  for (int i = 0; i < 6; ++i) a[static_cast<std::size_t>(i)] = q[i];
  return a;
}

rtde::Vector6d PoseVector(const Eigen::Isometry3d& X) {
  const Eigen::AngleAxisd aa(X.linear());
  const Eigen::Vector3d r = aa.axis() * aa.angle();
  const Eigen::Vector3d p = X.translation();
  return {p.x(), p.y(), p.z(), r.x(), r.y(), r.z()};
}

rtde::FieldValue ZeroOf(rtde::FieldType t) {
  switch (t) {
    case rtde::FieldType::kBool: return false;
    case rtde::FieldType::kUint8: return uint8_t{0};
    case rtde::FieldType::kUint32: return uint32_t{0};
    case rtde::FieldType::kUint64: return uint64_t{0};
    case rtde::FieldType::kInt32: return int32_t{0};
    case rtde::FieldType::kDouble: return 0.0;
    case rtde::FieldType::kVector3d: return rtde::Vector3d{};
    case rtde::FieldType::kVector6d: return rtde::Vector6d{};
    case rtde::FieldType::kVector6Int32: return rtde::Vector6Int32{};
    case rtde::FieldType::kVector6Uint32: return rtde::Vector6Uint32{};
  }
  return false;
}

std::string Fmt(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

}  // namespace

struct UrEmulator::Impl {
  // ---- one program run ----
  struct Run;
  class Host : public urscript::ScriptHost {
   public:
    Host(Impl* impl, Run* run) : impl_(impl), run_(run) {}
    Value Call(const std::string& name, const std::vector<Value>& args, const KeywordArgs& kwargs,
               int line) override {
      return impl_->Builtin(*run_, name, args, kwargs, line);
    }
    void BeforeStatement(int line) override {
      if (run_->killed.load()) throw ProgramKilled();
      if (++run_->statements_this_turn > 1000000) {
        throw ScriptError(line, "one million statements without a motion or sync() (infinite loop?)");
      }
    }

   private:
    Impl* impl_;
    Run* run_;
  };

  enum class Motion { kServo, kStopj, kSleep, kSync };
  struct Request {
    Motion type = Motion::kSync;
    Ur10Joints from = Ur10Joints::Zero(), target = Ur10Joints::Zero();
    double t = 0.008;
    double progress = 0.0;
    double decel = kStopjDeceleration;
    double remaining = 0.0;
    bool done = false;
  };

  struct Run {
    std::string name;
    urscript::Program program;
    std::thread thread;
    std::atomic<bool> killed{false};
    std::atomic<long> statements_this_turn{0};
    bool turn = false;
    bool finished = false;
    std::optional<Request> request;
  };

  struct Watchdog {
    std::string field;
    double min_frequency = 1.0;
    std::string action;
    double armed_at = 0.0;
  };

  struct Session {
    WakeEvent* wake = nullptr;
  };

  // ---- state (all under m) ----
  UrEmulatorOptions opt;
  std::unique_ptr<EmulatedArmModel> arm;
  mutable std::mutex m;
  std::condition_variable cv_script, cv_ctrl;
  mutable std::condition_variable cv_step;

  double timestamp = 0.0;
  uint64_t steps = 0;
  EmulatedArmState arm_state;
  Ur10Joints q_cmd = Ur10Joints::Zero(), v_cmd = Ur10Joints::Zero();
  UrRobotMode robot_mode = UrRobotMode::kRunning;
  UrSafetyMode safety_mode = UrSafetyMode::kNormal;
  UrRuntimeState runtime_state = UrRuntimeState::kStopped;
  std::optional<UrRobotMode> pending_mode;
  double pending_at = 0.0;
  double protective_stop_at = -1e9;
  double slider = 1.0, scaling = 1.0;
  std::array<int32_t, kRegisters> in_int{}, out_int{};
  std::array<double, kRegisters> in_double{}, out_double{};
  std::array<bool, 128> in_bits{}, out_bits{};
  std::map<std::string, double> input_updated_at;
  std::optional<double> brake;  // controller-level braking deceleration (stops)

  std::shared_ptr<Run> prog;
  std::vector<std::shared_ptr<Run>> zombies;
  bool paused = false;
  std::string program_name, last_error;
  uint64_t programs_started = 0, watchdog_stops = 0, servo_steps = 0;
  std::vector<Watchdog> watchdogs;
  double first_servo_at = -1.0;
  bool fired_drop = false, fired_stale = false, fired_pstop = false, fired_estop = false,
       fired_malformed = false;
  bool stale = false;
  double stale_until = -1.0;
  uint64_t malformed_generation = 0;
  bool drop_pending = false;

  std::deque<std::string> log;
  std::vector<rtde::TextMessage> texts;  // broadcast to RTDE sessions
  std::map<int, Session> sessions;
  int next_session = 1;
  std::map<std::string, int> input_owner;

  std::unique_ptr<TcpServer> rtde_server, secondary_server, dashboard_server;
  std::atomic<bool> stop{false};
  std::thread ctrl_thread;

  // ---- logging ----
  void Log(const std::string& what) {
    std::ostringstream os;
    os.setf(std::ios::fixed);
    os.precision(3);
    os << "[" << timestamp << "] " << what;
    log.push_back(os.str());
    if (log.size() > 2000) log.pop_front();
  }
  void Text(const std::string& msg, rtde::TextLevel level) {
    rtde::TextMessage t;
    t.message = msg.substr(0, 255);
    t.source = "pickbench-emulator";
    t.level = static_cast<uint8_t>(level);
    texts.push_back(t);
    if (texts.size() > 10000) texts.erase(texts.begin(), texts.begin() + 5000);
  }

  // ---- program lifecycle (under m) ----
  void KillProgram(const std::string& why, double decel) {
    if (prog && !prog->finished) {
      prog->killed.store(true);
      Log("program '" + prog->name + "' stopped: " + why);
      zombies.push_back(prog);
      cv_script.notify_all();
    }
    prog.reset();
    paused = false;
    watchdogs.clear();
    runtime_state = UrRuntimeState::kStopped;
    if (v_cmd.cwiseAbs().maxCoeff() > 0.0) brake = std::max(brake.value_or(0.0), decel);
  }

  void ProtectiveStop(const std::string& why) {
    if (safety_mode == UrSafetyMode::kProtectiveStop) return;
    safety_mode = UrSafetyMode::kProtectiveStop;
    protective_stop_at = timestamp;
    Log("protective stop: " + why);
    Text("Protective stop: " + why, rtde::TextLevel::kError);
    KillProgram("protective stop", opt.protective_stop_deceleration);
    brake = opt.protective_stop_deceleration;
  }

  void EmergencyStop() {
    if (safety_mode == UrSafetyMode::kRobotEmergencyStop) return;
    safety_mode = UrSafetyMode::kRobotEmergencyStop;
    Log("emergency stop");
    Text("Robot emergency stop", rtde::TextLevel::kError);
    KillProgram("emergency stop", opt.emergency_stop_deceleration);
    brake = opt.emergency_stop_deceleration;
    robot_mode = UrRobotMode::kPowerOff;
    pending_mode.reset();
  }

  std::string StartProgram(const std::string& text) {
    urscript::Program program;
    try {
      program = urscript::Program::Parse(text);
    } catch (const ScriptError& e) {
      std::lock_guard<std::mutex> lock(m);
      last_error = std::string("syntax error: ") + e.what();
      Log("program rejected: " + last_error);
      Text(last_error, rtde::TextLevel::kError);
      return last_error;
    }
    std::lock_guard<std::mutex> lock(m);
    KillProgram("replaced by a new program", kStopjDeceleration);
    if (robot_mode != UrRobotMode::kRunning || safety_mode != UrSafetyMode::kNormal) {
      last_error = "cannot start program '" + program.name() + "': robot_mode " +
                   ToString(robot_mode) + ", safety_mode " + ToString(safety_mode);
      Log(last_error);
      Text(last_error, rtde::TextLevel::kError);
      return last_error;
    }
    auto run = std::make_shared<Run>();
    run->name = program.name();
    run->program = std::move(program);
    prog = run;
    program_name = run->name;
    last_error.clear();
    runtime_state = UrRuntimeState::kPlaying;
    ++programs_started;
    first_servo_at = -1.0;
    Log("program '" + run->name + "' started");
    run->thread = std::thread([this, run] { ProgramThread(run); });
    return {};
  }

  void ProgramThread(std::shared_ptr<Run> run) {
    Host host(this, run.get());
    std::string error;
    {
      std::unique_lock<std::mutex> lock(m);
      cv_script.wait(lock, [&] { return run->turn || run->killed.load(); });
    }
    if (!run->killed.load()) {
      try {
        run->program.Run(host);
      } catch (const ProgramKilled&) {
      } catch (const ScriptError& e) {
        error = std::string("runtime error: ") + e.what();
      }
    }
    std::lock_guard<std::mutex> lock(m);
    run->finished = true;
    run->turn = false;
    if (prog == run) {
      if (!error.empty()) {
        last_error = error;
        Log("program '" + run->name + "': " + error);
        Text(error, rtde::TextLevel::kError);
      } else {
        Log("program '" + run->name + "' ended");
      }
      zombies.push_back(prog);
      prog.reset();
      paused = false;
      watchdogs.clear();
      runtime_state = UrRuntimeState::kStopped;
      if (v_cmd.cwiseAbs().maxCoeff() > 0.0) brake = std::max(brake.value_or(0.0), kStopjDeceleration);
    }
    cv_ctrl.notify_all();
  }

  // Blocks the script thread until the controller has executed the request.
  void Block(Run& run, Request r, std::unique_lock<std::mutex>& lock) {
    run.request = r;
    run.turn = false;
    cv_ctrl.notify_all();
    cv_script.wait(lock, [&] { return run.turn || run.killed.load(); });
    if (run.killed.load()) throw ProgramKilled();
  }

  // ---- built-ins (script thread) ----
  static std::vector<std::optional<Value>> Bind(const std::string& fn, const std::vector<Value>& args,
                                                const KeywordArgs& kwargs,
                                                const std::vector<std::string>& params,
                                                std::size_t required, int line) {
    if (args.size() > params.size()) {
      throw ScriptError(line, fn + "() takes at most " + std::to_string(params.size()) +
                                  " arguments, got " + std::to_string(args.size()));
    }
    std::vector<std::optional<Value>> out(params.size());
    for (std::size_t i = 0; i < args.size(); ++i) out[i] = args[i];
    for (const auto& [k, v] : kwargs) {
      const auto it = std::find(params.begin(), params.end(), k);
      if (it == params.end()) throw ScriptError(line, fn + "(): unknown keyword argument '" + k + "'");
      const auto idx = static_cast<std::size_t>(it - params.begin());
      if (out[idx]) throw ScriptError(line, fn + "(): argument '" + k + "' given twice");
      out[idx] = v;
    }
    for (std::size_t i = 0; i < required; ++i) {
      if (!out[i]) throw ScriptError(line, fn + "(): missing argument '" + params[i] + "'");
    }
    return out;
  }

  static int RegisterArg(const std::optional<Value>& v, const std::string& fn, int line, int max) {
    if (!v || v->kind != Value::Kind::kInt) throw ScriptError(line, fn + "(): register address must be an int");
    if (v->i < 0 || v->i >= max) {
      throw ScriptError(line, fn + "(): register address " + std::to_string(v->i) + " outside 0-" +
                                  std::to_string(max - 1));
    }
    return static_cast<int>(v->i);
  }

  static Ur10Joints JointsArg(const std::optional<Value>& v, const std::string& fn, int line) {
    if (!v || v->kind != Value::Kind::kList || v->list.size() != 6) {
      throw ScriptError(line, fn + "(): expected a list of 6 joint positions");
    }
    Ur10Joints q;
    for (int i = 0; i < 6; ++i) {
      q[i] = v->list[static_cast<std::size_t>(i)].AsNumber(line, fn.c_str());
      if (!std::isfinite(q[i])) throw ScriptError(line, fn + "(): joint " + std::to_string(i) + " not finite");
    }
    return q;
  }

  static Value JointsValue(const Ur10Joints& q) {
    std::vector<Value> l;
    for (int i = 0; i < 6; ++i) l.push_back(Value::Float(q[i]));
    return Value::List(std::move(l));
  }

  Value Builtin(Run& run, const std::string& fn, const std::vector<Value>& args,
                const KeywordArgs& kw, int line) {
    std::unique_lock<std::mutex> lock(m);
    if (run.killed.load()) throw ProgramKilled();
    if (fn == "read_input_integer_register") {
      const auto a = Bind(fn, args, kw, {"address"}, 1, line);
      return Value::Int(in_int[static_cast<std::size_t>(RegisterArg(a[0], fn, line, kRegisters))]);
    }
    if (fn == "read_input_float_register") {
      const auto a = Bind(fn, args, kw, {"address"}, 1, line);
      return Value::Float(in_double[static_cast<std::size_t>(RegisterArg(a[0], fn, line, kRegisters))]);
    }
    if (fn == "read_input_boolean_register") {
      const auto a = Bind(fn, args, kw, {"address"}, 1, line);
      return Value::Bool(in_bits[static_cast<std::size_t>(RegisterArg(a[0], fn, line, 128))]);
    }
    if (fn == "read_output_integer_register") {
      const auto a = Bind(fn, args, kw, {"address"}, 1, line);
      return Value::Int(out_int[static_cast<std::size_t>(RegisterArg(a[0], fn, line, kRegisters))]);
    }
    if (fn == "write_output_integer_register") {
      const auto a = Bind(fn, args, kw, {"address", "value"}, 2, line);
      const int r = RegisterArg(a[0], fn, line, kRegisters);
      if (a[1]->kind != Value::Kind::kInt) throw ScriptError(line, fn + "(): value must be an int");
      if (a[1]->i < INT32_MIN || a[1]->i > INT32_MAX) throw ScriptError(line, fn + "(): value outside int32");
      out_int[static_cast<std::size_t>(r)] = static_cast<int32_t>(a[1]->i);
      return Value::None();
    }
    if (fn == "write_output_float_register") {
      const auto a = Bind(fn, args, kw, {"address", "value"}, 2, line);
      out_double[static_cast<std::size_t>(RegisterArg(a[0], fn, line, kRegisters))] =
          a[1]->AsNumber(line, fn.c_str());
      return Value::None();
    }
    if (fn == "write_output_boolean_register") {
      const auto a = Bind(fn, args, kw, {"address", "value"}, 2, line);
      if (a[1]->kind != Value::Kind::kBool) throw ScriptError(line, fn + "(): value must be a bool");
      out_bits[static_cast<std::size_t>(RegisterArg(a[0], fn, line, 128))] = a[1]->b;
      return Value::None();
    }
    if (fn == "rtde_set_watchdog") {
      const auto a = Bind(fn, args, kw, {"variable_name", "min_frequency", "action"}, 2, line);
      if (a[0]->kind != Value::Kind::kString || !rtde::InputFieldType(a[0]->s)) {
        throw ScriptError(line, fn + "(): '" + a[0]->ToText() + "' is not an RTDE input variable");
      }
      const double f = a[1]->AsNumber(line, fn.c_str());
      if (!(f > 0.0)) throw ScriptError(line, fn + "(): min_frequency must be > 0");
      const std::string action = a[2] ? a[2]->ToText() : "pause";
      if (action != "ignore" && action != "pause" && action != "stop") {
        throw ScriptError(line, fn + "(): action must be \"ignore\", \"pause\" or \"stop\"");
      }
      watchdogs.erase(std::remove_if(watchdogs.begin(), watchdogs.end(),
                                     [&](const Watchdog& w) { return w.field == a[0]->s; }),
                      watchdogs.end());
      watchdogs.push_back({a[0]->s, f, action, timestamp});
      Log("watchdog on " + a[0]->s + " at " + Fmt(f) + " Hz, action " + action);
      return Value::None();
    }
    if (fn == "textmsg") {
      const auto a = Bind(fn, args, kw, {"s1", "s2"}, 1, line);
      Log("textmsg: " + a[0]->ToText() + (a[1] ? a[1]->ToText() : ""));
      return Value::None();
    }
    if (fn == "get_actual_joint_positions") {
      Bind(fn, args, kw, {}, 0, line);
      return JointsValue(arm_state.q);
    }
    if (fn == "get_target_joint_positions") {
      Bind(fn, args, kw, {}, 0, line);
      return JointsValue(q_cmd);
    }
    if (fn == "sync") {
      Bind(fn, args, kw, {}, 0, line);
      Request r;
      r.type = Motion::kSync;
      Block(run, r, lock);
      return Value::None();
    }
    if (fn == "sleep") {
      const auto a = Bind(fn, args, kw, {"t"}, 1, line);
      const double t = a[0]->AsNumber(line, fn.c_str());
      if (!(t >= 0.0) || t > 3600.0) throw ScriptError(line, "sleep(): t must be in [0, 3600] s");
      Request r;
      r.type = Motion::kSleep;
      r.remaining = t;
      Block(run, r, lock);
      return Value::None();
    }
    if (fn == "stopj") {
      const auto a = Bind(fn, args, kw, {"a"}, 1, line);
      const double d = a[0]->AsNumber(line, fn.c_str());
      if (!(d > 0.0)) throw ScriptError(line, "stopj(): a must be > 0");
      Request r;
      r.type = Motion::kStopj;
      r.decel = d;
      Block(run, r, lock);
      return Value::None();
    }
    if (fn == "servoj") {
      const auto a = Bind(fn, args, kw, {"q", "a", "v", "t", "lookahead_time", "gain"}, 1, line);
      Request r;
      r.type = Motion::kServo;
      r.target = JointsArg(a[0], fn, line);
      r.t = a[3] ? a[3]->AsNumber(line, fn.c_str()) : 0.008;
      const double lookahead = a[4] ? a[4]->AsNumber(line, fn.c_str()) : 0.1;
      const double gain = a[5] ? a[5]->AsNumber(line, fn.c_str()) : 300.0;
      if (!(r.t > 0.0 && r.t <= 1.0)) throw ScriptError(line, "servoj(): t must be in (0, 1] s");
      if (!(lookahead >= 0.03 && lookahead <= 0.2)) {
        throw ScriptError(line, "servoj(): lookahead_time " + Fmt(lookahead) + " outside [0.03, 0.2]");
      }
      if (!(gain >= 100 && gain <= 2000)) {
        throw ScriptError(line, "servoj(): gain " + Fmt(gain) + " outside [100, 2000]");
      }
      const Ur10Joints vmax = Eigen::Map<const Ur10Joints>(kUr10MaxJointSpeed.data());
      const Ur10Joints implied = (r.target - q_cmd).cwiseAbs() / std::max(r.t, opt.period_s);
      for (int j = 0; j < 6; ++j) {
        if (implied[j] > 1.5 * vmax[j]) {
          ProtectiveStop("servoj target needs joint " + std::to_string(j + 1) + " at " +
                         Fmt(implied[j]) + " rad/s (limit " + Fmt(vmax[j]) + ")");
          throw ProgramKilled();
        }
      }
      r.from = q_cmd;
      Block(run, r, lock);
      return Value::None();
    }
    throw ScriptError(line, "unknown function '" + fn + "' (not in the emulator's URScript subset)");
  }

  // ---- the controller step ----
  void ControllerLoop() {
    auto next = Clock::now();
    const auto period = Seconds(opt.period_s);
    while (!stop.load()) {
      next += period;
      std::this_thread::sleep_until(next);
      const auto now = Clock::now();
      if (now - next > 5 * period) next = now;  // fell far behind: do not burst
      Tick();
    }
  }

  void Tick() {
    // Join programs that have ended (outside the lock: they need it to finish).
    std::vector<std::shared_ptr<Run>> done;
    {
      std::lock_guard<std::mutex> lock(m);
      for (auto it = zombies.begin(); it != zombies.end();) {
        if ((*it)->finished) {
          done.push_back(*it);
          it = zombies.erase(it);
        } else {
          ++it;
        }
      }
    }
    for (auto& r : done) {
      if (r->thread.joinable()) r->thread.join();
    }

    bool drop = false;
    std::unique_lock<std::mutex> lock(m);
    const double dt = opt.period_s;
    timestamp += dt;

    if (pending_mode && timestamp >= pending_at) {
      robot_mode = *pending_mode;
      Log("robot_mode " + ToString(robot_mode));
      pending_mode.reset();
    }
    if (stale && stale_until >= 0.0 && timestamp >= stale_until) {
      stale = false;
      Log("RTDE stream resumes");
    }

    // Watchdogs of the running program.
    if (prog && !prog->finished) {
      for (const auto& w : watchdogs) {
        const auto it = input_updated_at.find(w.field);
        const double last = std::max(w.armed_at, it == input_updated_at.end() ? -1e9 : it->second);
        if (timestamp - last > 1.0 / w.min_frequency && w.action != "ignore") {
          ++watchdog_stops;
          const std::string msg = "RTDE watchdog: no update of " + w.field + " for " +
                                  Fmt(timestamp - last) + " s (min " + Fmt(w.min_frequency) +
                                  " Hz), action " + w.action;
          Log(msg);
          Text(msg, rtde::TextLevel::kError);
          if (w.action == "stop") {
            KillProgram("watchdog", kStopjDeceleration);
          } else {
            paused = true;
            runtime_state = UrRuntimeState::kPaused;
            if (v_cmd.cwiseAbs().maxCoeff() > 0.0) brake = kStopjDeceleration;
          }
          break;
        }
      }
    }

    // Scheduled faults.
    if (first_servo_at >= 0.0) {
      const auto& f = opt.faults;
      const double since = timestamp - first_servo_at;
      auto due = [&](double at, bool& fired) {
        if (at >= 0.0 && !fired && since >= at) {
          fired = true;
          return true;
        }
        return false;
      };
      if (due(f.protective_stop_after_s, fired_pstop)) ProtectiveStop("injected fault");
      if (due(f.emergency_stop_after_s, fired_estop)) EmergencyStop();
      if (due(f.stale_stream_after_s, fired_stale)) {
        stale = true;
        stale_until = f.stale_stream_for_s >= 0.0 ? timestamp + f.stale_stream_for_s : -1.0;
        Log("injected fault: RTDE stream stale");
      }
      if (due(f.malformed_packet_after_s, fired_malformed)) {
        ++malformed_generation;
        Log("injected fault: malformed RTDE package");
      }
      if (due(f.drop_connection_after_s, fired_drop)) {
        drop = true;
        Log("injected fault: connections dropped");
      }
    }
    if (drop_pending) {
      drop = true;
      drop_pending = false;
    }

    // The program's turn: it runs until its next motion call (or its end).
    std::shared_ptr<Run> run = prog;
    if (run && !run->finished && !run->killed.load() && !paused &&
        (!run->request || run->request->done)) {
      run->request.reset();
      run->statements_this_turn.store(0);
      run->turn = true;
      cv_script.notify_all();
      const bool yielded = cv_ctrl.wait_for(lock, Seconds(opt.script_yield_timeout_s), [&] {
        return !run->turn || run->finished || run->killed.load();
      });
      if (!yielded && prog == run) {
        last_error = "runtime error: program '" + run->name + "' made no motion call or sync() for " +
                     Fmt(opt.script_yield_timeout_s) + " s";
        Log(last_error);
        Text(last_error, rtde::TextLevel::kError);
        KillProgram("no sync", kStopjDeceleration);
      }
    }

    // The command for this step.
    Ur10Joints q_new = q_cmd;
    auto brake_step = [&](double decel) {
      bool stopped = true;
      for (int j = 0; j < 6; ++j) {
        const double v = v_cmd[j];
        const double nv = std::copysign(std::max(0.0, std::abs(v) - decel * dt), v);
        q_new[j] = q_cmd[j] + nv * dt;
        stopped = stopped && nv == 0.0;
      }
      return stopped;
    };
    run = prog;
    Request* req = (run && !run->killed.load() && !paused && run->request && !run->request->done)
                       ? &*run->request
                       : nullptr;
    if (brake) {
      if (brake_step(*brake)) brake.reset();
    } else if (req) {
      switch (req->type) {
        case Motion::kServo: {
          if (first_servo_at < 0.0) first_servo_at = timestamp;
          ++servo_steps;
          const double s = std::clamp(scaling * slider, 0.0, 1.0);
          req->progress += s * dt / req->t;
          const double u = std::min(1.0, req->progress);
          q_new = req->from + (req->target - req->from) * u;
          if (req->progress >= 1.0 - 1e-9) req->done = true;
          break;
        }
        case Motion::kStopj:
          if (brake_step(req->decel)) req->done = true;
          break;
        case Motion::kSleep:
          req->remaining -= dt;
          if (req->remaining <= 1e-9) req->done = true;
          break;
        case Motion::kSync:
          req->done = true;
          break;
      }
    }
    v_cmd = (q_new - q_cmd) / dt;
    q_cmd = q_new;
    arm_state = arm->Step(dt, q_cmd);
    if (const auto why = arm->TakeProtectiveStop()) ProtectiveStop(*why);
    ++steps;
    for (auto& [id, s] : sessions) s.wake->Signal();
    lock.unlock();
    cv_step.notify_all();
    if (drop) DropAll();
  }

  void DropAll() {
    if (rtde_server) rtde_server->DropConnections();
    if (secondary_server) secondary_server->DropConnections();
    if (dashboard_server) dashboard_server->DropConnections();
  }

  // ---- RTDE ----
  rtde::FieldValue OutputValue(const std::string& name, rtde::FieldType type) const {
    if (name == "timestamp") return timestamp;
    if (name == "actual_q") return ToArray(arm_state.q);
    if (name == "actual_qd") return ToArray(arm_state.qd);
    if (name == "target_q") return ToArray(q_cmd);
    if (name == "target_qd") return ToArray(v_cmd);
    if (name == "actual_TCP_pose") return PoseVector(Ur10Fk(arm_state.q) * opt.X_FT);
    if (name == "target_TCP_pose") return PoseVector(Ur10Fk(q_cmd) * opt.X_FT);
    if (name == "robot_mode") return static_cast<int32_t>(robot_mode);
    if (name == "safety_mode" || name == "safety_status") return static_cast<int32_t>(safety_mode);
    if (name == "runtime_state") return static_cast<uint32_t>(runtime_state);
    if (name == "speed_scaling") return scaling;
    if (name == "target_speed_fraction") return slider;
    if (name == "robot_status_bits") {
      uint32_t b = 0;
      if (robot_mode == UrRobotMode::kPowerOn || robot_mode == UrRobotMode::kIdle ||
          robot_mode == UrRobotMode::kRunning) {
        b |= kUrRobotStatusPowerOn;
      }
      if (runtime_state == UrRuntimeState::kPlaying) b |= kUrRobotStatusProgramRunning;
      return b;
    }
    if (name == "safety_status_bits") {
      switch (safety_mode) {
        case UrSafetyMode::kNormal: return kUrSafetyStatusNormal;
        case UrSafetyMode::kReduced: return kUrSafetyStatusReduced;
        case UrSafetyMode::kProtectiveStop:
          return kUrSafetyStatusProtectiveStopped | kUrSafetyStatusStoppedDueToSafety;
        case UrSafetyMode::kRobotEmergencyStop:
          return kUrSafetyStatusRobotEmergencyStopped | kUrSafetyStatusEmergencyStopped |
                 kUrSafetyStatusStoppedDueToSafety;
        case UrSafetyMode::kSystemEmergencyStop:
          return kUrSafetyStatusSystemEmergencyStopped | kUrSafetyStatusEmergencyStopped |
                 kUrSafetyStatusStoppedDueToSafety;
        default: return kUrSafetyStatusStoppedDueToSafety;
      }
    }
    if (int i = RegisterIndex(name, "output_int_register_"); i >= 0) return out_int[static_cast<std::size_t>(i)];
    if (int i = RegisterIndex(name, "output_double_register_"); i >= 0) return out_double[static_cast<std::size_t>(i)];
    if (int i = RegisterIndex(name, "output_bit_register_"); i >= 0) return out_bits[static_cast<std::size_t>(i)];
    if (int i = RegisterIndex(name, "input_int_register_"); i >= 0) return in_int[static_cast<std::size_t>(i)];
    if (int i = RegisterIndex(name, "input_double_register_"); i >= 0) return in_double[static_cast<std::size_t>(i)];
    if (int i = RegisterIndex(name, "input_bit_register_"); i >= 0) return in_bits[static_cast<std::size_t>(i)];
    return ZeroOf(type);  // a known field the emulator does not model
  }

  void ApplyInputs(const rtde::Recipe& recipe, const std::vector<rtde::FieldValue>& values) {
    std::optional<uint32_t> mask;
    std::optional<double> fraction;
    for (std::size_t k = 0; k < values.size(); ++k) {
      const std::string& name = recipe.names()[k];
      input_updated_at[name] = timestamp;
      if (int i = RegisterIndex(name, "input_int_register_"); i >= 0) {
        in_int[static_cast<std::size_t>(i)] = std::get<int32_t>(values[k]);
      } else if (int i2 = RegisterIndex(name, "input_double_register_"); i2 >= 0) {
        in_double[static_cast<std::size_t>(i2)] = std::get<double>(values[k]);
      } else if (int i3 = RegisterIndex(name, "input_bit_register_"); i3 >= 0) {
        in_bits[static_cast<std::size_t>(i3)] = std::get<bool>(values[k]);
      } else if (name == "speed_slider_mask") {
        mask = std::get<uint32_t>(values[k]);
      } else if (name == "speed_slider_fraction") {
        fraction = std::get<double>(values[k]);
      }
    }
    if (mask && *mask == 1 && fraction && std::isfinite(*fraction)) {
      slider = std::clamp(*fraction, 0.0, 1.0);
    }
  }

  void RtdeSession(TcpStream& stream, const std::atomic<bool>& stopping, WakeEvent& wake) {
    int id = 0;
    {
      std::lock_guard<std::mutex> lock(m);
      id = next_session++;
      sessions[id] = Session{&wake};
      Log("RTDE client " + stream.peer() + " connected");
    }
    struct Cleanup {
      Impl* impl;
      int id;
      std::string peer;
      ~Cleanup() {
        std::lock_guard<std::mutex> lock(impl->m);
        impl->sessions.erase(id);
        for (auto it = impl->input_owner.begin(); it != impl->input_owner.end();) {
          it = it->second == id ? impl->input_owner.erase(it) : std::next(it);
        }
        impl->Log("RTDE client " + peer + " disconnected");
      }
    } cleanup{this, id, stream.peer()};

    rtde::MessageSplitter splitter;
    std::optional<rtde::Recipe> output;
    double frequency = 125.0, acc = 0.0;
    std::map<uint8_t, rtde::Recipe> inputs;
    uint8_t next_recipe = 1;
    bool started = false;
    uint64_t last_step = 0;
    std::size_t text_index = 0;
    uint64_t malformed_seen = 0;
    {
      std::lock_guard<std::mutex> lock(m);
      text_index = texts.size();
      malformed_seen = malformed_generation;
    }
    const double write_timeout = 0.5;
    auto send = [&](const rtde::Message& msg) {
      const auto bytes = rtde::Encode(msg);
      stream.WriteAll(bytes.data(), bytes.size(), write_timeout);
    };

    uint8_t buf[8192];
    while (!stopping.load()) {
      const std::size_t n = stream.ReadSome(buf, sizeof(buf), 0.5, &wake);
      wake.Clear();
      splitter.Feed(buf, n);
      for (;;) {
        std::optional<rtde::Message> msg;
        try {
          msg = splitter.Next();
        } catch (const rtde::ProtocolError& e) {
          std::lock_guard<std::mutex> lock(m);
          Log("RTDE client " + stream.peer() + " sent a corrupt stream, closing: " + e.what());
          return;
        }
        if (!msg) break;
        using rtde::MessageType;
        try {
          switch (msg->type) {
            case MessageType::kRequestProtocolVersion: {
              const uint16_t v = rtde::DecodeRequestProtocolVersion(*msg);
              send(rtde::EncodeAccepted(MessageType::kRequestProtocolVersion, v == 2));
              break;
            }
            case MessageType::kGetUrControlVersion:
              rtde::DecodeEmptyRequest(*msg, MessageType::kGetUrControlVersion);
              send(rtde::EncodeControllerVersion(opt.version));
              break;
            case MessageType::kSetupOutputs: {
              const auto req = rtde::DecodeSetupOutputs(*msg);
              rtde::SetupReply reply;
              bool ok = !started && req.frequency > 0.0 && std::isfinite(req.frequency);
              std::vector<rtde::FieldType> types;
              for (const auto& name : req.names) {
                const auto t = rtde::OutputFieldType(name);
                reply.types.emplace_back(t ? std::string(rtde::ToString(*t)) : "NOT_FOUND");
                if (t) types.push_back(*t); else ok = false;
              }
              if (ok) {
                reply.recipe_id = next_recipe++;
                output = rtde::Recipe(reply.recipe_id, req.names, types);
                const double max_hz = 1.0 / opt.period_s;
                frequency = std::min(req.frequency, max_hz);
                if (req.frequency > max_hz) {
                  send(rtde::EncodeTextMessage({"requested " + Fmt(req.frequency) + " Hz, streaming at " +
                                                    Fmt(max_hz) + " Hz", "pickbench-emulator",
                                                static_cast<uint8_t>(rtde::TextLevel::kWarning)}));
                }
              }
              send(rtde::EncodeSetupReply(MessageType::kSetupOutputs, reply));
              break;
            }
            case MessageType::kSetupInputs: {
              const auto names = rtde::DecodeSetupInputs(*msg);
              rtde::SetupReply reply;
              std::vector<rtde::FieldType> types;
              bool ok = true;
              {
                std::lock_guard<std::mutex> lock(m);
                for (const auto& name : names) {
                  const auto t = rtde::InputFieldType(name);
                  const auto owner = input_owner.find(name);
                  if (!t) {
                    reply.types.emplace_back("NOT_FOUND");
                    ok = false;
                  } else if (owner != input_owner.end() && owner->second != id) {
                    reply.types.emplace_back("IN_USE");
                    ok = false;
                  } else {
                    reply.types.emplace_back(rtde::ToString(*t));
                    types.push_back(*t);
                  }
                }
                if (ok) {
                  for (const auto& name : names) input_owner[name] = id;
                }
              }
              if (ok) {
                reply.recipe_id = next_recipe++;
                inputs.emplace(reply.recipe_id, rtde::Recipe(reply.recipe_id, names, types));
              }
              send(rtde::EncodeSetupReply(MessageType::kSetupInputs, reply));
              break;
            }
            case MessageType::kStart:
              rtde::DecodeEmptyRequest(*msg, MessageType::kStart);
              started = output.has_value();
              acc = 1.0;  // the first package goes out at the next step
              send(rtde::EncodeAccepted(MessageType::kStart, started));
              break;
            case MessageType::kPause:
              rtde::DecodeEmptyRequest(*msg, MessageType::kPause);
              started = false;
              send(rtde::EncodeAccepted(MessageType::kPause, true));
              break;
            case MessageType::kDataPackage: {
              const auto pkg = rtde::DecodeDataPackage(*msg);
              const auto it = inputs.find(pkg.recipe_id);
              if (it == inputs.end()) {
                throw rtde::ProtocolError("data package for unknown input recipe " +
                                          std::to_string(pkg.recipe_id));
              }
              const auto values = it->second.Unpack(pkg);
              std::lock_guard<std::mutex> lock(m);
              ApplyInputs(it->second, values);
              break;
            }
            case MessageType::kTextMessage:
              break;
          }
        } catch (const rtde::ProtocolError& e) {
          // A bad message (not a corrupt stream): report it and go on, as a tolerant peer.
          std::lock_guard<std::mutex> lock(m);
          Log("RTDE client " + stream.peer() + ": " + e.what());
          Text(std::string("bad message: ") + e.what(), rtde::TextLevel::kError);
        }
      }

      // Output stream and controller messages.
      std::vector<rtde::Message> out;
      {
        std::lock_guard<std::mutex> lock(m);
        for (; text_index < texts.size(); ++text_index) out.push_back(rtde::EncodeTextMessage(texts[text_index]));
        if (started && output && steps > last_step) {
          last_step = steps;
          acc += frequency * opt.period_s;
          if (acc >= 1.0 - 1e-9 && !stale) {
            acc -= 1.0;
            std::vector<rtde::FieldValue> values;
            values.reserve(output->size());
            for (std::size_t k = 0; k < output->size(); ++k) {
              values.push_back(OutputValue(output->names()[k], output->types()[k]));
            }
            auto m2 = rtde::EncodeDataPackage(output->Pack(values));
            if (malformed_seen != malformed_generation) {
              malformed_seen = malformed_generation;
              m2.payload.pop_back();  // one byte short of the recipe
            }
            out.push_back(std::move(m2));
          } else if (acc >= 1.0) {
            acc = 1.0;
          }
        }
      }
      for (const auto& msg : out) send(msg);
    }
  }

  // ---- secondary (script) port ----
  void SecondarySession(TcpStream& stream, const std::atomic<bool>& stopping, WakeEvent& wake) {
    {
      std::lock_guard<std::mutex> lock(m);
      Log("script client " + stream.peer() + " connected");
    }
    std::string pending, program;
    int depth = 0;
    auto next_keepalive = Clock::now();
    char buf[4096];
    while (!stopping.load()) {
      if (Clock::now() >= next_keepalive) {
        // A header-only state package at 10 Hz (int32 length 5, type 16 ROBOT_STATE): enough
        // for a client that drains the stream; not the real package contents.
        const uint8_t keepalive[5] = {0, 0, 0, 5, 16};
        stream.WriteAll(keepalive, sizeof(keepalive), 0.5);
        next_keepalive = Clock::now() + std::chrono::milliseconds(100);
      }
      const std::size_t n = stream.ReadSome(buf, sizeof(buf), 0.1, &wake);
      wake.Clear();
      pending.append(buf, n);
      if (pending.size() > 1 << 20) {
        std::lock_guard<std::mutex> lock(m);
        Log("script client " + stream.peer() + ": more than 1 MiB without a complete program, closing");
        return;
      }
      std::size_t nl;
      while ((nl = pending.find('\n')) != std::string::npos) {
        const std::string line = pending.substr(0, nl);
        pending.erase(0, nl + 1);
        program += line + "\n";
        depth = std::max(0, depth + urscript::BlockDepthChange(line));
        if (depth == 0) {
          bool blank = program.find_first_not_of(" \t\r\n") == std::string::npos;
          if (!blank) StartProgram(program);
          program.clear();
        }
      }
    }
  }

  // ---- dashboard ----
  std::string Dashboard(const std::string& raw) {
    std::string cmd = raw;
    while (!cmd.empty() && (cmd.back() == '\r' || cmd.back() == ' ')) cmd.pop_back();
    std::lock_guard<std::mutex> lock(m);
    Log("dashboard: " + cmd);
    if (cmd == "robotmode") return "Robotmode: " + ToString(robot_mode);
    if (cmd == "safetymode") return "Safetymode: " + ToString(safety_mode);
    if (cmd == "programState") {
      const char* s = runtime_state == UrRuntimeState::kPlaying  ? "PLAYING"
                      : runtime_state == UrRuntimeState::kPaused ? "PAUSED"
                                                                 : "STOPPED";
      return std::string(s) + " " + (program_name.empty() ? "<unnamed>" : program_name);
    }
    if (cmd == "running") {
      return std::string("Program running: ") + (runtime_state == UrRuntimeState::kPlaying ? "true" : "false");
    }
    if (cmd == "stop") {
      if (!prog) return "Failed to execute: stop";
      KillProgram("dashboard stop", kStopjDeceleration);
      return "Stopped";
    }
    if (cmd == "pause") {
      if (!prog || paused) return "Failed to execute: pause";
      paused = true;
      runtime_state = UrRuntimeState::kPaused;
      if (v_cmd.cwiseAbs().maxCoeff() > 0.0) brake = kStopjDeceleration;
      return "Pausing program";
    }
    if (cmd == "play") {
      if (!prog || !paused || safety_mode != UrSafetyMode::kNormal || robot_mode != UrRobotMode::kRunning) {
        return "Failed to execute: play";
      }
      paused = false;
      runtime_state = UrRuntimeState::kPlaying;
      return "Starting program";
    }
    if (cmd == "power on") {
      if (robot_mode == UrRobotMode::kPowerOff && safety_mode == UrSafetyMode::kNormal) {
        robot_mode = UrRobotMode::kPowerOn;
        pending_mode = UrRobotMode::kIdle;
        pending_at = timestamp + opt.power_on_delay_s;
      }
      return "Powering on";
    }
    if (cmd == "power off") {
      KillProgram("power off", opt.emergency_stop_deceleration);
      robot_mode = UrRobotMode::kPowerOff;
      pending_mode.reset();
      return "Powering off";
    }
    if (cmd == "brake release") {
      if (robot_mode == UrRobotMode::kIdle && safety_mode == UrSafetyMode::kNormal) {
        pending_mode = UrRobotMode::kRunning;
        pending_at = timestamp + opt.brake_release_delay_s;
      }
      return "Brake releasing";
    }
    if (cmd == "unlock protective stop") {
      if (safety_mode != UrSafetyMode::kProtectiveStop) return "Protective stop releasing";
      if (timestamp - protective_stop_at < opt.unlock_delay_s) {
        return "Cannot unlock protective stop until " + Fmt(opt.unlock_delay_s) +
               "s after occurrence. Always inspect cause of protective stop before unlocking";
      }
      safety_mode = UrSafetyMode::kNormal;
      Log("protective stop unlocked");
      return "Protective stop releasing";
    }
    if (cmd == "close safety popup") return "closing safety popup";
    if (cmd == "close popup") return "closing popup";
    if (cmd == "quit") return "Disconnected";
    return "Could not understand: '" + cmd + "'";
  }

  void DashboardSession(TcpStream& stream, const std::atomic<bool>& stopping, WakeEvent& wake) {
    stream.WriteAll(std::string(kDashboardBanner) + "\n", 0.5);
    std::string pending;
    char buf[1024];
    while (!stopping.load()) {
      const std::size_t n = stream.ReadSome(buf, sizeof(buf), 0.5, &wake);
      wake.Clear();
      pending.append(buf, n);
      if (pending.size() > 4096) return;  // no line end in 4 kB: not a dashboard client
      std::size_t nl;
      while ((nl = pending.find('\n')) != std::string::npos) {
        const std::string cmd = pending.substr(0, nl);
        pending.erase(0, nl + 1);
        const std::string reply = Dashboard(cmd);
        stream.WriteAll(reply + "\n", 0.5);
        if (reply == "Disconnected") return;
      }
    }
  }
};

// ---------------------------------------------------------------------------------------------
UrEmulator::UrEmulator(UrEmulatorOptions options, std::unique_ptr<EmulatedArmModel> arm)
    : options_(std::move(options)), impl_(std::make_unique<Impl>()) {
  PB_CHECK(options_.period_s >= 0.001 && options_.period_s <= 0.1, "period_s " << options_.period_s);
  PB_CHECK(options_.speed_slider >= 0.0 && options_.speed_slider <= 1.0, "speed_slider in [0, 1]");
  PB_CHECK(options_.speed_scaling >= 0.0 && options_.speed_scaling <= 1.0, "speed_scaling in [0, 1]");
  Impl& d = *impl_;
  d.opt = options_;
  d.arm = arm ? std::move(arm) : std::make_unique<KinematicArmModel>(options_.initial_q);
  d.arm_state = d.arm->State();
  d.q_cmd = d.arm_state.q;
  d.timestamp = options_.start_timestamp_s;
  d.slider = options_.speed_slider;
  d.scaling = options_.speed_scaling;
  d.robot_mode = options_.start_running ? UrRobotMode::kRunning : UrRobotMode::kPowerOff;
  d.rtde_server = std::make_unique<TcpServer>(
      "RTDE", options_.host, options_.rtde_port,
      [&d](TcpStream& s, const std::atomic<bool>& stop, WakeEvent& w) { d.RtdeSession(s, stop, w); });
  d.secondary_server = std::make_unique<TcpServer>(
      "secondary", options_.host, options_.secondary_port,
      [&d](TcpStream& s, const std::atomic<bool>& stop, WakeEvent& w) { d.SecondarySession(s, stop, w); });
  d.dashboard_server = std::make_unique<TcpServer>(
      "dashboard", options_.host, options_.dashboard_port,
      [&d](TcpStream& s, const std::atomic<bool>& stop, WakeEvent& w) { d.DashboardSession(s, stop, w); });
  d.ctrl_thread = std::thread([&d] { d.ControllerLoop(); });
}

UrEmulator::~UrEmulator() {
  Impl& d = *impl_;
  d.rtde_server->Stop();
  d.secondary_server->Stop();
  d.dashboard_server->Stop();
  d.stop.store(true);
  if (d.ctrl_thread.joinable()) d.ctrl_thread.join();
  std::vector<std::shared_ptr<Impl::Run>> runs;
  {
    std::lock_guard<std::mutex> lock(d.m);
    d.KillProgram("controller shut down", kStopjDeceleration);
    runs.swap(d.zombies);
  }
  d.cv_script.notify_all();
  for (auto& r : runs) {
    if (r->thread.joinable()) r->thread.join();
  }
}

uint16_t UrEmulator::rtde_port() const { return impl_->rtde_server->port(); }
uint16_t UrEmulator::secondary_port() const { return impl_->secondary_server->port(); }
uint16_t UrEmulator::dashboard_port() const { return impl_->dashboard_server->port(); }

UrEmulatorStatus UrEmulator::Status() const {
  const Impl& d = *impl_;
  std::lock_guard<std::mutex> lock(d.m);
  UrEmulatorStatus s;
  s.timestamp = d.timestamp;
  s.steps = d.steps;
  s.q = d.arm_state.q;
  s.qd = d.arm_state.qd;
  s.q_command = d.q_cmd;
  s.robot_mode = d.robot_mode;
  s.safety_mode = d.safety_mode;
  s.runtime_state = d.runtime_state;
  s.program = d.program_name;
  s.last_program_error = d.last_error;
  s.programs_started = d.programs_started;
  s.watchdog_stops = d.watchdog_stops;
  s.servo_steps = d.servo_steps;
  s.speed_slider = d.slider;
  s.speed_scaling = d.scaling;
  s.rtde_clients = d.sessions.size();
  s.input_int.assign(d.in_int.begin(), d.in_int.end());
  s.output_int.assign(d.out_int.begin(), d.out_int.end());
  s.input_double.assign(d.in_double.begin(), d.in_double.end());
  s.output_double.assign(d.out_double.begin(), d.out_double.end());
  for (const auto* server : {d.rtde_server.get(), d.secondary_server.get(), d.dashboard_server.get()}) {
    const std::string e = server->last_handler_error();
    if (!e.empty()) s.server_errors += (s.server_errors.empty() ? "" : "; ") + e;
  }
  return s;
}

std::vector<std::string> UrEmulator::Log() const {
  std::lock_guard<std::mutex> lock(impl_->m);
  return {impl_->log.begin(), impl_->log.end()};
}

void UrEmulator::WaitSteps(uint64_t n) const {
  std::unique_lock<std::mutex> lock(impl_->m);
  const uint64_t target = impl_->steps + n;
  impl_->cv_step.wait(lock, [&] { return impl_->steps >= target || impl_->stop.load(); });
}

void UrEmulator::TriggerProtectiveStop(const std::string& reason) {
  std::lock_guard<std::mutex> lock(impl_->m);
  impl_->ProtectiveStop(reason);
}

void UrEmulator::TriggerEmergencyStop() {
  std::lock_guard<std::mutex> lock(impl_->m);
  impl_->EmergencyStop();
}

void UrEmulator::ReleaseEmergencyStop() {
  std::lock_guard<std::mutex> lock(impl_->m);
  if (IsEmergencyStop(static_cast<int32_t>(impl_->safety_mode))) {
    impl_->safety_mode = UrSafetyMode::kNormal;
    impl_->Log("emergency stop released (robot stays powered off)");
  }
}

void UrEmulator::DropConnections() {
  {
    std::lock_guard<std::mutex> lock(impl_->m);
    impl_->Log("connections dropped");
  }
  impl_->DropAll();
}

void UrEmulator::SetStaleStream(bool stale) {
  std::lock_guard<std::mutex> lock(impl_->m);
  impl_->stale = stale;
  impl_->stale_until = -1.0;
  impl_->Log(stale ? "RTDE stream stale (injected)" : "RTDE stream resumes");
}

void UrEmulator::SendMalformedPacket() {
  std::lock_guard<std::mutex> lock(impl_->m);
  ++impl_->malformed_generation;
  impl_->Log("malformed RTDE package (injected)");
}

void UrEmulator::SetSpeedScaling(double scaling) {
  PB_CHECK(scaling >= 0.0 && scaling <= 1.0, "speed scaling " << scaling << " outside [0, 1]");
  std::lock_guard<std::mutex> lock(impl_->m);
  impl_->scaling = scaling;
}

std::string UrEmulator::RunProgram(const std::string& text) { return impl_->StartProgram(text); }

std::string UrEmulator::ResetArm(const std::function<Ur10Joints()>& reset) {
  Impl& d = *impl_;
  std::lock_guard<std::mutex> lock(d.m);
  const auto& run = d.prog;
  if (run && run->request && !run->request->done && run->request->type == Impl::Motion::kServo) {
    return "a servo motion is running";
  }
  if (d.brake || d.v_cmd.cwiseAbs().maxCoeff() > 0.0) return "the arm is still moving";
  const Ur10Joints q = reset();
  d.q_cmd = q;
  d.v_cmd.setZero();
  d.arm_state = d.arm->State();
  d.Log("arm reset (twin scene reset)");
  return "";
}

}  // namespace pb
