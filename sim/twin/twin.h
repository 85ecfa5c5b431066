// The loopback twin of the real cell's controllers (`pickbench twin SCENARIO`): on 127.0.0.1,
// the UR controller (RTDE, the script port running the control program, the dashboard;
// drivers/emulators/ur_emulator.h), the RG2's Compute Box (Modbus TCP;
// drivers/emulators/rg2_emulator.h) and the wrist camera's stream, all backed by the MuJoCo
// scene of the scenario (sim/twin/twin_models.h, twin_camera.h), so that the real backend
// (`pickbench pick ... --backend real --execute`) picks through the whole network path.
//
// Beyond the real protocols, one control port of the twin's own (drivers/twin_control.h; not
// part of UR's or OnRobot's protocols): it places each trial's seeded scene exactly as the
// simulator does, starts a pick's physics monitors, serves a fresh camera stream to a client,
// and scores a pick from the physics as the simulator does (sim/sim_backend.h ScoreOutcome),
// appending each verdict to verdicts.jsonl.
//
// Faults (as the real cell's can happen; each fires once): a dropped connection, a stale RTDE
// stream, a protective stop or an e-stop mid-motion, a malformed RTDE package (seconds after
// the first servo motion of a program), the gripper's safety error, slow or missing Modbus
// replies (seconds after the first accepted gripper command), the camera stream stopping
// (seconds after it started).
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>

#include "drivers/emulators/rg2_emulator.h"
#include "drivers/emulators/ur_emulator.h"
#include "pipeline/campaign/scenario.h"
#include "sim/renderer.h"
#include "sim/twin/twin_camera.h"
#include "sim/twin/twin_models.h"

namespace pb {

class TcpServer;

// TCP ports of the twin's servers (0 = a free one; see Twin::ports()).
struct TwinPorts {
  int rtde = 30004;
  int script = 30002;
  int dashboard = 29999;
  int gripper = 5502;   // the real Compute Box answers on 502 (privileged here)
  int control = 30500;  // the twin's own control port
};
// "0" (every port free) or "rtde=N,script=N,dashboard=N,gripper=N,control=N" (any of them).
// Throws InputError "--ports ...".
void ParseTwinPorts(const std::string& text, TwinPorts& ports);

// Each fault fires once. The arm's faults fire when the controller has spent that many
// seconds servoing (the sum of the motions' controller time since the twin started: "mid-
// motion", whatever the planning in between took); the gripper's that many seconds after its
// first accepted command; the camera's that many seconds after its first stream started.
struct TwinFaults {
  double drop_connection_after_s = -1;   // every UR and gripper connection drops
  double stale_stream_after_s = -1;      // RTDE data packages stop (the sockets stay open) ...
  double stale_stream_for_s = -1;        // ... for this long; < 0: for good
  double protective_stop_after_s = -1;
  double emergency_stop_after_s = -1;
  double malformed_packet_after_s = -1;  // one RTDE data package a byte short
  double gripper_safety_error_after_s = -1;
  double slow_modbus_after_s = -1;       // from then on every reply late by ...
  double slow_modbus_delay_s = 1.0;      // ... this (s)
  double missing_modbus_after_s = -1;    // from then on no reply at all
  // The camera's: that many seconds after the first camera stream was handed out, the stream
  // stops for good (no new frame folder; fakenect lists no new frame and the reader reaches
  // the end of INDEX.txt), so the next capture times out.
  double camera_timeout_after_s = -1;
};
// Adds one --fault "NAME[@SECONDS][=VALUE]" (see TwinFaultNames()). Throws InputError
// naming the option.
void ParseTwinFault(const std::string& spec, TwinFaults& faults);
// The fault names with what they do, for --help and errors.
std::string TwinFaultNames();

struct TwinOptions {
  std::string host = "127.0.0.1";
  TwinPorts ports;
  std::optional<std::uint64_t> seed;  // the first scene's seed (default: the scenario's)
  TwinFaults faults;
  std::filesystem::path camera_dir;   // where the camera streams go (required)
  std::filesystem::path out;          // verdicts.jsonl goes here; empty: none
  double render_hz = 4.0;
  double fakenect_hz = 10.0;
  double unlock_delay_s = 5.0;        // a protective stop can be unlocked this long after it
};

class Twin {
 public:
  // Builds the scene, settles the first seeded scene and starts every server. Throws
  // InputError (scenario, options), NetworkError (a port taken).
  Twin(const Scenario& scenario, TwinOptions options);
  ~Twin();
  Twin(const Twin&) = delete;
  Twin& operator=(const Twin&) = delete;

  TwinPorts ports() const;  // the bound ports
  const std::string& host() const { return options_.host; }
  UrEmulator& ur() { return *ur_; }
  Rg2Emulator& gripper() { return *rg2_; }
  TwinWorld& world() { return *world_; }
  TwinCamera& camera() { return *camera_; }

  // One control request (drivers/twin_control.h); the control port calls it, tests may too.
  nlohmann::json Handle(const nlohmann::json& request);
  nlohmann::json Status();
  // Faults fired so far, in order ("gripper: slow replies (1 s)").
  std::vector<std::string> FiredFaults() const;

  // A cell file for the twin's clients: the YAML of `cell_file` (the cell the twin was built
  // on) with a real: section naming this twin's servers, the camera source and its settle
  // time, and the staleness rule (real.controller.stale_periods: 24 = 200 ms by default, as
  // the drivers' motion tests use on a loaded machine; a real cell keeps 3); the safety speed
  // fraction is 1 (the speed --backend sim runs at).
  void WriteCellFile(const std::filesystem::path& cell_file, const std::filesystem::path& out,
                     const std::string& camera_source, double camera_settle_s, double stale_periods = 24) const;

 private:
  nlohmann::json Scene(std::uint64_t seed);
  std::string ChooseSceneTarget(const SimState& state, std::uint64_t seed);
  nlohmann::json Pick(const std::string& target, std::uint64_t seed);
  nlohmann::json Verdict(const nlohmann::json& request);
  void FaultLoop();
  void Fired(const std::string& what);

  Scenario scenario_;
  TwinOptions options_;
  std::unique_ptr<TwinWorld> world_;
  std::unique_ptr<TwinCamera> camera_;
  MujocoArmModel* arm_model_ = nullptr;  // owned by ur_
  std::unique_ptr<UrEmulator> ur_;
  std::unique_ptr<Rg2Emulator> rg2_;
  std::unique_ptr<TcpServer> control_;
  std::mutex control_mutex_;  // one request at a time
  std::uint64_t scene_seed_ = 0, pick_seed_ = 0;
  std::string target_;
  std::mutex target_renderer_mutex_;
  std::unique_ptr<Renderer> target_renderer_;  // made on the first scene: the visible-target draw
  int verdicts_ = 0;
  std::ofstream verdict_file_;
  mutable std::mutex fault_mutex_;
  std::vector<std::string> fired_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> camera_started_{false};
  std::thread fault_thread_;
};

}  // namespace pb
