// pickbench validate CELL [SUITE] [--frames DIR] --out DIR: go or no-go for a cell before the
// real arm moves (pipeline/validation/validation.h): the reachability maps of the cell's test
// objects, simulated picks on a coarser subset, the safety envelope of the planned motions,
// the calibration check against recorded frames, the suite's success minimums, and the
// go/no-go table. Exit 0 go, 1 no-go, 2 bad input.
#include <fcntl.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <thread>

#include "pipeline/campaign/campaign.h"
#include "pipeline/core/camera_info.h"
#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/image_io.h"
#include "pipeline/perception/planner_registry.h"
#include "pipeline/validation/validation.h"
#include "sim/validation_sim.h"
#include "tools/commands.h"

namespace pb {
namespace {

struct ValidateOptions {
  std::string cell;
  std::filesystem::path suite;
  std::filesystem::path frames;
  std::filesystem::path out;
  int jobs = 2;
  std::string sim_stride;
  std::string suite_trials;
  std::optional<int> twin_trials;
};

// CPU seconds (user + system) of this process and its waited-for children (the campaign's workers).
double CpuNow() {
  double t = 0;
  for (const int who : {RUSAGE_SELF, RUSAGE_CHILDREN}) {
    rusage u{};
    getrusage(who, &u);
    t += u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
  }
  return t;
}

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// A frame folder (depth.png + camera_info.yaml), or a folder of frame folders.
std::vector<std::filesystem::path> FrameFolders(const std::filesystem::path& dir) {
  if (!std::filesystem::is_directory(dir)) throw InputError("--frames " + dir.string() + ": not a folder");
  if (std::filesystem::exists(dir / "depth.png")) return {dir};
  std::vector<std::filesystem::path> out;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.is_directory() && std::filesystem::exists(e.path() / "depth.png")) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  if (out.empty()) throw InputError("--frames " + dir.string() + ": no depth.png in it or in its folders");
  return out;
}

// |recorded - rendered| at the predicted pose, 0-30 mm from black to white; no board: blue.
cv::Mat ResidualImage(const cv::Mat& recorded, const CameraIntrinsics& K, const Eigen::Isometry3d& X_BC, const CellGeometry& g) {
  const CellDepthRender r = RenderCellDepth(g, K, X_BC, 4.0, 2);
  cv::Mat img(r.depth.rows, r.depth.cols, CV_8UC3, cv::Scalar(120, 60, 30));
  for (int y = 0; y < r.depth.rows; ++y)
    for (int x = 0; x < r.depth.cols; ++x) {
      const float zr = r.depth.at<float>(y, x), zm = recorded.at<float>(y * 2, x * 2);
      if (std::isnan(zr)) continue;
      if (!std::isfinite(zm) || zm <= 0) {
        img.at<cv::Vec3b>(y, x) = cv::Vec3b(128, 0, 128);
        continue;
      }
      const int v = static_cast<int>(std::clamp(std::abs(zm - zr) / 0.03 * 255.0, 0.0, 255.0));
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(255 - v), static_cast<uchar>(255 - v), 255);
    }
  cv::putText(img, "|recorded - rendered|: white 0, red >= 30 mm; blue: no board, purple: no reading", cv::Point(6, 16),
              cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return img;
}

// `pickbench twin SCENARIO --cell CELL` of this very binary as a child process on free ports of
// 127.0.0.1, as a user starts it (README "The real cell, and its loopback twin"): it writes the
// cell file its clients use (the cell plus a real: section naming its servers); stopped by its
// process id (SIGTERM, then SIGKILL after 20 s).
class TwinProcess {
 public:
  TwinProcess(const std::filesystem::path& scenario, const std::filesystem::path& cell, const std::filesystem::path& dir)
      : log_(dir / "twin.log"), client_cell_(dir / "cell.yaml") {
    CreateDirectories(dir);
    // This very binary through /proc/self/exe (also when its file was replaced since it started).
    const std::filesystem::path self = "/proc/self/exe";
    const std::vector<std::string> argv = {"pickbench", "twin", scenario.string(), "--cell", cell.string(),
                                           "--ports", "0", "--camera", "frames", "--write-cell", client_cell_.string(),
                                           "--camera-dir", (dir / "camera").string(), "--out", (dir / "twin").string()};
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
    const int rc = posix_spawn(&pid_, self.c_str(), &fa, nullptr, args.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) {
      pid_ = -1;
      throw IoError(self.string() + " twin (this binary's twin command): cannot start it: " + std::strerror(rc));
    }
  }
  ~TwinProcess() { Stop(); }
  TwinProcess(const TwinProcess&) = delete;
  TwinProcess& operator=(const TwinProcess&) = delete;

  // Waits for the twin's "ready" line; false (with the log's tail in `why`) when it ended first
  // or did not get ready within timeout_s.
  bool WaitReady(double timeout_s, std::string& why) {
    const double t0 = Now();
    while (Now() - t0 < timeout_s) {
      if (Log().find(" ready on ") != std::string::npos && std::filesystem::exists(client_cell_)) return true;
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        why = "the twin ended before it was ready: " + Tail();
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    why = "the twin was not ready within " + std::to_string(static_cast<int>(timeout_s)) + " s: " + Tail();
    return false;
  }
  // SIGTERM and wait (SIGKILL after 20 s); the twin's exit code, -1 when killed or not running.
  int Stop() {
    if (pid_ <= 0) return -1;
    ::kill(pid_, SIGTERM);
    int status = 0;
    const double t0 = Now();
    while (::waitpid(pid_, &status, WNOHANG) == 0) {
      if (Now() - t0 > 20) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  const std::filesystem::path& client_cell() const { return client_cell_; }
  std::string Tail() const {
    const std::string log = Log();
    return log.size() > 600 ? "..." + log.substr(log.size() - 600) : log;
  }

 private:
  std::string Log() const {
    std::error_code ec;
    if (!std::filesystem::exists(log_, ec)) return "";
    return ReadInputFile(log_, "twin log");
  }
  std::filesystem::path log_, client_cell_;
  pid_t pid_ = -1;
};

// Outcomes of the same (planner, scenario, seed) in two campaigns: "agree on K of N seeds".
std::string Agreement(const CampaignSummary& a, const CampaignSummary& b, const std::string& planner,
                      const std::string& scenario) {
  std::map<std::uint64_t, std::string> first;
  for (const auto& r : a.records)
    if (r.value("planner", "") == planner && r.value("scenario", "") == scenario)
      first[r.value("seed", std::uint64_t{0})] = r.value("outcome", "");
  int n = 0, agree = 0;
  for (const auto& r : b.records)
    if (r.value("planner", "") == planner && r.value("scenario", "") == scenario) {
      const auto it = first.find(r.value("seed", std::uint64_t{0}));
      if (it == first.end()) continue;
      ++n;
      agree += it->second == r.value("outcome", "");
    }
  return "outcomes agree with the in-process ones on " + std::to_string(agree) + " of " + std::to_string(n) + " seeds";
}

void WritePng(const std::filesystem::path& file, const cv::Mat& bgr) {
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".png", bgr, bytes)) throw IoError(file.string() + ": cannot encode the PNG");
  WriteFile(file, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

int RunValidate(const ValidateOptions& opt) {
  const double t0 = Now(), c0 = CpuNow();
  ValidationResult res;
  res.cell_file = ResolveCellPath(opt.cell);
  CellConfig cell = LoadCell(res.cell_file);
  if (!opt.sim_stride.empty()) OverrideConfig(cell.validation, "--sim-stride", "sim_stride", opt.sim_stride);
  res.cell_name = cell.name;
  const PickCell pc = MakePickCell(cell);
  std::printf("cell %s: observe_q [%.6f, %.6f, %.6f, %.6f, %.6f, %.6f] rad\n", cell.name.c_str(), pc.observe_q[0],
              pc.observe_q[1], pc.observe_q[2], pc.observe_q[3], pc.observe_q[4], pc.observe_q[5]);
  std::filesystem::path suite = opt.suite.empty() ? cell.validation.suite : opt.suite;
  if (!suite.empty() && !std::filesystem::exists(suite)) throw InputError("suite " + suite.string() + ": no such file");
  if (!suite.empty() && !IsSuiteFile(suite)) throw InputError(suite.string() + ": not a suite file (no top-level scenarios:)");
  std::vector<std::filesystem::path> frames;
  if (!opt.frames.empty()) frames = FrameFolders(opt.frames);
  CreateDirectories(opt.out);
  double cpu_since = CpuNow();
  auto stage = [&](const char* name, double since) {
    res.stage_wall_s.push_back({name, Now() - since});
    const double c = CpuNow();
    res.stage_cpu_s.push_back({name, c - cpu_since});
    cpu_since = c;
  };

  // 1. Reachability maps.
  double ts = Now();
  for (const ValidationObject& o : cell.validation.objects)
    for (const std::string& pose : o.poses) res.maps.push_back(MakeReachMap(pc, cell, o, pose, opt.jobs));
  stage("maps", ts);
  for (const auto& m : res.maps)
    std::printf("map %s %s: %zu samples, %.1f %% pickable\n", m.object.c_str(), m.pose.c_str(), m.samples.size(),
                100 * m.PickableFraction());

  // 2. Simulated picks on every sim_stride-th grid point (the middle one included), heading 0.
  ts = Now();
  const int stride = cell.validation.sim_stride;
  std::vector<SimPickRequest> requests;
  if (stride > 0) {
    std::size_t mi = 0;
    for (const ValidationObject& o : cell.validation.objects)
      for (const std::string& pose : o.poses) {
        const ReachMap& m = res.maps[mi++];
        const int cx = static_cast<int>(m.xs.size() - 1) / 2 % stride, cy = static_cast<int>(m.ys.size() - 1) / 2 % stride;
        for (int iy = cy; iy < static_cast<int>(m.ys.size()); iy += stride)
          for (int ix = cx; ix < static_cast<int>(m.xs.size()); ix += stride)
            requests.push_back({&o, pose, m.At(ix, iy, 0).at, m.At(ix, iy, 0).feasible});
      }
  }
  for (const SimPickResult& s : RunSimulatedPicks(res.cell_file, requests, opt.out / "sim_picks", opt.jobs))
    res.sim_picks.push_back({s.request.object->name, s.request.pose, s.request.at, s.request.map_feasible, s.outcome,
                             s.message, s.scenario});
  stage("simulated picks", ts);

  // 3. Pipeline thresholds: the suite in process and through the loopback twin's network path
  // (`pickbench twin` per scenario, the real backend against it with --execute), as a user
  // reaches the twin.
  ts = Now();
  if (suite.empty()) {
    res.suite_note = "no suite given and the cell names none (validation.suite)";
  } else {
    const Suite s = LoadSuite(suite);
    CampaignOptions co;
    co.backend = MakeBackendByName("sim");
    co.inputs = {suite};
    co.cell = res.cell_file;
    co.jobs = opt.jobs;
    if (!opt.suite_trials.empty()) co.trials = std::stoi(opt.suite_trials);
    co.out = opt.out / "suite_sim";
    if (std::filesystem::exists(co.out)) std::filesystem::remove_all(co.out);
    co.write_images = false;
    const CampaignSummary sum = RunCampaign(co);
    std::vector<std::string> names;
    for (const SuiteEntry& e : s.scenarios) {
      const std::string name = LoadScenarioForRun(e.file, res.cell_file).name;
      names.push_back(name);
      const double min = e.min_success ? *e.min_success : s.min_success.value_or(0.0);
      for (const std::string& planner : s.planners) {
        const SuccessCell& c = sum.Cell(planner, name);
        res.suite.push_back({"sim", planner, name, c.successes, c.trials, c.rate, min, c.rate >= min - 1e-12, ""});
      }
    }
    res.suite_note = "suite " + suite.string() + " in process (--backend sim, " + std::to_string(opt.jobs) + " job(s))";
    // The network path: planners that need the truth cannot run on it (the real cell has none).
    std::vector<std::string> twin_planners, truth_planners;
    for (const std::string& p : s.planners) {
      try {
        CheckPlannerName(p, false);
        twin_planners.push_back(p);
      } catch (const InputError&) {
        truth_planners.push_back(p);
      }
    }
    std::string skipped;
    for (const auto& p : truth_planners) skipped += (skipped.empty() ? "" : ", ") + p;
    if (!skipped.empty()) skipped = "; " + skipped + " not through the twin (needs the truth, which the network path has not)";
    const int twin_trials = opt.twin_trials.value_or(-1);
    if (twin_trials == 0 || twin_planners.empty()) {
      res.twin_status = "not run";
      res.twin_note = twin_trials == 0 ? "--twin-trials 0" : "every planner of the suite needs the truth" + skipped;
    } else {
      res.twin_note = "through `pickbench twin` (--backend real --execute, one trial at a time)" + skipped;
      std::string declutter;
      for (std::size_t i = 0; i < s.scenarios.size(); ++i) {
        const SuiteEntry& e = s.scenarios[i];
        if (LoadScenarioForRun(e.file, res.cell_file).campaign.declutter) {
          // The real backend picks one object per trial (drivers/real_backend.cc).
          declutter += (declutter.empty() ? "" : ", ") + names[i];
          continue;
        }
        const std::filesystem::path dir = opt.out / "suite_twin" / names[i];
        if (std::filesystem::exists(dir)) std::filesystem::remove_all(dir);
        TwinProcess twin(e.file, res.cell_file, dir);
        std::string why;
        if (!twin.WaitReady(180, why)) {
          res.twin_status = "fail";
          res.twin_note = names[i] + ": " + why;
          break;
        }
        CampaignOptions tc;
        tc.out = dir / "run";
        tc.backend = MakeBackendByName("real", {true, tc.out});
        tc.inputs = {e.file};
        tc.cell = twin.client_cell();
        tc.planners = twin_planners;
        tc.seed = s.seed;
        // The same seeds as in process (TrialSeed of the base seed, the scenario and the trial).
        const int in_process = co.trials ? *co.trials : e.trials.value_or(s.trials);
        tc.trials = twin_trials > 0 ? std::min(twin_trials, in_process) : in_process;
        tc.jobs = 1;
        tc.write_images = false;
        CampaignSummary ts_sum;
        try {
          ts_sum = RunCampaign(tc);
        } catch (const std::exception& x) {
          res.twin_status = "fail";
          res.twin_note = names[i] + " through the twin: " + x.what() + "; twin log: " + twin.Tail();
          break;
        }
        twin.Stop();
        const double min = e.min_success ? *e.min_success : s.min_success.value_or(0.0);
        for (const std::string& planner : twin_planners) {
          const SuccessCell& c = ts_sum.Cell(planner, names[i]);
          res.suite.push_back({"twin", planner, names[i], c.successes, c.trials, c.rate, min, c.rate >= min - 1e-12,
                               Agreement(sum, ts_sum, planner, names[i])});
        }
      }
      if (!declutter.empty() && res.twin_status.empty())
        res.twin_note += "; " + declutter + " not through the twin (declutter rounds: the real backend picks one object per trial)";
      if (res.twin_status.empty() &&
          std::none_of(res.suite.begin(), res.suite.end(), [](const SuiteRow& r) { return r.backend == "twin"; }))
        res.twin_status = "not run";
    }
  }
  stage("suite", ts);

  // 4. Safety envelope of every feasible map sample's motions, and their torques.
  ts = Now();
  std::vector<PlannedPick> picks;
  std::vector<const JointTrajectory*> trajs;
  for (const auto& m : res.maps)
    for (const auto& s : m.samples)
      if (s.feasible) {
        picks.push_back({&s.plan, s.handle_width});
        for (const JointTrajectory* t : {&s.plan.to_pregrasp, &s.plan.approach, &s.plan.lift, &s.plan.retreat}) trajs.push_back(t);
      }
  res.safety = MeasureSafetyEnvelope(picks, pc, cell.pick, std::max(cell.pick.check_dt, 0.02));
  if (!trajs.empty()) res.max_torque = MaxInverseDynamicsTorque(res.cell_file, trajs, 0.02);
  stage("safety", ts);

  // 5. Calibration against recorded frames (taken at the cell's observe configuration).
  ts = Now();
  const Eigen::Isometry3d X_BC = Ur10Fk(pc.observe_q, pc.robot.dh) * pc.X_FC;
  for (const auto& dir : frames) {
    const CameraIntrinsics K = ReadCameraInfoYaml(dir / "camera_info.yaml");
    const cv::Mat depth = ReadDepthPng16(dir / "depth.png");
    if (depth.rows != K.height || depth.cols != K.width)
      throw InputError((dir / "depth.png").string() + ": " + std::to_string(depth.cols) + "x" + std::to_string(depth.rows) +
                       " but camera_info.yaml says " + std::to_string(K.width) + "x" + std::to_string(K.height));
    CalibrationRow row;
    row.frame = dir;
    row.check = CheckCameraAgainstCell(depth, K, X_BC, pc.geometry);
    row.X_FC_corrected = pc.X_FC * row.check.X_CC;
    row.residual_png = "calibration_" + std::to_string(res.calibration.size()) + ".png";
    WritePng(opt.out / row.residual_png, ResidualImage(depth, K, X_BC, pc.geometry));
    std::printf("calibration %s: median residual %.1f mm, camera pose error %.1f mm / %.2f deg\n", dir.string().c_str(),
                row.check.median_abs * 1000, row.check.translation_error * 1000, row.check.rotation_error * 180 / M_PI);
    res.calibration.push_back(row);
  }
  stage("calibration", ts);

  // 6. Pictures, the table and the report.
  for (const auto& m : res.maps) {
    const std::filesystem::path png = "map_" + m.object + "_" + m.pose + ".png";
    WritePng(opt.out / png, DrawReachMap(m, pc, res.sim_picks));
    res.map_pngs.push_back(png);
  }
  res.wall_s = Now() - t0;
  res.cpu_s = CpuNow() - c0;
  res.table = MakeGoTable(res, cell);
  WriteValidationReport(res, cell, opt.out);
  for (const auto& g : res.table)
    std::printf("%-4s %s: %s (threshold %s)%s%s\n", g.status == "pass" ? "ok" : g.status == "fail" ? "FAIL" : "--",
                g.check.c_str(), g.figure.c_str(), g.threshold.c_str(), g.note.empty() ? "" : "; ", g.note.c_str());
  std::printf("%s: %s in %.1f s wall, %.1f s CPU; report %s\n", res.cell_name.c_str(), res.Go() ? "GO" : "NO-GO", res.wall_s, res.cpu_s,
              (opt.out / "report.html").string().c_str());
  return res.Go() ? kExitOk : kExitFailure;
}

}  // namespace

CommandRunner AddValidateCommand(CLI::App& app) {
  auto o = std::make_shared<ValidateOptions>();
  CLI::App* cmd = app.add_subcommand("validate", "go / no-go for a cell before the real arm moves: reachability maps, "
                                                 "safety envelope, calibration, the suite's thresholds");
  cmd->add_option("cell", o->cell, "cell file or name (models/cells/NAME.yaml)")->required();
  cmd->add_option("suite", o->suite, "suite file whose success minimums must hold (default: the cell's validation.suite)");
  cmd->add_option("--frames", o->frames, "recorded frame folder(s) of the empty or filled bin at the observe pose");
  cmd->add_option("--jobs", o->jobs, "threads for the maps and worker processes for the picks (default 2)")->check(CLI::Range(1, 64));
  cmd->add_option("--sim-stride", o->sim_stride, "simulated pick at every N-th grid point (0: none; default: the cell's)");
  cmd->add_option("--suite-trials", o->suite_trials, "trials per scenario of the suite (default: the suite's)")->check(CLI::Range(1, 100000));
  cmd->add_option("--twin-trials", o->twin_trials, "trials per scenario and planner of the suite through the loopback twin "
                                                  "(default: as many as in process; 0: not through the twin)")
      ->check(CLI::Range(0, 100000));
  cmd->add_option("--out", o->out, "output directory")->required();
  return [cmd, o] { return cmd->parsed() ? RunValidate(*o) : -1; };
}

}  // namespace pb
