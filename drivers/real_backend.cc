#include "drivers/real_backend.h"

#include <chrono>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iomanip>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <thread>

#include "drivers/camera/frame_stream.h"
#include "drivers/camera/kinect_camera.h"
#include "drivers/twin_control.h"
#include "drivers/ur/dashboard_client.h"
#include "drivers/ur/rtde_client.h"
#include "drivers/ur/ur_types.h"
#include "pipeline/core/check.h"
#include "pipeline/core/clock.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/image_io.h"
#include "pipeline/core/random.h"
#include "pipeline/perception/handle_overlay.h"
#include "pipeline/pick/grip_scorer.h"
#include "pipeline/robot/rg2_geometry.h"

namespace pb {

namespace {

using Clock = std::chrono::steady_clock;

MotionResult Result(MotionStatus status, StopCause cause, std::string message, double duration = 0) {
  MotionResult r;
  r.status = status;
  r.cause = cause;
  r.message = std::move(message);
  r.duration = duration;
  return r;
}

std::string Vec3(const Eigen::Vector3d& v) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(3) << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return os.str();
}

std::string Num(double x, int precision = 3) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(precision) << x;
  return os.str();
}

// The robot's modes from the dashboard, for the operator before anything runs; "" when it
// cannot be asked (the motion checks then say it from RTDE).
std::string DashboardReadiness(const RealControllerConfig& c) {
  try {
    DashboardOptions o;
    o.host = c.host;
    o.port = static_cast<uint16_t>(c.dashboard_port);
    DashboardClient d(o);
    const UrRobotMode robot = d.RobotMode();
    const UrSafetyMode safety = d.SafetyMode();
    std::string why;
    if (safety != UrSafetyMode::kNormal)
      why = "safety mode is " + ToString(safety) +
            (safety == UrSafetyMode::kProtectiveStop
                 ? ": find the cause, then unlock the protective stop on the teach pendant"
                 : IsEmergencyStop(static_cast<int32_t>(safety))
                       ? ": release the emergency stop, then power on and release the brakes on the pendant"
                       : "");
    else if (robot != UrRobotMode::kRunning)
      why = "robot mode is " + ToString(robot) + ": power on and release the brakes on the teach pendant";
    return why;
  } catch (const std::exception&) {
    return "";
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Checks

void CheckRealCell(const Scenario& sc) {
  const RealConfig& r = sc.cell.real;
  auto where = [&](const std::string& key) { return sc.sources.Where(key, sc.cell_file); };
  const std::string cell = sc.cell_file.empty() ? std::string("the cell file") : sc.cell_file.string();
  if (r.controller.host.empty())
    throw InputError(where("real.controller.host") +
                     ": no controller address: --backend real needs the UR controller's host in the "
                     "real: section of " + cell +
                     " (there is no default address; models/cells/twin.yaml has the loopback twin's)");
  if (r.gripper.host.empty())
    throw InputError(where("real.gripper.host") +
                     ": no gripper address: --backend real needs the RG2 Compute Box's host in the real: "
                     "section of " + cell + " (there is no default address)");
  if (r.camera.source == "frames" && r.camera.folder.empty() && !r.twin)
    throw InputError(where("real.camera.folder") +
                     ": camera source 'frames' needs the folder the frames are written to");
  if (sc.campaign.declutter)
    throw InputError(sc.Where("campaign.declutter") +
                     ": the real backend runs single picks only (it has no place motion for a lifted "
                     "object); run declutter rounds with --backend sim");
}

std::string CheckMotionAgainstCell(const JointTrajectory& traj, const PickCell& cell, double dt) {
  if (traj.empty()) return "";
  const SafetyConfig& s = cell.safety;
  const std::vector<Ur10Joints> samples = traj.Sample(dt);
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const Ur10Joints& q = samples[k];
    const double t = std::min(k * dt, traj.duration());
    for (int j = 0; j < 6; ++j) {
      if (!std::isfinite(q[j])) return "joint " + std::to_string(j + 1) + " is not finite at t = " + Num(t) + " s";
      if (q[j] < s.joint_lower[j] - 1e-9 || q[j] > s.joint_upper[j] + 1e-9)
        return "at t = " + Num(t) + " s of " + Num(traj.duration()) + " s joint " + std::to_string(j + 1) + " is at " +
               Num(q[j], 4) + " rad, outside the cell's limits [" + Num(s.joint_lower[j], 4) + ", " +
               Num(s.joint_upper[j], 4) + "] (safety.joint_lower / joint_upper)";
    }
    const Eigen::Vector3d p = Ur10Fk(q, cell.robot.dh).translation();
    for (int a = 0; a < 3; ++a)
      if (p[a] < s.workspace_min[a] - 1e-9 || p[a] > s.workspace_max[a] + 1e-9)
        return "at t = " + Num(t) + " s of " + Num(traj.duration()) + " s the flange is at " + Vec3(p) +
               " m in the base frame, outside the cell's workspace box " + Vec3(s.workspace_min) + " .. " +
               Vec3(s.workspace_max) + " (safety.workspace_min / workspace_max, axis " + "xyz"[a] + ")";
  }
  return "";
}

std::string OperatorMessage(const MotionResult& r) {
  if (r.ok()) return "";
  const std::string what = r.message.empty() ? "" : " (" + r.message + ")";
  switch (r.cause) {
    case StopCause::kProtectiveStop:
      return "real arm: PROTECTIVE STOP - the arm is stopped" + what +
             ". Find and remove the cause, then unlock the protective stop on the teach pendant (at least "
             "5 s after it) and start again; pickbench never unlocks it.";
    case StopCause::kEmergencyStop:
      return "real arm: EMERGENCY STOP - the arm is stopped and powered off" + what +
             ". Release the emergency stop, then power on and release the brakes on the teach pendant; "
             "pickbench never powers on or releases brakes.";
    case StopCause::kSafetyLimit:
      return r.message.rfind("refused before sending", 0) == 0
                 ? "real arm: REFUSED - the motion leaves the cell's safety limits and was not sent" + what +
                       ". Check the cell file's safety: section, the calibration (robot.dh) and the plan."
                 : "real arm: SAFETY MODE - the controller is not in normal mode, the arm holds" + what +
                       ". Clear the cause (safeguard, reduced mode) on the cell; pickbench resumes nothing.";
    case StopCause::kStaleData:
      return "real arm: STALE DATA - no RTDE package within real.controller.stale_periods controller periods; "
             "the arm was told to hold" + what +
             ". The control program brakes by itself (stopj) when set-points stop, and its RTDE "
             "watchdog stops it; check the network and the PC's load, then start again.";
    case StopCause::kConnectionLost:
      return "real arm: CONNECTION LOST" + what +
             ". The control program's watchdog stops the arm; check the controller and the network, "
             "then start again.";
    case StopCause::kControllerFault:
      return "real arm: CONTROLLER FAULT - the arm holds" + what +
             ". Read the controller's log on the pendant; pickbench restarts nothing.";
    case StopCause::kStartMismatch:
      return "real arm: NOT STARTED - the trajectory does not start where the arm is" + what + ".";
    case StopCause::kStopRequested:
      return "real arm: STOPPED on request" + what + ".";
    case StopCause::kContact:
      return "real arm: STOPPED by a contact" + what + ".";
    case StopCause::kNone:
      break;
  }
  return "real arm: " + ToString(r.status) + what + ".";
}

PlaceCheck CheckPlaceEmpty(const RgbdFrame& f, const Eigen::Vector3d& p_B) {
  PlaceCheck pc;
  const Eigen::Isometry3d X_CB = f.X_BC.inverse();
  const Eigen::Vector3d p_C = X_CB * p_B;
  if (f.depth.empty() || p_C.z() <= 0.05) {
    pc.verdict = "inconclusive";
    pc.message = "the target's place is behind the camera after the retreat";
    return pc;
  }
  // A disc across the line of sight.
  const Eigen::Vector3d axis = p_C.normalized();
  Eigen::Vector3d u = axis.cross(Eigen::Vector3d::UnitY());
  if (u.norm() < 1e-6) u = axis.cross(Eigen::Vector3d::UnitX());
  u.normalize();
  const Eigen::Vector3d v = axis.cross(u).normalized();
  int in_view = 0;
  for (int ring = 0; ring <= 2; ++ring) {
    const int n = ring == 0 ? 1 : 8 * ring;
    for (int k = 0; k < n; ++k) {
      const double a = 2 * M_PI * k / n, r = 0.0075 * ring;
      const Eigen::Vector3d q = p_C + r * (std::cos(a) * u + std::sin(a) * v);
      ++pc.samples;
      if (q.z() <= 0.05) continue;
      const Eigen::Vector2d px = f.intrinsics.Project(q);
      const int col = static_cast<int>(std::lround(px.x())), row = static_cast<int>(std::lround(px.y()));
      if (col < 0 || row < 0 || col >= f.depth.cols || row >= f.depth.rows) continue;
      ++in_view;
      const float z = f.depth.at<float>(row, col);
      if (!std::isfinite(z) || z <= 0) ++pc.no_reading;
      else if (z > q.z() + 0.03) ++pc.beyond;
      else if (z >= q.z() - 0.10) ++pc.at;
      else ++pc.in_front;
    }
  }
  const int valid = pc.beyond + pc.at + pc.in_front;
  std::ostringstream os;
  os << "place " << Vec3(p_B) << " m at " << Num(p_C.z(), 2) << " m from the camera: of " << pc.samples
     << " samples " << in_view << " in view, " << pc.beyond << " see past it, " << pc.at << " a surface at it, "
     << pc.in_front << " something in front, " << pc.no_reading << " no depth";
  pc.message = os.str();
  if (in_view < pc.samples * 6 / 10) {
    pc.verdict = "inconclusive";
    pc.message = "the target's place is out of view after the retreat; " + pc.message;
  } else if (valid < in_view / 2) {
    pc.verdict = "inconclusive";
    pc.message = "no depth at the target's place; " + pc.message;
  } else if (pc.beyond >= 0.7 * valid) {
    pc.verdict = "empty";
  } else if (pc.at >= 0.5 * valid) {
    pc.verdict = "occupied";
  } else {
    pc.verdict = "inconclusive";
    pc.message = (pc.in_front >= 0.5 * valid ? "the place is hidden behind the gripper or what it holds; "
                                             : "mixed depth at the place; ") +
                 pc.message;
  }
  return pc;
}

// ---------------------------------------------------------------------------------------------
// RealArm

RealArm::RealArm(const PickCell& cell, const RealControllerConfig& config, std::optional<UrMotionOptions> tuning,
                 bool operator_messages)
    : cell_(cell), operator_messages_(operator_messages) {
  if (const std::string why = DashboardReadiness(config); !why.empty())
    throw RtdeError(config.host + ":" + std::to_string(config.dashboard_port) +
                    ": the robot cannot move: " + why + "; pickbench powers nothing on and unlocks nothing");
  UrMotionOptions o = tuning.value_or(UrMotionOptions{});
  if (!tuning) {
    // The cell's staleness rule on both sides: the PC's and the control program's.
    o.rtde.stale_periods = config.stale_periods;
    o.program.stale_steps = static_cast<int>(std::lround(config.stale_periods));
    o.program.watchdog_hz = std::min(10.0, 0.5 / ((1.0 + config.stale_periods) * 0.008));
  }
  o.rtde.host = config.host;
  o.rtde.port = static_cast<uint16_t>(config.rtde_port);
  o.secondary_port = static_cast<uint16_t>(config.script_port);
  driver_ = std::make_unique<UrMotionDriver>(o);
  driver_->StartProgram();
  slider_ = std::min(cell_.safety.speed_fraction, cell_.safety.max_speed_fraction);
  driver_->SetSpeedSlider(slider_);
  Remember();
}

RealArm::~RealArm() = default;

void RealArm::Remember() const {
  try {
    const UrRobotState s = driver_->State();
    std::lock_guard<std::mutex> lock(mutex_);
    last_ = s;
    have_last_ = true;
  } catch (const std::exception&) {
    // Keep the last state: the link is gone, the motion calls report why.
  }
}

Ur10Joints RealArm::JointPositions() const {
  Remember();
  std::lock_guard<std::mutex> lock(mutex_);
  return last_.actual_q;
}

Eigen::Isometry3d RealArm::FlangePose() const { return Ur10Fk(JointPositions(), cell_.robot.dh); }

double RealArm::Now() const {
  Remember();
  std::lock_guard<std::mutex> lock(mutex_);
  if (!have_last_) return 0;
  // After the link is gone the controller's clock is extrapolated by the PC's.
  return last_.timestamp + std::chrono::duration<double>(Clock::now() - last_.received).count();
}

MotionResult RealArm::Report(MotionResult r) {
  Remember();
  if (!r.ok() && operator_messages_) std::fprintf(stderr, "%s\n", OperatorMessage(r).c_str());
  return r;
}

MotionResult RealArm::Execute(const JointTrajectory& trajectory, double timeout_s) {
  if (trajectory.empty()) return {};
  PlannedMotion pm;
  pm.trajectory = trajectory;
  const std::string why = CheckMotionAgainstCell(trajectory, cell_);
  if (!why.empty()) {
    pm.result = Result(MotionStatus::kStopped, StopCause::kSafetyLimit, "refused before sending: " + why);
  } else {
    try {
      pm.result = driver_->Follow(trajectory, timeout_s);
    } catch (const std::exception& e) {
      pm.result = Result(MotionStatus::kFault, StopCause::kControllerFault, e.what());
    }
  }
  motions_.push_back(pm);
  return Report(pm.result);
}

MotionResult RealArm::Hold(double seconds) {
  PlannedMotion pm;
  pm.hold_s = seconds;
  try {
    pm.result = driver_->Hold(seconds);
  } catch (const std::exception& e) {
    pm.result = Result(MotionStatus::kFault, StopCause::kControllerFault, e.what());
  }
  motions_.push_back(pm);
  return Report(pm.result);
}

void RealArm::Stop() { driver_->Stop(); }

// ---------------------------------------------------------------------------------------------
// DryRunArm

DryRunArm::DryRunArm(const PickCell& cell, const RealControllerConfig& config) : cell_(cell) {
  RtdeClientOptions o;
  o.host = config.host;
  o.port = static_cast<uint16_t>(config.rtde_port);
  o.input_int_count = 0;     // read only: no input register claimed, nothing written
  o.input_double_count = 0;
  o.speed_slider = false;
  o.output_int_count = 0;
  rtde_ = std::make_unique<RtdeClient>(o);
  rtde_->Start();
  const auto s = rtde_->WaitNext(0, 2.0);
  if (!s) throw RtdeError(rtde_->endpoint() + ": no RTDE data within 2 s");
  q_ = s->actual_q;
  clock_ = s->timestamp;
}

DryRunArm::~DryRunArm() = default;

Eigen::Isometry3d DryRunArm::FlangePose() const { return Ur10Fk(q_, cell_.robot.dh); }

Eigen::Isometry3d DryRunArm::MeasuredFlangePose() const {
  const auto s = rtde_->Latest();
  return Ur10Fk(s ? s->actual_q : q_, cell_.robot.dh);
}

std::string DryRunArm::NotReady() const {
  const auto s = rtde_->Latest();
  if (!s || rtde_->IsStale()) return "no fresh RTDE data";
  if (s->safety_mode != static_cast<int32_t>(UrSafetyMode::kNormal))
    return "safety_mode is " + DescribeSafetyMode(s->safety_mode);
  if (s->robot_mode != static_cast<int32_t>(UrRobotMode::kRunning))
    return "robot_mode is " + DescribeRobotMode(s->robot_mode);
  return "";
}

MotionResult DryRunArm::Execute(const JointTrajectory& trajectory, double /*timeout_s*/) {
  if (trajectory.empty()) return {};
  PlannedMotion pm;
  pm.trajectory = trajectory;
  const std::string why = CheckMotionAgainstCell(trajectory, cell_);
  const double start_error = (trajectory.start() - q_).cwiseAbs().maxCoeff();
  if (!why.empty()) {
    pm.result = Result(MotionStatus::kStopped, StopCause::kSafetyLimit, "refused before sending: " + why);
  } else if (start_error > 0.01) {
    pm.result = Result(MotionStatus::kFault, StopCause::kStartMismatch,
                       "trajectory starts " + Num(start_error, 4) + " rad from the arm");
  } else {
    pm.result = Result(MotionStatus::kOk, StopCause::kNone, "dry run: planned and checked, not sent",
                       trajectory.duration());
    q_ = trajectory.end();
    clock_ += trajectory.duration();
  }
  motions_.push_back(pm);
  return pm.result;
}

MotionResult DryRunArm::Hold(double seconds) {
  PlannedMotion pm;
  pm.hold_s = seconds;
  pm.result = Result(MotionStatus::kOk, StopCause::kNone, "dry run: hold", seconds);
  clock_ += seconds;
  motions_.push_back(pm);
  return pm.result;
}

// ---------------------------------------------------------------------------------------------
// Grippers

RealGripper::RealGripper(const RealGripperConfig& c, bool operator_messages) : operator_messages_(operator_messages) {
  Rg2Options o;
  o.host = c.host;
  o.port = static_cast<uint16_t>(c.port);
  o.unit = c.unit;
  o.response_timeout_s = c.timeout;
  client_ = std::make_unique<Rg2Client>(o);
  last_ = client_->ReadStatus();
}

bool RealGripper::Read() const {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    last_ = client_->ReadStatus();
    return true;
  } catch (const Rg2Error& e) {
    if (error_.empty()) error_ = e.what();
    return false;
  }
}

std::string RealGripper::error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return error_;
}

MotionResult RealGripper::Move(double width_m, double force_n, double timeout_s) {
  MotionResult r;
  const auto t0 = Clock::now();
  try {
    double offset = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      offset = last_.fingertip_offset_m;
    }
    // The pipeline's width is between the fingertips: the RG2's width plus both offsets.
    const Rg2MoveResult m = client_->Move(width_m + 2 * offset, force_n, timeout_s);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      last_ = m.final_status;
    }
    r.message = m.message;
    switch (m.status) {
      case Rg2MoveStatus::kReached:
      case Rg2MoveStatus::kGripped: break;
      case Rg2MoveStatus::kTimeout: r.status = MotionStatus::kTimeout; break;
      case Rg2MoveStatus::kStoppedShort:
        r.status = MotionStatus::kStopped;
        r.cause = StopCause::kControllerFault;
        break;
      case Rg2MoveStatus::kSafetyError:
        r.status = MotionStatus::kFault;
        r.cause = StopCause::kControllerFault;
        break;
    }
  } catch (const Rg2Error& e) {
    r = Result(MotionStatus::kFault, StopCause::kControllerFault, e.what());
    std::lock_guard<std::mutex> lock(mutex_);
    if (error_.empty()) error_ = e.what();
  }
  r.duration = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!r.ok() && operator_messages_)
    std::fprintf(stderr, "real gripper: %s%s\n", r.message.c_str(),
                 r.message.find("safety error") != std::string::npos
                     ? ". Clear the cause, then power-cycle the tool (the Compute Box); pickbench never does."
                     : "");
  return r;
}

double RealGripper::Width() const {
  Read();
  std::lock_guard<std::mutex> lock(mutex_);
  return last_.width_with_offset_m;
}

bool RealGripper::Busy() const {
  Read();
  std::lock_guard<std::mutex> lock(mutex_);
  return last_.busy();
}

bool RealGripper::GripDetected() const {
  Read();
  std::lock_guard<std::mutex> lock(mutex_);
  return last_.grip_detected();
}

void RealGripper::Stop() {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    client_->SendStop();
  } catch (const Rg2Error& e) {
    if (error_.empty()) error_ = e.what();
  }
}

DryRunGripper::DryRunGripper(const RealGripperConfig& c) {
  Rg2Options o;
  o.host = c.host;
  o.port = static_cast<uint16_t>(c.port);
  o.unit = c.unit;
  o.response_timeout_s = c.timeout;
  Rg2Client client(o);  // reads the status once: the Compute Box answers
  width_ = client.ReadStatus().width_with_offset_m;
}

MotionResult DryRunGripper::Move(double width_m, double /*force_n*/, double /*timeout_s*/) {
  MotionResult r;
  if (width_m < width_ - 0.005) {
    gripped_ = true;  // a close: the dry run cannot know what it would grip
    r.message = "dry run: the gripper would close here";
  } else {
    width_ = width_m;
    gripped_ = false;
    r.message = "dry run: the gripper would open to " + Num(width_m * 1000, 1) + " mm";
  }
  return r;
}

// ---------------------------------------------------------------------------------------------
// Camera

namespace {

// One Kinect per process: libfreenect's device (and a fakenect recording's read position) is
// process-wide, so it is opened once and kept.
std::mutex g_kinect_mutex;
std::shared_ptr<KinectCamera> g_kinect;

std::shared_ptr<KinectCamera> SharedKinect(const RealCameraConfig& c, const std::filesystem::path& folder) {
  std::lock_guard<std::mutex> lock(g_kinect_mutex);
  if (!g_kinect) {
    if (FakenectLibraryLoaded() && !folder.empty()) ::setenv("FAKENECT_PATH", folder.c_str(), 1);
    KinectOptions o;
    o.device_index = c.device_index;
    g_kinect = std::make_shared<KinectCamera>(o);
  }
  return g_kinect;
}

// Whether this process has its Kinect (stream) open already.
bool KinectOpen() {
  std::lock_guard<std::mutex> lock(g_kinect_mutex);
  return g_kinect != nullptr;
}

}  // namespace

RealCamera::RealCamera(const RealCameraConfig& config, const std::filesystem::path& folder,
                       std::function<Eigen::Isometry3d()> flange_pose, const Eigen::Isometry3d& X_FC)
    : config_(config) {
  auto pose = [flange_pose, X_FC] { return flange_pose() * X_FC; };
  if (config.source == "frames") {
    camera_ = std::make_shared<FrameStreamCamera>(folder, pose, 0.0, "frames");
  } else {
    std::shared_ptr<KinectCamera> k = SharedKinect(config, folder);
    // The shared device has no pose of its own: wrap it with this cell's.
    struct Posed : Camera {
      std::shared_ptr<KinectCamera> kinect;
      CameraPoseFn pose;
      RgbdFrame Capture(double timeout_s) override {
        RgbdFrame f = kinect->Capture(timeout_s);
        f.X_BC = pose();
        return f;
      }
    };
    auto p = std::make_shared<Posed>();
    p->kinect = k;
    p->pose = pose;
    camera_ = p;
  }
}

RgbdFrame RealCamera::Capture(double timeout_s) {
  if (config_.settle > 0) std::this_thread::sleep_for(std::chrono::duration<double>(config_.settle));
  try {
    return camera_->Capture(std::min(timeout_s, config_.timeout));
  } catch (const TimeoutError&) {
    throw;
  } catch (const DeviceError&) {
    throw;
  } catch (const std::exception& e) {
    const std::string what = e.what();
    if (what.find("within") != std::string::npos) throw TimeoutError(what);
    throw DeviceError(what);
  }
}

// ---------------------------------------------------------------------------------------------
// The backend

namespace {

struct Devices {
  std::unique_ptr<RealArm> arm;
  std::unique_ptr<DryRunArm> dry_arm;
  std::unique_ptr<RealGripper> gripper;
  std::unique_ptr<DryRunGripper> dry_gripper;
  std::unique_ptr<RealCamera> camera;
  Arm& ArmRef() { return arm ? static_cast<Arm&>(*arm) : static_cast<Arm&>(*dry_arm); }
  Gripper& GripperRef() { return gripper ? static_cast<Gripper&>(*gripper) : static_cast<Gripper&>(*dry_gripper); }
  const std::vector<PlannedMotion>& Motions() const { return arm ? arm->motions() : dry_arm->motions(); }
};

// Writes the dry run's planned motions: one CSV per motion (t, q1..q6, flange x y z), a JSON
// summary, and the captured frame with every motion's tool path drawn on it.
void WriteDryRun(const std::filesystem::path& dir, const std::vector<PlannedMotion>& motions, std::size_t first,
                 const PickCycleResult& cycle, const PickCell& cell) {
  CreateDirectories(dir);
  nlohmann::json summary = nlohmann::json::array();
  const double tcp = cell.gripper.TcpDepth(cycle.chosen ? cycle.chosen->width : cell.gripper.max_opening);
  std::vector<std::vector<Eigen::Vector3d>> paths;
  for (std::size_t k = first; k < motions.size(); ++k) {
    const PlannedMotion& m = motions[k];
    const std::size_t i = k - first;
    nlohmann::json j = {{"index", i}, {"status", ToString(m.result.status)}, {"message", m.result.message}};
    if (m.hold_s >= 0) {
      j["hold_s"] = m.hold_s;
      summary.push_back(j);
      continue;
    }
    j["duration_s"] = m.trajectory.duration();
    j["file"] = "motion_" + std::to_string(i) + ".csv";
    std::ostringstream csv;
    csv << "t,q1,q2,q3,q4,q5,q6,flange_x,flange_y,flange_z,tool_x,tool_y,tool_z\n";
    std::vector<Eigen::Vector3d> path;
    const double dt = 0.02;
    const auto samples = m.trajectory.Sample(dt);
    for (std::size_t s = 0; s < samples.size(); ++s) {
      const Eigen::Isometry3d X_BF = Ur10Fk(samples[s], cell.robot.dh);
      const Eigen::Vector3d p_tool = X_BF * Eigen::Vector3d(0, 0, tcp);
      csv << std::min(s * dt, m.trajectory.duration());
      for (int q = 0; q < 6; ++q) csv << "," << samples[s][q];
      const Eigen::Vector3d p = X_BF.translation();
      csv << "," << p.x() << "," << p.y() << "," << p.z() << "," << p_tool.x() << "," << p_tool.y() << ","
          << p_tool.z() << "\n";
      path.push_back(p_tool);
    }
    paths.push_back(path);
    WriteFile(dir / ("motion_" + std::to_string(i) + ".csv"), csv.str());
    summary.push_back(j);
  }
  WriteFile(dir / "motions.json", summary.dump(2) + "\n");
  if (cycle.frame.rgb.empty()) return;
  cv::Mat img = cycle.chosen ? DrawHandle(cycle.frame, *cycle.chosen, cell.gripper, "dry run")
                             : cycle.frame.rgb.clone();
  const Eigen::Isometry3d X_CB = cycle.frame.X_BC.inverse();
  const cv::Scalar colours[] = {{255, 200, 0}, {0, 200, 255}, {255, 0, 255}, {0, 255, 0}, {255, 80, 80}, {255, 255, 255}};
  for (std::size_t i = 0; i < paths.size(); ++i) {
    std::optional<cv::Point> prev;
    for (const auto& p_B : paths[i]) {
      const Eigen::Vector3d p = X_CB * p_B;
      if (p.z() <= 0.05) {
        prev.reset();
        continue;
      }
      const Eigen::Vector2d px = cycle.frame.intrinsics.Project(p);
      const cv::Point pt(static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y())));
      if (prev) cv::line(img, *prev, pt, colours[i % 6], 2, cv::LINE_AA);
      prev = pt;
    }
  }
  WriteRgbPng(dir / "motions.png", img);
}

class RealPickSession : public PickSession {
 public:
  RealPickSession(Devices& d, const PickCell& cell, const Scenario& sc, const RealBackendOptions& opt,
                  TwinControlClient* twin, std::string target, std::uint64_t seed)
      : d_(d), cell_(cell), sc_(sc), opt_(opt), twin_(twin), target_(std::move(target)), seed_(seed),
        first_motion_(d.Motions().size()) {}
  Arm& arm() override { return d_.ArmRef(); }
  Gripper& gripper() override { return d_.GripperRef(); }
  Camera& camera() override { return *d_.camera; }
  const Truth* truth() const override { return nullptr; }

  void Score(const PickCycleResult& cycle, const ScoreConfig& /*config*/, TrialResult& out) override {
    if (!opt_.execute) return ScoreDryRun(cycle, out);
    // The twin's physics first, as the simulator scores right after the hold (the place
    // check below takes another second or two).
    std::optional<nlohmann::json> twin_verdict;
    std::string twin_error;
    if (twin_) {
      try {
        twin_verdict = twin_->Request({{"cmd", "verdict"},
                                       {"failure", cycle.failure},
                                       {"grip_after_close", cycle.grip_after_close},
                                       {"stop_cause", ToString(cycle.stop_cause)}});
      } catch (const std::exception& e) {
        twin_error = e.what();
      }
    }
    // What the cell alone can tell: the grip, then the target's place.
    const GripVerdict grip = ScoreByGrip(cycle, {sc_.cell.real.gripper.min_grip_width});
    std::string outcome = grip.outcome;
    std::vector<std::string> checks = grip.checks;
    std::string message = grip.message;
    const std::string gripper_error = d_.gripper->error();
    if (cycle.failure.empty() && !gripper_error.empty()) {
      outcome = "fault";
      message = "the gripper did not answer: " + gripper_error;
      checks = {"gripper: status read failed"};
    }
    std::string place = "not checked";
    if (outcome == "success" && cycle.chosen) {
      try {
        const RgbdFrame after = d_.camera->Capture(sc_.cell.pick.capture_timeout);
        const PlaceCheck pc = CheckPlaceEmpty(after, cycle.chosen->position());
        place = pc.verdict;
        if (pc.verdict == "empty") {
          checks.push_back("camera: the target's place is empty after the retreat");
        } else if (pc.verdict == "occupied") {
          outcome = "wrong_object";
          checks.push_back("camera: the target's place is still occupied after the retreat");
          message = "gripped something, but the target is still in its place: " + pc.message;
        } else {
          message = "place check inconclusive: " + pc.message;
        }
      } catch (const std::exception& e) {
        place = "inconclusive";
        message = std::string("place check: no frame after the retreat: ") + e.what();
      }
    }
    auto append = [&](const std::string& m) {
      if (!m.empty()) out.message += (out.message.empty() ? "" : "; ") + m;
    };
    out.scored_by = checks;
    if (!twin_) {
      out.outcome = outcome;
      append(message);
      return;
    }
    // The twin scores the physics; the cell's own verdicts go beside it.
    out.verdicts = {{"grip", outcome}, {"place_empty", place}};
    if (!twin_verdict) {
      out.outcome = "fault";
      append("no verdict from the twin: " + twin_error);
      out.scored_by = {"twin: no verdict"};
      return;
    }
    const nlohmann::json& v = *twin_verdict;
    // A measure the twin could not take is null in JSON (a NaN there): absent, as a check the
    // scorer did not make (0, or no entry), never an exception.
    auto field = [&](const char* key) { return v.contains(key) && v[key].is_number() ? v[key].get<double>() : 0.0; };
    out.outcome = v.value("outcome", std::string("fault"));
    out.lift_height = field("lift_height");
    out.final_rise = field("final_rise");
    out.held_at_end = v.contains("held_at_end") && v["held_at_end"].is_boolean() && v["held_at_end"].get<bool>();
    out.target_out_of_bin =
        v.contains("target_out_of_bin") && v["target_out_of_bin"].is_boolean() && v["target_out_of_bin"].get<bool>();
    out.displacement.clear();
    if (v.contains("displacement") && v["displacement"].is_object())
      for (const auto& [name, d] : v["displacement"].items())
        if (d.is_number()) out.displacement.emplace_back(name, d.get<double>());
    out.scored_by = v.value("scored_by", std::vector<std::string>{});
    append(v.value("message", std::string()));
    out.verdicts.insert(out.verdicts.begin(), {"twin_physics", out.outcome});
    if (outcome != out.outcome) append("the cell alone: " + outcome + (message.empty() ? "" : " (" + message + ")"));
  }

 private:
  void ScoreDryRun(const PickCycleResult& cycle, TrialResult& out) {
    out.outcome = cycle.failure.empty() ? "dry_run" : cycle.failure;
    const std::size_t n = d_.Motions().size() - first_motion_;
    std::ostringstream os;
    os << "dry run (no --execute): " << n << " motion(s) planned and checked against the cell, nothing moved";
    const std::string not_ready = d_.dry_arm->NotReady();
    if (!not_ready.empty()) os << "; the robot could not move now: " << not_ready;
    if (!opt_.out.empty()) {
      const std::filesystem::path dir =
          opt_.out / "dry_run" / SafeName(sc_.name) / ("seed_" + std::to_string(seed_));
      try {
        WriteDryRun(dir, d_.Motions(), first_motion_, cycle, cell_);
        os << "; planned motions in " << dir.string();
      } catch (const std::exception& e) {
        os << "; the planned motions could not be written: " << e.what();
      }
    }
    out.message = out.message.empty() ? os.str() : out.message + "; " + os.str();
    out.scored_by = {"dry run: planned and checked only, nothing moved, not scored"};
  }
  static std::string SafeName(const std::string& s) {
    std::string o;
    for (char c : s) o += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.') ? c : '_';
    return o.empty() || o == "." || o == ".." ? "_" + o : o;
  }

  Devices& d_;
  const PickCell& cell_;
  const Scenario& sc_;
  const RealBackendOptions& opt_;
  TwinControlClient* twin_;
  std::string target_;
  std::uint64_t seed_;
  std::size_t first_motion_;
};

class RealSceneSession : public SceneSession {
 public:
  RealSceneSession(Devices& d, const PickCell& cell, const Scenario& sc, const RealBackendOptions& opt,
                   TwinControlClient* twin, std::uint64_t seed)
      : d_(d), cell_(cell), sc_(sc), opt_(opt), twin_(twin) {
    for (const auto& o : sc.objects) objects_.push_back(o.name);
    if (twin_) {
      const double w0 = WallSeconds();
      try {
        const nlohmann::json r = twin_->Request({{"cmd", "scene"}, {"seed", seed}});
        target_ = r.at("target").get<std::string>();
        objects_ = r.value("objects", objects_);
      } catch (const TwinControlError& e) {
        if (e.error() == "unsettled") throw SceneNotSettledError(e.what());
        if (e.error() == "sim_unstable") throw SimUnstableError(e.what());
        if (e.error() == "target_hidden") throw TargetHiddenError(e.what());
        if (e.error() == "input") throw InputError(e.what());
        throw DeviceError(e.what());
      }
      prepare_wall_s_ = WallSeconds() - w0;
    } else if (sc.target.random()) {
      // The same draw as the simulator's, among the scenario's objects: the bin as it is.
      std::mt19937_64 trng = DeriveRng(seed, RngStream::kTarget);
      target_ = objects_[std::uniform_int_distribution<int>(0, static_cast<int>(objects_.size()) - 1)(trng)];
    } else {
      target_ = sc.target.name;
    }
  }
  std::string FirstTarget() const override { return target_; }
  std::vector<std::string> ObjectsInBin() const override { return objects_; }
  double prepare_wall_s() const override { return prepare_wall_s_; }
  std::unique_ptr<PickSession> BeginPick(const std::string& target, std::uint64_t seed) override {
    if (twin_) {
      try {
        twin_->Request({{"cmd", "pick"}, {"target", target}, {"seed", seed}});
      } catch (const TwinControlError& e) {
        if (e.error() == "input") throw InputError(e.what());
        throw DeviceError(e.what());
      }
    }
    return std::make_unique<RealPickSession>(d_, cell_, sc_, opt_, twin_, target, seed);
  }
  std::string EndPick(const TrialResult&) override {
    return "the real backend does not clear bins (no place motion)";
  }

 private:
  Devices& d_;
  const PickCell& cell_;
  const Scenario& sc_;
  const RealBackendOptions& opt_;
  TwinControlClient* twin_;
  std::string target_;
  std::vector<std::string> objects_;
  double prepare_wall_s_ = 0;
};

class RealBackendInstance : public BackendInstance {
 public:
  RealBackendInstance(const Scenario& sc, const RealBackendOptions& opt) : sc_(sc), opt_(opt) {
    CheckRealCell(sc_);
    cell_ = MakePickCell(sc_.cell);
    const RealConfig& rc = sc_.cell.real;
    if (rc.twin) twin_ = std::make_unique<TwinControlClient>(rc.twin->host, static_cast<uint16_t>(rc.twin->port));
    std::filesystem::path folder = rc.camera.folder;
    // A twin makes a fresh camera stream for this client (unless this process already reads
    // its Kinect stream: one per process).
    if (twin_ && (rc.camera.source == "frames" || !KinectOpen())) {
      try {
        const nlohmann::json r = twin_->Request({{"cmd", "camera"}, {"source", rc.camera.source}});
        folder = r.at("folder").get<std::string>();
      } catch (const TwinControlError& e) {
        if (e.error() == "input") throw InputError(e.what());
        throw;
      }
    }
    if (opt_.execute) {
      d_.arm = std::make_unique<RealArm>(cell_, rc.controller, opt_.motion, opt_.operator_messages);
      d_.gripper = std::make_unique<RealGripper>(rc.gripper, opt_.operator_messages);
      RealArm* arm = d_.arm.get();
      d_.camera = std::make_unique<RealCamera>(rc.camera, folder, [arm] { return arm->FlangePose(); }, cell_.X_FC);
    } else {
      d_.dry_arm = std::make_unique<DryRunArm>(cell_, rc.controller);
      d_.dry_gripper = std::make_unique<DryRunGripper>(rc.gripper);
      DryRunArm* arm = d_.dry_arm.get();
      d_.camera = std::make_unique<RealCamera>(rc.camera, folder, [arm] { return arm->MeasuredFlangePose(); },
                                               cell_.X_FC);
    }
  }
  const PickCell& cell() const override { return cell_; }
  std::unique_ptr<SceneSession> StartScene(std::uint64_t seed) override {
    return std::make_unique<RealSceneSession>(d_, cell_, sc_, opt_, twin_.get(), seed);
  }

 private:
  Scenario sc_;
  RealBackendOptions opt_;
  PickCell cell_;
  std::unique_ptr<TwinControlClient> twin_;
  Devices d_;
};

class RealBackend : public Backend {
 public:
  explicit RealBackend(RealBackendOptions o) : opt_(std::move(o)) {}
  std::string name() const override { return "real"; }
  bool has_truth() const override { return false; }
  int max_parallel() const override { return 1; }
  nlohmann::json Versions() const override {
    return {{"real_mode", opt_.execute ? "execute" : "dry_run"}};
  }
  std::unique_ptr<BackendInstance> Open(const Scenario& scenario) const override {
    return std::make_unique<RealBackendInstance>(scenario, opt_);
  }

 private:
  RealBackendOptions opt_;
};

}  // namespace

std::shared_ptr<const Backend> MakeRealBackend(RealBackendOptions options) {
  return std::make_shared<RealBackend>(std::move(options));
}

}  // namespace pb
