#include "sim/twin/twin.h"

#include <yaml-cpp/yaml.h>

#include <chrono>
#include <sstream>

#include "drivers/net/tcp_server.h"
#include "pipeline/core/check.h"
#include "pipeline/core/clock.h"
#include "pipeline/core/config.h"
#include "pipeline/core/file_io.h"
#include "sim/renderer.h"
#include "sim/sim_backend.h"
#include "sim/target_choice.h"

namespace pb {

namespace {

using Clock = std::chrono::steady_clock;

double ParseNumber(const std::string& option, const std::string& what, const std::string& text) {
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used != text.size() || !std::isfinite(v) || v < 0) throw std::invalid_argument(text);
    return v;
  } catch (const std::exception&) {
    throw InputError(option + ": " + what + ": expected a number >= 0, got '" + text + "'");
  }
}

nlohmann::json Refused(const std::string& error, const std::string& message) {
  return {{"ok", false}, {"error", error}, {"message", message}};
}

}  // namespace

void ParseTwinPorts(const std::string& text, TwinPorts& ports) {
  if (text == "0") {
    ports = {0, 0, 0, 0, 0};
    return;
  }
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) {
    const auto eq = item.find('=');
    if (eq == std::string::npos)
      throw InputError("--ports " + text + ": '" + item + "' is not NAME=PORT (names: rtde, script, dashboard, gripper, control; or 0 for free ports)");
    const std::string name = item.substr(0, eq);
    const double v = ParseNumber("--ports", name, item.substr(eq + 1));
    if (v > 65535 || v != std::floor(v)) throw InputError("--ports " + text + ": " + name + ": a port is 0-65535");
    int* p = name == "rtde" ? &ports.rtde : name == "script" ? &ports.script : name == "dashboard" ? &ports.dashboard
             : name == "gripper" ? &ports.gripper : name == "control" ? &ports.control : nullptr;
    if (!p) throw InputError("--ports " + text + ": unknown server '" + name + "' (rtde, script, dashboard, gripper, control)");
    *p = static_cast<int>(v);
  }
}

std::string TwinFaultNames() {
  return "drop_connection@T (every UR and gripper connection drops), stale_stream@T[=D] (no RTDE package for D s, "
         "default for good), protective_stop@T, estop@T, malformed_packet@T (one RTDE package a byte short): when "
         "the arm has been servoing T s; gripper_safety_error@T, slow_modbus@T[=D] (every Modbus reply D s late, "
         "default 1), missing_modbus@T (no Modbus replies): T s after the first accepted gripper command; "
         "camera_timeout@T (the camera stream stops for good): T s after the first camera stream started";
}

void ParseTwinFault(const std::string& spec, TwinFaults& f) {
  std::string name = spec, at, value;
  if (const auto eq = name.find('='); eq != std::string::npos) value = name.substr(eq + 1), name = name.substr(0, eq);
  if (const auto a = name.find('@'); a != std::string::npos) at = name.substr(a + 1), name = name.substr(0, a);
  const std::string option = "--fault " + spec;
  const double t = at.empty() ? 0.0 : ParseNumber(option, "time", at);
  auto no_value = [&] {
    if (!value.empty()) throw InputError(option + ": " + name + " takes no =VALUE");
  };
  if (name == "drop_connection") no_value(), f.drop_connection_after_s = t;
  else if (name == "stale_stream") {
    f.stale_stream_after_s = t;
    f.stale_stream_for_s = value.empty() ? -1.0 : ParseNumber(option, "duration", value);
  } else if (name == "protective_stop") no_value(), f.protective_stop_after_s = t;
  else if (name == "estop") no_value(), f.emergency_stop_after_s = t;
  else if (name == "malformed_packet") no_value(), f.malformed_packet_after_s = t;
  else if (name == "gripper_safety_error") no_value(), f.gripper_safety_error_after_s = t;
  else if (name == "slow_modbus") {
    f.slow_modbus_after_s = t;
    if (!value.empty()) f.slow_modbus_delay_s = ParseNumber(option, "delay", value);
  } else if (name == "missing_modbus") no_value(), f.missing_modbus_after_s = t;
  else if (name == "camera_timeout") no_value(), f.camera_timeout_after_s = t;
  else throw InputError(option + ": unknown fault '" + name + "' (faults: " + TwinFaultNames() + ")");
}

Twin::Twin(const Scenario& scenario, TwinOptions options) : scenario_(scenario), options_(std::move(options)) {
  if (scenario_.campaign.declutter)
    throw InputError(scenario_.Where("campaign.declutter") + ": the twin serves single picks (the real backend has no "
                                                            "place motion); use a plain pick scenario");
  if (options_.camera_dir.empty()) throw InputError("twin: no camera folder given");
  std::shared_ptr<const SimScene> scene = SimScene::Build(scenario_);
  world_ = std::make_unique<TwinWorld>(scene);
  const Ur10Joints observe = scene->observe_q();
  // The first scene, so the twin shows a settled bin before any client asks.
  scene_seed_ = pick_seed_ = options_.seed.value_or(scenario_.seed);
  {
    auto st = std::make_unique<SimState>(scene);
    std::string target_name;
    try {
      PlaceAndSettle(*st, scene_seed_);
      st->TeleportArm(observe);
      target_name = ChooseSceneTarget(*st, scene_seed_);
    } catch (const SceneNotSettledError& e) {
      std::fprintf(stderr, "twin: the first scene (seed %llu) did not settle: %s\n",
                   static_cast<unsigned long long>(scene_seed_), e.what());
    } catch (const TargetHiddenError& e) {
      std::fprintf(stderr, "twin: the first scene (seed %llu) has no target: %s\n",
                   static_cast<unsigned long long>(scene_seed_), e.what());
    }
    st->TeleportArm(observe);
    target_ = target_name;
    std::lock_guard<std::mutex> lock(world_->mutex());
    world_->Install(std::move(st), std::max(0, scene->ObjectIndex(target_name)));
  }
  if (!options_.out.empty()) {
    CreateDirectories(options_.out);
    verdict_file_.open(options_.out / "verdicts.jsonl", std::ios::app);
    if (!verdict_file_) throw IoError((options_.out / "verdicts.jsonl").string() + ": cannot open for appending");
  }
  TwinCameraOptions co;
  co.dir = options_.camera_dir;
  co.render_hz = options_.render_hz;
  co.fakenect_hz = options_.fakenect_hz;
  camera_ = std::make_unique<TwinCamera>(*world_, co);

  UrEmulatorOptions uo;
  uo.host = options_.host;
  uo.rtde_port = static_cast<uint16_t>(options_.ports.rtde);
  uo.secondary_port = static_cast<uint16_t>(options_.ports.script);
  uo.dashboard_port = static_cast<uint16_t>(options_.ports.dashboard);
  uo.initial_q = observe;
  uo.unlock_delay_s = options_.unlock_delay_s;
  // A twin shares its machine with the client and more: the interpreter's thread can be
  // descheduled for longer than the emulator's 0.1 s no-sync rule (which stopped the control
  // program on a machine at load 16); the rule stays, with room for that.
  uo.script_yield_timeout_s = 2.0;
  auto arm = std::make_unique<MujocoArmModel>(*world_);
  arm_model_ = arm.get();
  {
    std::lock_guard<std::mutex> lock(world_->mutex());
    arm_model_->Reset(observe);
  }
  ur_ = std::make_unique<UrEmulator>(uo, std::move(arm));

  Rg2EmulatorOptions ro;
  ro.host = options_.host;
  ro.port = static_cast<uint16_t>(options_.ports.gripper);
  ro.fingertip_offset_m = 0.0;  // the simulated pads are the fingertips
  ro.faults.safety_error_after_s = options_.faults.gripper_safety_error_after_s;
  rg2_ = std::make_unique<Rg2Emulator>(ro, std::make_unique<MujocoGripperModel>(*world_, ro.fingertip_offset_m));

  control_ = std::make_unique<TcpServer>(
      "twin control", options_.host, static_cast<uint16_t>(options_.ports.control),
      [this](TcpStream& stream, const std::atomic<bool>& stopping, WakeEvent& wake) {
        std::string pending;
        char buf[4096];
        while (!stopping.load()) {
          const std::size_t n = stream.ReadSome(buf, sizeof buf, 0.5, &wake);
          wake.Clear();
          pending.append(buf, n);
          if (pending.size() > (1 << 20)) return;
          std::size_t nl;
          while ((nl = pending.find('\n')) != std::string::npos) {
            const std::string line = pending.substr(0, nl);
            pending.erase(0, nl + 1);
            nlohmann::json reply;
            try {
              reply = Handle(nlohmann::json::parse(line));
            } catch (const nlohmann::json::exception& e) {
              reply = Refused("input", std::string("not a JSON request: ") + e.what());
            }
            stream.WriteAll(reply.dump() + "\n", 5.0);
          }
        }
      });
  fault_thread_ = std::thread([this] { FaultLoop(); });
}

Twin::~Twin() {
  stop_.store(true);
  if (fault_thread_.joinable()) fault_thread_.join();
  control_.reset();
  rg2_.reset();
  ur_.reset();
  camera_.reset();
}

TwinPorts Twin::ports() const {
  TwinPorts p;
  p.rtde = ur_->rtde_port();
  p.script = ur_->secondary_port();
  p.dashboard = ur_->dashboard_port();
  p.gripper = rg2_->port();
  p.control = control_->port();
  return p;
}

void Twin::Fired(const std::string& what) {
  std::lock_guard<std::mutex> lock(fault_mutex_);
  fired_.push_back(what);
}

std::vector<std::string> Twin::FiredFaults() const {
  std::lock_guard<std::mutex> lock(fault_mutex_);
  return fired_;
}

void Twin::FaultLoop() {
  const TwinFaults& f = options_.faults;
  std::optional<Clock::time_point> first_grip, stale_until, first_stream;
  bool slow = false, missing = false, dropped = false, stale = false, pstop = false, estop = false,
       malformed = false, camera = false;
  const double period = ur_->options().period_s;
  auto due = [](double after, bool& fired, double now) {
    if (after < 0 || fired || now < after) return false;
    fired = true;
    return true;
  };
  while (!stop_.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    const double servo_s = static_cast<double>(ur_->Status().servo_steps) * period;
    if (!first_grip && rg2_->Status().commands_accepted > 0) first_grip = Clock::now();
    const double grip_s = first_grip ? std::chrono::duration<double>(Clock::now() - *first_grip).count() : -1.0;
    if (!first_stream && camera_started_.load()) first_stream = Clock::now();
    const double stream_s =
        first_stream ? std::chrono::duration<double>(Clock::now() - *first_stream).count() : -1.0;
    if (due(f.camera_timeout_after_s, camera, stream_s)) {
      camera_->Stop();
      Fired("camera: stream stopped");
    }
    if (due(f.protective_stop_after_s, pstop, servo_s)) {
      ur_->TriggerProtectiveStop("injected fault");
      Fired("arm: protective stop");
    }
    if (due(f.emergency_stop_after_s, estop, servo_s)) {
      ur_->TriggerEmergencyStop();
      Fired("arm: emergency stop");
    }
    if (due(f.stale_stream_after_s, stale, servo_s)) {
      ur_->SetStaleStream(true);
      if (f.stale_stream_for_s >= 0) stale_until = Clock::now() + Seconds(f.stale_stream_for_s);
      Fired("arm: RTDE stream stale");
    }
    if (stale_until && Clock::now() >= *stale_until) {
      ur_->SetStaleStream(false);
      stale_until.reset();
    }
    if (due(f.malformed_packet_after_s, malformed, servo_s)) {
      ur_->SendMalformedPacket();
      Fired("arm: malformed RTDE package");
    }
    if (due(f.drop_connection_after_s, dropped, servo_s)) {
      ur_->DropConnections();
      rg2_->DropConnections();
      Fired("arm and gripper: connections dropped");
    }
    if (due(f.slow_modbus_after_s, slow, grip_s)) {
      rg2_->SetReplyDelay(f.slow_modbus_delay_s);
      Fired("gripper: every Modbus reply " + std::to_string(f.slow_modbus_delay_s) + " s late");
    }
    if (due(f.missing_modbus_after_s, missing, grip_s)) {
      rg2_->SetDropReplies(true);
      Fired("gripper: no Modbus replies");
    }
  }
}

nlohmann::json Twin::Handle(const nlohmann::json& req) {
  std::lock_guard<std::mutex> lock(control_mutex_);
  try {
    if (!req.is_object() || !req.contains("cmd") || !req["cmd"].is_string())
      return Refused("input", "a request is a JSON object with a \"cmd\"");
    const std::string cmd = req["cmd"];
    if (cmd == "scene") return Scene(req.at("seed").get<std::uint64_t>());
    if (cmd == "pick") return Pick(req.at("target").get<std::string>(), req.value("seed", pick_seed_));
    if (cmd == "verdict") return Verdict(req);
    if (cmd == "camera") {
      const std::filesystem::path dir = camera_->StartStream(req.value("source", std::string("kinect")));
      camera_started_.store(true);
      return {{"ok", true}, {"source", req.value("source", std::string("kinect"))}, {"folder", dir.string()}};
    }
    if (cmd == "status") return Status();
    return Refused("input", "unknown command '" + cmd + "' (scene, pick, verdict, camera, status)");
  } catch (const nlohmann::json::exception& e) {
    return Refused("input", std::string("bad request: ") + e.what());
  } catch (const InputError& e) {
    return Refused("input", e.what());
  } catch (const std::exception& e) {
    return Refused("internal", e.what());
  }
}

// The target of a scene as the simulator's backend draws it: among the objects the wrist
// camera sees from the observe pose (sim/target_choice.h), with the twin's own renderer.
std::string Twin::ChooseSceneTarget(const SimState& state, std::uint64_t seed) {
  std::lock_guard<std::mutex> lock(target_renderer_mutex_);
  if (!target_renderer_) target_renderer_ = std::make_unique<Renderer>(state.scene());
  std::vector<int> all(state.scene().objects().size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  return ChooseTarget(state, *target_renderer_, seed, all);
}

nlohmann::json Twin::Scene(std::uint64_t seed) {
  std::shared_ptr<const SimScene> scene = world_->scene_ptr();
  auto st = std::make_unique<SimState>(scene);
  const double w0 = WallSeconds();
  SettleReport rep;
  try {
    rep = PlaceAndSettle(*st, seed);
  } catch (const SceneNotSettledError& e) {
    return Refused("unsettled", e.what());
  } catch (const SimUnstableError& e) {
    return Refused("sim_unstable", std::string("settling: ") + e.what());
  }
  const Ur10Joints observe = scene->observe_q();
  st->TeleportArm(observe);
  std::string target_name;
  try {
    target_name = ChooseSceneTarget(*st, seed);
  } catch (const TargetHiddenError& e) {
    return Refused("target_hidden", e.what());
  }
  const int target = scene->ObjectIndex(target_name);
  // An arm still braking from a stop (a protective stop brakes for a fraction of a second) is
  // waited for; one that a client is servoing is refused.
  std::string refused;
  const auto deadline = Clock::now() + std::chrono::seconds(3);
  do {
    refused = ur_->ResetArm([&] {
      std::lock_guard<std::mutex> lock(world_->mutex());
      world_->Install(std::move(st), target);
      arm_model_->Reset(observe);
      return observe;
    });
    if (refused.find("still moving") == std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  } while (Clock::now() < deadline);
  if (!refused.empty()) return Refused("state", "cannot place a new scene now: " + refused);
  scene_seed_ = pick_seed_ = seed;
  target_ = target_name;
  camera_->SetPick(seed);
  nlohmann::json objects = nlohmann::json::array();
  for (const auto& o : scene->objects()) objects.push_back(o.name);
  return {{"ok", true},          {"target", target_name},           {"objects", objects},
          {"seed", seed},        {"settle_time", rep.settle_time}, {"settle_wall_s", WallSeconds() - w0}};
}

nlohmann::json Twin::Pick(const std::string& target, std::uint64_t seed) {
  const int index = world_->scene().ObjectIndex(target);
  if (index < 0) return Refused("input", "no object named '" + target + "' in scenario " + scenario_.name);
  {
    std::lock_guard<std::mutex> lock(world_->mutex());
    world_->BeginPick(index);
  }
  target_ = target;
  pick_seed_ = seed;
  camera_->SetPick(seed);
  return {{"ok", true}, {"target", target}, {"seed", seed}};
}

nlohmann::json Twin::Verdict(const nlohmann::json& req) {
  PickCycleResult cycle;
  cycle.failure = req.value("failure", std::string());
  cycle.grip_after_close = req.value("grip_after_close", false);
  TrialResult r;
  std::string outcome;
  std::string contact;
  {
    std::lock_guard<std::mutex> lock(world_->mutex());
    contact = world_->contact_stop;
    if (!world_->unstable.empty()) {
      outcome = "sim_unstable";
      r.message = world_->unstable;
      r.scored_by = {"physics: the simulation became invalid"};
    } else {
      // The twin's own protective stop for a contact is what the simulator calls a collision.
      if (cycle.failure == "stopped" && !contact.empty()) cycle.failure = "collision";
      outcome = ScoreOutcome(cycle, world_->world(), scenario_.scoring, r);
    }
  }
  if (!contact.empty()) r.message = "the twin stopped the arm: " + contact + (r.message.empty() ? "" : "; " + r.message);
  nlohmann::json scored = nlohmann::json::array();
  for (const auto& s : r.scored_by) scored.push_back("twin " + s);
  nlohmann::json displacement = nlohmann::json::object();
  for (const auto& [name, d] : r.displacement) displacement[name] = d;
  nlohmann::json v = {{"ok", true},
                      {"outcome", outcome},
                      {"lift_height", r.lift_height},
                      {"final_rise", r.final_rise},
                      {"held_at_end", r.held_at_end},
                      {"target_out_of_bin", r.target_out_of_bin},
                      {"displacement", displacement},
                      {"scored_by", scored},
                      {"message", r.message}};
  ++verdicts_;
  if (verdict_file_.is_open()) {
    nlohmann::json line = v;
    line.erase("ok");
    line["scene_seed"] = scene_seed_;
    line["pick_seed"] = pick_seed_;
    line["target"] = target_;
    line["cycle_failure"] = req.value("failure", std::string());
    verdict_file_ << line.dump() << "\n";
    verdict_file_.flush();
  }
  return v;
}

nlohmann::json Twin::Status() {
  const UrEmulatorStatus u = ur_->Status();
  const Rg2EmulatorStatus g = rg2_->Status();
  nlohmann::json q = nlohmann::json::array(), qd = nlohmann::json::array();
  for (int j = 0; j < 6; ++j) q.push_back(u.q[j]), qd.push_back(u.qd[j]);
  int scenes = 0, picks = 0;
  std::string contact, unstable;
  {
    std::lock_guard<std::mutex> lock(world_->mutex());
    scenes = world_->scenes;
    picks = world_->picks;
    contact = world_->contact_stop;
    unstable = world_->unstable;
  }
  return {{"ok", true},
          {"scenario", scenario_.name},
          {"scene_seed", scene_seed_},
          {"target", target_},
          {"scenes", scenes},
          {"picks", picks},
          {"verdicts", verdicts_},
          {"arm", {{"q", q}, {"qd", qd}, {"max_speed", u.qd.cwiseAbs().maxCoeff()}}},
          {"robot_mode", ToString(u.robot_mode)},
          {"safety_mode", ToString(u.safety_mode)},
          {"programs_started", u.programs_started},
          {"servo_steps", u.servo_steps},
          {"rtde_clients", u.rtde_clients},
          {"last_program_error", u.last_program_error},
          {"gripper", {{"width", g.width_m}, {"busy", g.busy}, {"grip_detected", g.grip_detected},
                       {"safety_error", g.safety_error}, {"commands_accepted", g.commands_accepted},
                       {"requests", g.requests}}},
          {"camera_renders", camera_->renders()},
          {"camera_error", camera_->error()},
          {"contact_stop", contact},
          {"unstable", unstable},
          {"faults_fired", FiredFaults()}};
}

void Twin::WriteCellFile(const std::filesystem::path& cell_file, const std::filesystem::path& out,
                         const std::string& camera_source, double camera_settle_s, double stale_periods) const {
  YAML::Node root = ParseYamlText(ReadConfigFile(cell_file, "cell file"), cell_file);
  const TwinPorts p = ports();
  YAML::Node real(YAML::NodeType::Map);
  real["controller"]["host"] = options_.host;
  real["controller"]["rtde_port"] = p.rtde;
  real["controller"]["script_port"] = p.script;
  real["controller"]["dashboard_port"] = p.dashboard;
  real["controller"]["stale_periods"] = stale_periods;
  real["gripper"]["host"] = options_.host;
  real["gripper"]["port"] = p.gripper;
  real["gripper"]["unit"] = 65;
  real["camera"]["source"] = camera_source;
  real["camera"]["settle"] = camera_settle_s;
  real["twin"]["host"] = options_.host;
  real["twin"]["port"] = p.control;
  root["real"] = real;
  // The twin is a simulation: the arm at the speed --backend sim runs the same scenario with,
  // so that the two agree trial by trial (a real cell's file keeps its own, 0.1 by default).
  root["safety"]["speed_fraction"] = 1.0;
  root["safety"]["max_speed_fraction"] = 1.0;
  root["name"] = root["name"] ? root["name"].as<std::string>() + "_twin" : std::string("twin");
  YAML::Emitter e;
  e << root;
  WriteFileAtomically(out, std::string("# Written by pickbench twin: the cell with the twin's loopback servers.\n") +
                               e.c_str() + "\n");
}

}  // namespace pb
