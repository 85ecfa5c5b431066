#include "drivers/ur/ur_motion.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <random>
#include <sstream>

#include "drivers/net/tcp.h"
#include "drivers/ur/ur_types.h"
#include "pipeline/core/check.h"

namespace pb {

namespace {

MotionResult Result(MotionStatus status, StopCause cause, std::string message, double duration) {
  MotionResult r;
  r.status = status;
  r.cause = cause;
  r.message = std::move(message);
  r.duration = duration;
  return r;
}

// Why the controller will not (or no longer) move: its safety mode, else its robot or program state.
StopCause CauseOf(const UrRobotState& s) {
  if (IsEmergencyStop(s.safety_mode)) return StopCause::kEmergencyStop;
  if (s.safety_mode == static_cast<int32_t>(UrSafetyMode::kProtectiveStop)) return StopCause::kProtectiveStop;
  if (s.safety_mode != static_cast<int32_t>(UrSafetyMode::kNormal)) return StopCause::kSafetyLimit;
  return StopCause::kControllerFault;
}


using Clock = std::chrono::steady_clock;

std::string Ms(double s) {
  std::ostringstream os;
  os.precision(3);
  os << s * 1e3 << " ms";
  return os.str();
}

}  // namespace

// Set-points at most this many periods of trajectory time beyond the one last consumed.
constexpr double kCatchUp = 1.4;

struct UrMotionDriver::Motion {
  JointTrajectory trajectory;  // empty for a hold
  double hold_seconds = 0.0;
  double timeout_s = 0.0;
  std::vector<UrFollowSample>* samples = nullptr;
  bool started = false;
  double t_traj = 0.0;   // trajectory time of the set-point sent
  double t_sched = 0.0;  // trajectory time by the controller's clock (t_traj catches up to it)
  double t0 = 0.0;
  double prev = 0.0;
  // The servo set-points sent and not yet known consumed: (sequence, trajectory time).
  std::deque<std::pair<int32_t, double>> sent;
  bool done = false;
  MotionResult result;
};

UrMotionDriver::UrMotionDriver(UrMotionOptions options) : options_(std::move(options)) {
  PB_CHECK(options_.start_tolerance_rad > 0.0 && options_.goal_tolerance_rad > 0.0 &&
               options_.settle_speed_rad_s > 0.0 && options_.program_start_timeout_s > 0.0,
           "UrMotionOptions: tolerances and timeouts must be > 0 (start "
               << options_.start_tolerance_rad << ", goal " << options_.goal_tolerance_rad
               << ", settle " << options_.settle_speed_rad_s << ", start timeout "
               << options_.program_start_timeout_s << ")");
  auto& r = options_.rtde;
  r.input_int_count = std::max(r.input_int_count, 2);
  r.input_double_count = std::max(r.input_double_count, 6);
  r.output_int_count = std::max(r.output_int_count, 3);
  options_.program.register_base = r.register_base;
  if (options_.program.token == 0) {
    std::random_device rd;
    options_.program.token = static_cast<int32_t>(1 + rd() % 2000000000u);
  }
  rtde_ = std::make_unique<RtdeClient>(r);
  const double period = rtde_->controller_version().major < 5 ? 0.008 : 0.002;
  if (std::abs(r.frequency_hz * period - 1.0) > 1e-9) {
    throw RtdeError(rtde_->endpoint() + ": the streamed set-point scheme needs RTDE at the "
                    "controller rate (" + std::to_string(1.0 / period) + " Hz for controller " +
                    rtde::ToString(rtde_->controller_version()) + "), not " +
                    std::to_string(r.frequency_hz) + " Hz");
  }
  options_.program.period_s = period;
  MakeControlProgram(options_.program);  // validates the options now rather than later
  secondary_ = std::make_unique<SecondaryClient>(r.host, options_.secondary_port,
                                                 r.connect_timeout_s);
  rtde_->Start();
  loop_ = std::thread([this] { ControlLoop(); });
}

UrMotionDriver::~UrMotionDriver() {
  exiting_.store(true);
  if (loop_.joinable()) loop_.join();
  // Tell the program to exit (it stops the arm with stopj); a few packages in case one is
  // lost. If the link is gone the watchdog stops it instead.
  if (!rtde_->failed()) {
    for (int i = 0; i < 3; ++i) {
      try {
        SendCommand(UrControlCommand::kExit, hold_q_);
      } catch (...) {
        break;
      }
    }
  }
}

void UrMotionDriver::SendCommand(UrControlCommand cmd, const Ur10Joints& q) {
  ++sequence_;
  const int32_t ints[2] = {static_cast<int32_t>(cmd), sequence_};
  double doubles[6];
  for (int i = 0; i < 6; ++i) doubles[i] = q[i];
  std::vector<int32_t> iv(ints, ints + 2);
  iv.resize(static_cast<std::size_t>(options_.rtde.input_int_count), 0);
  std::vector<double> dv(doubles, doubles + 6);
  dv.resize(static_cast<std::size_t>(options_.rtde.input_double_count), 0.0);
  rtde_->SendRegisters(iv, dv);
}

std::string UrMotionDriver::ControllerContext(const UrRobotState& s) {
  std::string ctx = "robot_mode " + DescribeRobotMode(s.robot_mode) + ", safety_mode " +
                    DescribeSafetyMode(s.safety_mode) + ", runtime_state " +
                    DescribeRuntimeState(s.runtime_state);
  const auto texts = rtde_->TakeTextMessages();
  if (!texts.empty()) ctx += "; controller said: '" + texts.back().message + "'";
  return ctx;
}

std::string UrMotionDriver::NotReadyReason(const UrRobotState& s) const {
  if (s.safety_mode != static_cast<int32_t>(UrSafetyMode::kNormal)) {
    return "safety_mode is " + DescribeSafetyMode(s.safety_mode) + ", not 1 (NORMAL)";
  }
  if (s.robot_mode != static_cast<int32_t>(UrRobotMode::kRunning)) {
    return "robot_mode is " + DescribeRobotMode(s.robot_mode) + ", not 7 (RUNNING)";
  }
  const int32_t tok = s.output_int.empty() ? 0 : s.output_int[0];
  if (s.runtime_state != static_cast<uint32_t>(UrRuntimeState::kPlaying) ||
      tok != options_.program.token) {
    return "control program not running (runtime_state " + DescribeRuntimeState(s.runtime_state) +
           ", output_int_register_" + std::to_string(options_.rtde.register_base) + " = " +
           std::to_string(tok) + ", expected token " + std::to_string(options_.program.token) + ")";
  }
  if (s.output_int.size() > 2 && s.output_int[2] == static_cast<int32_t>(UrControlState::kStaleStopped)) {
    return "the control program stopped the arm: no new set-point for more than " +
           std::to_string(options_.program.stale_steps) + " controller steps";
  }
  return {};
}

bool UrMotionDriver::ProgramRunning() const {
  const auto s = rtde_->Latest();
  if (!s || rtde_->IsStale()) return false;
  return !s->output_int.empty() && s->output_int[0] == options_.program.token &&
         s->runtime_state == static_cast<uint32_t>(UrRuntimeState::kPlaying);
}

UrRobotState UrMotionDriver::State() const {
  if (rtde_->failed()) throw RtdeError(rtde_->failure());
  auto s = rtde_->Latest();
  if (!s) throw RtdeError(rtde_->endpoint() + ": no RTDE state received yet");
  return *s;
}

void UrMotionDriver::StartProgram() {
  // Fresh data first: the control loop must be streaming before the watchdog is armed.
  const auto first = rtde_->WaitNext(0, options_.program_start_timeout_s);
  if (!first) {
    throw RtdeError(rtde_->endpoint() + ": no RTDE data within " +
                    std::to_string(options_.program_start_timeout_s) + " s");
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!link_failure_.empty()) throw RtdeError(link_failure_);
  }
  secondary_->SendProgram(MakeControlProgram(options_.program));
  const auto deadline = Clock::now() + Seconds(options_.program_start_timeout_s);
  uint64_t seen = first->sequence;
  UrRobotState last = *first;
  while (Clock::now() < deadline) {
    const auto s = rtde_->WaitNext(seen, rtde_->stale_after_s());
    if (!s) continue;
    seen = s->sequence;
    last = *s;
    if (!s->output_int.empty() && s->output_int[0] == options_.program.token &&
        s->runtime_state == static_cast<uint32_t>(UrRuntimeState::kPlaying)) {
      return;
    }
  }
  throw RtdeError(rtde_->endpoint() + ": control program '" + options_.program.name +
                  "' did not report token " + std::to_string(options_.program.token) +
                  " within " + std::to_string(options_.program_start_timeout_s) + " s (" +
                  ControllerContext(last) + ")");
}

void UrMotionDriver::ControlLoop() {
  uint64_t seen = 0;
  while (!exiting_.load()) {
    std::optional<UrRobotState> s;
    std::string fault;
    try {
      s = rtde_->WaitNext(seen, rtde_->stale_after_s());
      if (!s && !exiting_.load()) {
        std::ostringstream os;
        os << "RTDE data stale: no package for more than " << Ms(rtde_->stale_after_s()) << " (late by more than "
           << options_.rtde.stale_periods << " periods) from " << rtde_->endpoint();
        fault = os.str();
      }
    } catch (const RtdeError& e) {
      fault = std::string("RTDE connection lost: ") + e.what();
    }
    std::unique_lock<std::mutex> lock(mutex_);
    if (!fault.empty()) {
      link_failure_ = fault;
      if (motion_ && !motion_->done) {
        motion_->done = true;
        motion_->result = Result(MotionStatus::kFault,
                                 fault.rfind("RTDE data stale", 0) == 0 ? StopCause::kStaleData : StopCause::kConnectionLost,
                                 fault, 0.0);
        cv_.notify_all();
      }
      if (rtde_->failed()) return;  // the stream cannot come back
      continue;
    }
    if (!s) continue;
    seen = s->sequence;
    link_failure_.clear();
    if (!have_hold_q_) {
      hold_q_ = s->actual_q;
      have_hold_q_ = true;
    }
    UrControlCommand cmd = UrControlCommand::kHold;
    Ur10Joints q = hold_q_;
    Motion* m = motion_.get();
    if (m && !m->done) {
      auto finish = [&](MotionStatus status, const std::string& msg, StopCause cause = StopCause::kNone) {
        m->done = true;
        m->result = Result(status, cause, msg, m->started ? s->timestamp - m->t0 : 0.0);
        hold_q_ = s->actual_q;
        q = hold_q_;
        cmd = UrControlCommand::kHold;
        cv_.notify_all();
      };
      const std::string not_ready = NotReadyReason(*s);
      if (stop_requested_.load()) {
        finish(MotionStatus::kStopped, "stopped by request (Stop())", StopCause::kStopRequested);
      } else if (!not_ready.empty()) {
        const bool stop_like =
            s->safety_mode == static_cast<int32_t>(UrSafetyMode::kProtectiveStop) ||
            s->safety_mode == static_cast<int32_t>(UrSafetyMode::kSafeguardStop) ||
            s->safety_mode == static_cast<int32_t>(UrSafetyMode::kReduced);
        finish(stop_like ? MotionStatus::kStopped : MotionStatus::kFault,
               not_ready + " (" + ControllerContext(*s) + ")", CauseOf(*s));
      } else {
        if (!m->started) {
          m->started = true;
          m->t0 = m->prev = s->timestamp;
          if (!m->trajectory.empty()) {
            const Ur10Joints d = (m->trajectory.start() - s->actual_q).cwiseAbs();
            int j = 0;
            if (d.maxCoeff(&j) > options_.start_tolerance_rad) {
              std::ostringstream os;
              os << "trajectory starts " << d[j] << " rad from the measured configuration at joint "
                 << j + 1 << " (tolerance " << options_.start_tolerance_rad << " rad); not moving";
              finish(MotionStatus::kFault, os.str(), StopCause::kStartMismatch);
            }
          }
        } else {
          double dt = s->timestamp - m->prev;
          if (!(dt > 0.0 && dt < 0.5)) dt = rtde_->period_s();
          // At most one controller period per package: after a package this PC missed, the
          // controller ran a step on the old set-point, so the trajectory goes on from there
          // instead of jumping ahead (a two-period jump at full joint speed is a servo target
          // the controller refuses with a protective stop).
          dt = std::min(dt, rtde_->period_s());
          m->prev = s->timestamp;
          m->t_sched += dt * s->SpeedFraction();
          m->t_traj = m->t_sched;
          // At most 1.4 periods of trajectory time beyond the set-point the program last took
          // (it reports the sequence it consumed): after this PC answered late, two set-points
          // written between two of the program's reads would otherwise make the controller
          // jump two periods at once (at full joint speed a servo target it refuses with a
          // protective stop); with the margin the set-points catch up with the schedule within
          // a few steps. (With the slider below 1 a servoj takes 1/slider steps and the
          // trajectory advances one period between two reads, inside the cap.)
          if (s->output_int.size() > 1) {
            const int32_t consumed = s->output_int[1];
            while (!m->sent.empty() && m->sent.front().first != consumed &&
                   std::find_if(m->sent.begin(), m->sent.end(),
                                [&](const auto& e) { return e.first == consumed; }) != m->sent.end()) {
              m->sent.pop_front();
            }
            if (!m->sent.empty() && m->sent.front().first == consumed) {
              m->t_traj = std::min(m->t_sched, m->sent.front().second + kCatchUp * rtde_->period_s());
            }
          }
        }
        if (!m->done) {
          const double elapsed = s->timestamp - m->t0;
          if (m->trajectory.empty()) {
            if (elapsed >= m->hold_seconds) finish(MotionStatus::kOk, "held");
          } else {
            const double T = m->trajectory.duration();
            const Ur10Joints qs = m->trajectory.Position(std::min(m->t_traj, T));
            if (m->samples) m->samples->push_back({s->timestamp, m->t_traj, qs, s->actual_q});
            const double err = (m->trajectory.end() - s->actual_q).cwiseAbs().maxCoeff();
            const double speed = s->actual_qd.cwiseAbs().maxCoeff();
            if (m->t_traj >= T && err <= options_.goal_tolerance_rad &&
                speed <= options_.settle_speed_rad_s) {
              finish(MotionStatus::kOk, "reached the goal");
              hold_q_ = m->trajectory.end();
              q = hold_q_;
            } else if (elapsed > m->timeout_s) {
              std::ostringstream os;
              os << "timeout after " << elapsed << " s of controller time (trajectory "
                 << T << " s, progress " << m->t_traj << " s, error at goal " << err << " rad)";
              finish(MotionStatus::kTimeout, os.str());
            } else {
              cmd = UrControlCommand::kServo;
              q = qs;
              hold_q_ = qs;
            }
          }
        }
      }
    }
    try {
      SendCommand(cmd, q);
      if (m && !m->done && cmd == UrControlCommand::kServo) {
        m->sent.emplace_back(sequence_, m->t_traj);
        if (m->sent.size() > 256) m->sent.pop_front();
      }
    } catch (const RtdeError& e) {
      link_failure_ = std::string("RTDE connection lost: ") + e.what();
      if (m && !m->done) {
        m->done = true;
        m->result = Result(MotionStatus::kFault, StopCause::kConnectionLost, link_failure_, 0.0);
        cv_.notify_all();
      }
      return;
    }
  }
}

MotionResult UrMotionDriver::Run(std::shared_ptr<Motion> motion) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!link_failure_.empty())
      return Result(MotionStatus::kFault,
                    link_failure_.rfind("RTDE data stale", 0) == 0 ? StopCause::kStaleData : StopCause::kConnectionLost,
                    link_failure_, 0.0);
  }
  if (rtde_->failed())
    return Result(MotionStatus::kFault, StopCause::kConnectionLost, "RTDE connection lost: " + rtde_->failure(), 0.0);
  auto s = rtde_->Latest();
  // After a stale-set-point stop the program clears its state once it reads a hold, which
  // the control loop sends every step: give it a few steps.
  for (int i = 0; i < 10 && s && s->output_int.size() > 2 &&
                  s->output_int[2] == static_cast<int32_t>(UrControlState::kStaleStopped);
       ++i) {
    s = rtde_->WaitNext(s->sequence, rtde_->stale_after_s());
  }
  if (!s || rtde_->IsStale()) {
    return Result(MotionStatus::kFault, StopCause::kStaleData, "RTDE data stale or missing; not moving", 0.0);
  }
  const std::string not_ready = NotReadyReason(*s);
  if (!not_ready.empty()) {
    const bool stop_like = s->safety_mode != static_cast<int32_t>(UrSafetyMode::kNormal) &&
                           !IsEmergencyStop(s->safety_mode);
    return Result(stop_like ? MotionStatus::kStopped : MotionStatus::kFault, CauseOf(*s),
                  "not moving: " + not_ready + " (" + ControllerContext(*s) + ")", 0.0);
  }
  stop_requested_.store(false);
  std::unique_lock<std::mutex> lock(mutex_);
  motion_ = motion;
  // The loop ends every motion (done, stale, fault); the wall-clock bound is a backstop in case
  // the loop thread itself is gone.
  const double wall_limit = motion->timeout_s + 10.0;
  const bool ended = cv_.wait_for(lock, Seconds(wall_limit), [&] { return motion->done; });
  motion_.reset();
  if (!ended) {
    return Result(MotionStatus::kFault, StopCause::kControllerFault,
                  "control loop did not end the motion within " + std::to_string(wall_limit) + " s", 0.0);
  }
  return motion->result;
}

MotionResult UrMotionDriver::Follow(const JointTrajectory& trajectory, double timeout_s,
                                    std::vector<UrFollowSample>* samples) {
  PB_CHECK(!trajectory.empty(), "Follow: empty trajectory");
  PB_CHECK(timeout_s > 0.0 && std::isfinite(timeout_s), "Follow: timeout_s = " << timeout_s);
  auto m = std::make_shared<Motion>();
  m->trajectory = trajectory;
  m->timeout_s = timeout_s;
  m->samples = samples;
  return Run(m);
}

MotionResult UrMotionDriver::Hold(double seconds) {
  PB_CHECK(seconds >= 0.0 && std::isfinite(seconds), "Hold: seconds = " << seconds);
  auto m = std::make_shared<Motion>();
  m->hold_seconds = seconds;
  m->timeout_s = seconds + 1.0;
  return Run(m);
}

void UrMotionDriver::Stop() {
  stop_requested_.store(true);
}

void UrMotionDriver::SetSpeedSlider(double fraction) { rtde_->SetSpeedSlider(fraction); }

}  // namespace pb
