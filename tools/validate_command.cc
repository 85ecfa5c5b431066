// pickbench validate CELL [SUITE] [--frames DIR] --out DIR: go or no-go for a cell before the
// real arm moves (pipeline/validation/validation.h): the reachability maps of the cell's test
// objects, simulated picks on a coarser subset, the safety envelope of the planned motions,
// the calibration check against recorded frames, the suite's success minimums, and the
// go/no-go table. Exit 0 go, 1 no-go, 2 bad input.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdio>

#include "pipeline/campaign/campaign.h"
#include "pipeline/core/camera_info.h"
#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/image_io.h"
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
};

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

void WritePng(const std::filesystem::path& file, const cv::Mat& bgr) {
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".png", bgr, bytes)) throw IoError(file.string() + ": cannot encode the PNG");
  WriteFile(file, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

int RunValidate(const ValidateOptions& opt) {
  const double t0 = Now();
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
  auto stage = [&](const char* name, double since) { res.stage_wall_s.push_back({name, Now() - since}); };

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

  // 3. Pipeline thresholds: the suite in process and, where this binary has it, the twin.
  ts = Now();
  if (suite.empty()) {
    res.suite_note = "no suite given and the cell names none (validation.suite)";
  } else {
    const Suite s = LoadSuite(suite);
    std::vector<std::string> backends = {"sim"};
    const std::vector<std::string> names = BackendNames();
    if (std::find(names.begin(), names.end(), "twin") != names.end()) backends.push_back("twin");
    res.suite_note = "suite " + suite.string() + " on " + std::to_string(backends.size()) + " backend(s)" +
                     (backends.size() == 1 ? " (this build has no twin backend: the network path was not run)" : "");
    for (const std::string& b : backends) {
      CampaignOptions co;
      co.backend = MakeBackendByName(b);
      co.inputs = {suite};
      co.cell = res.cell_file;
      co.jobs = b == "sim" ? opt.jobs : 1;
      if (!opt.suite_trials.empty()) co.trials = std::stoi(opt.suite_trials);
      co.out = opt.out / ("suite_" + b);
      if (std::filesystem::exists(co.out)) std::filesystem::remove_all(co.out);
      co.write_images = false;
      const CampaignSummary sum = RunCampaign(co);
      for (const SuiteEntry& e : s.scenarios) {
        const std::string name = LoadScenarioForRun(e.file, res.cell_file).name;
        const double min = e.min_success ? *e.min_success : s.min_success.value_or(0.0);
        for (const std::string& planner : s.planners) {
          const SuccessCell& c = sum.Cell(planner, name);
          res.suite.push_back({b, planner, name, c.successes, c.trials, c.rate, min, c.rate >= min - 1e-12});
        }
      }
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
  res.table = MakeGoTable(res, cell);
  WriteValidationReport(res, cell, opt.out);
  for (const auto& g : res.table)
    std::printf("%-4s %s: %s (threshold %s)%s%s\n", g.status == "pass" ? "ok" : g.status == "fail" ? "FAIL" : "--",
                g.check.c_str(), g.figure.c_str(), g.threshold.c_str(), g.note.empty() ? "" : "; ", g.note.c_str());
  std::printf("%s: %s in %.1f s; report %s\n", res.cell_name.c_str(), res.Go() ? "GO" : "NO-GO", res.wall_s,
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
  cmd->add_option("--out", o->out, "output directory")->required();
  return [cmd, o] { return cmd->parsed() ? RunValidate(*o) : -1; };
}

}  // namespace pb
