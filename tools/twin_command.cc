// pickbench twin: the loopback twin of the real cell's controllers, backed by the simulated
// cell of a scenario (sim/twin/twin.h), until interrupted (SIGINT, SIGTERM) or --duration.
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/pick/cell_file.h"
#include "sim/twin/twin.h"
#include "tools/commands.h"

namespace pb {
namespace {

struct TwinCommandOptions {
  std::filesystem::path scenario;
  std::string seed;
  std::filesystem::path cell;
  std::string ports;
  std::vector<std::string> faults;
  std::string camera = "frames";
  std::string settle;
  std::string stale_periods;
  std::filesystem::path camera_dir;
  std::filesystem::path out;
  std::filesystem::path write_cell;
  double duration = 0;
  double render_hz = 4.0;
};

// The twin's default ports: those of the shipped loopback cell (models/cells/twin.yaml).
TwinPorts DefaultPorts() {
  TwinPorts p;
  const CellConfig twin = LoadCell(ResolveCellPath("twin"));
  const RealConfig& r = twin.real;
  p.rtde = r.controller.rtde_port;
  p.script = r.controller.script_port;
  p.dashboard = r.controller.dashboard_port;
  p.gripper = r.gripper.port;
  if (r.twin) p.control = r.twin->port;
  return p;
}

int RunTwin(const TwinCommandOptions& o) {
  const Scenario sc = LoadScenario(o.scenario, CellOption(o.cell));
  TwinOptions to;
  to.ports = DefaultPorts();
  if (!o.ports.empty()) ParseTwinPorts(o.ports, to.ports);
  for (const auto& f : o.faults) ParseTwinFault(f, to.faults);
  if (!o.seed.empty()) to.seed = ParseSeedOption("--seed", o.seed);
  if (o.camera != "kinect" && o.camera != "frames")
    throw InputError("--camera " + o.camera + ": expected kinect or frames");
  double settle = o.camera == "kinect" ? 1.0 : 0.4;
  if (!o.settle.empty()) {
    RealCameraConfig c;
    OverrideConfig(c, "--settle", "settle", o.settle);
    settle = c.settle;
  }
  double stale = 24;
  if (!o.stale_periods.empty()) {
    RealControllerConfig c;
    OverrideConfig(c, "--stale-periods", "stale_periods", o.stale_periods);
    stale = c.stale_periods;
  }
  to.render_hz = o.render_hz;
  to.out = o.out;
  bool temp_dir = false;
  to.camera_dir = o.camera_dir;
  if (to.camera_dir.empty()) {
    to.camera_dir = std::filesystem::temp_directory_path() / ("pickbench-twin-" + std::to_string(::getpid()));
    temp_dir = true;
  }
  // Signals go to this thread only (sigtimedwait below); the twin's threads inherit the mask.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  struct Cleanup {
    std::filesystem::path dir;
    bool remove;
    ~Cleanup() {
      std::error_code ec;
      if (remove) std::filesystem::remove_all(dir, ec);
    }
  } cleanup{to.camera_dir, temp_dir};

  Twin twin(sc, to);
  const TwinPorts p = twin.ports();
  if (!o.write_cell.empty()) twin.WriteCellFile(sc.cell_file, o.write_cell, o.camera, settle, stale);
  std::printf("pickbench twin: %s ready on %s: rtde %d, script %d, dashboard %d, gripper %d, control %d; camera "
              "streams in %s%s%s\n",
              sc.name.c_str(), twin.host().c_str(), p.rtde, p.script, p.dashboard, p.gripper, p.control,
              to.camera_dir.string().c_str(), o.write_cell.empty() ? "" : "; cell file ",
              o.write_cell.string().c_str());
  std::fflush(stdout);
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    timespec ts{0, 200 * 1000 * 1000};
    const int sig = sigtimedwait(&stop_signals, nullptr, &ts);
    if (sig == SIGINT || sig == SIGTERM) break;
    if (o.duration > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >= o.duration)
      break;
  }
  const nlohmann::json s = twin.Status();
  std::printf("pickbench twin: stopping after %d scene(s), %d pick(s), %d verdict(s); robot %s, safety %s%s%s\n",
              s.value("scenes", 0), s.value("picks", 0), s.value("verdicts", 0),
              s.value("robot_mode", std::string("?")).c_str(), s.value("safety_mode", std::string("?")).c_str(),
              twin.FiredFaults().empty() ? "" : "; faults fired: ",
              [&] {
                std::string f;
                for (const auto& x : twin.FiredFaults()) f += (f.empty() ? "" : ", ") + x;
                return f;
              }()
                  .c_str());
  std::fflush(stdout);
  return kExitOk;
}

}  // namespace

CommandRunner AddTwinCommand(CLI::App& app) {
  auto o = std::make_shared<TwinCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "twin", "loopback twin of the real cell's controllers (UR RTDE/script/dashboard, RG2 Modbus, camera) "
              "backed by the simulated scenario");
  cmd->add_option("scenario", o->scenario, "scenario YAML file")->required();
  cmd->add_option("--seed", o->seed, "seed of the first scene (clients place each trial's own)");
  cmd->add_option("--cell", o->cell, "cell file in place of the scenario's own (models/cells/NAME.yaml)");
  cmd->add_option("--ports", o->ports,
                  "0 (free ports) or rtde=N,script=N,dashboard=N,gripper=N,control=N (default: models/cells/twin.yaml's)");
  cmd->add_option("--fault", o->faults, "inject a fault (repeatable): " + TwinFaultNames())->expected(1)->take_all();
  cmd->add_option("--camera", o->camera, "the camera stream the written cell names: frames (default) | kinect (a live fakenect recording; drifts under load, see drivers/README.md)");
  cmd->add_option("--settle", o->settle, "s, the written cell's camera settle time (default 1 for kinect, 0.4 frames)");
  cmd->add_option("--stale-periods", o->stale_periods,
                  "the written cell's real.controller.stale_periods (default 24 = 200 ms for a loaded machine; a real cell: 3)");
  cmd->add_option("--camera-dir", o->camera_dir, "folder of the camera streams (default: a temporary one)");
  cmd->add_option("--out", o->out, "folder for verdicts.jsonl, the twin's physics verdict per pick");
  cmd->add_option("--write-cell", o->write_cell, "write a cell file for clients (the cell plus a real: section naming this twin)");
  cmd->add_option("--duration", o->duration, "s, stop after this long (default: until SIGINT/SIGTERM)")
      ->check(CLI::Range(0.0, 1e7));
  cmd->add_option("--render-hz", o->render_hz, "camera renders per second (default 4)")->check(CLI::Range(0.5, 30.0));
  return [cmd, o] { return cmd->parsed() ? RunTwin(*o) : -1; };
}

}  // namespace pb
