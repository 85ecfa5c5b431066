#include "pipeline/perception/exec_planner.h"

#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "pipeline/core/camera_info.h"
#include "pipeline/core/check.h"
#include "pipeline/core/clock.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/image_io.h"

namespace pb {

namespace {

// Hand-written process plumbing (fork/exec and pipes from POSIX; no Debian library needed).

std::string Errno(const std::string& what) { return what + ": " + std::strerror(errno); }

void CloseFd(int& fd) {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

// Writes all of `data` to a pipe with SIGPIPE blocked in this thread, so a program that exited
// gives EPIPE here instead of killing pickbench. False on EPIPE or another error.
bool WritePipe(int fd, const std::string& data) {
  sigset_t block, old;
  sigemptyset(&block);
  sigaddset(&block, SIGPIPE);
  pthread_sigmask(SIG_BLOCK, &block, &old);
  bool ok = true;
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ok = false;
      break;
    }
    done += static_cast<std::size_t>(n);
  }
  if (!ok && errno == EPIPE) {  // take the pending SIGPIPE before unblocking it
    const timespec zero{0, 0};
    sigtimedwait(&block, nullptr, &zero);
  }
  pthread_sigmask(SIG_SETMASK, &old, nullptr);
  return ok;
}

std::string ShortText(const std::string& s, std::size_t n = 200) {
  std::string t = s.size() > n ? s.substr(0, n) + "..." : s;
  for (char& c : t)
    if (static_cast<unsigned char>(c) < 0x20) c = ' ';
  return t;
}

}  // namespace

// ---- ExecProcess ----

ExecProcess::ExecProcess(const ExecPlannerConfig& config) : config_(config) {
  if (config_.command.empty()) throw PlannerError("exec planner: empty command");
  std::string tmpl = (std::filesystem::temp_directory_path() / "pickbench-exec-XXXXXX").string();
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  if (!mkdtemp(buf.data())) throw PlannerError(Errno("exec planner: cannot create a folder under " + tmpl));
  folder_ = buf.data();
  int in[2], out[2], err[2];
  if (pipe2(in, O_CLOEXEC) != 0) throw PlannerError(Errno("exec planner: pipe"));
  if (pipe2(out, O_CLOEXEC) != 0 || pipe2(err, O_CLOEXEC) != 0) {
    ::close(in[0]), ::close(in[1]);
    throw PlannerError(Errno("exec planner: pipe"));
  }
  // Everything the child needs, prepared before the fork (only async-signal-safe calls there).
  std::string sh = "/bin/sh", dash_c = "-c", cmd = config_.command;
  char* argv[] = {sh.data(), dash_c.data(), cmd.data(), nullptr};
  const pid_t parent = getpid();
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw PlannerError(Errno("exec planner: fork"));
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);   // never outlive the process that plans
    if (getppid() != parent) _exit(127);
    setpgid(0, 0);                      // its own group: a timeout kills its children too
    dup2(in[0], 0);
    dup2(out[1], 1);
    dup2(err[1], 2);
    signal(SIGPIPE, SIG_DFL);
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    execv("/bin/sh", argv);
    _exit(127);
  }
  setpgid(pid, pid);
  ::close(in[0]), ::close(out[1]), ::close(err[1]);
  pid_ = pid;
  owner_ = parent;
  in_fd_ = in[1];
  out_fd_ = out[0];
  err_fd_ = err[0];
  fcntl(out_fd_, F_SETFL, fcntl(out_fd_, F_GETFL) | O_NONBLOCK);
  fcntl(err_fd_, F_SETFL, fcntl(err_fd_, F_GETFL) | O_NONBLOCK);
}

ExecProcess::~ExecProcess() {
  if (owner_ != getpid()) {  // a forked copy: the program belongs to the process that started it
    CloseFd(in_fd_), CloseFd(out_fd_), CloseFd(err_fd_);
    return;
  }
  if (alive()) {
    CloseFd(in_fd_);  // end of input: a well-behaved program exits
    for (int i = 0; i < 100 && alive(); ++i) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) pid_ = -1;
      else std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (alive()) Kill();
  }
  CloseFd(in_fd_), CloseFd(out_fd_), CloseFd(err_fd_);
  std::error_code ec;
  std::filesystem::remove_all(folder_, ec);
}

void ExecProcess::Kill() {
  if (pid_ > 0) {
    kill(-pid_, SIGKILL);
    kill(pid_, SIGKILL);
    int status = 0;
    while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    DrainStderr();
  }
  pid_ = -1;
  CloseFd(in_fd_), CloseFd(out_fd_), CloseFd(err_fd_);
}

void ExecProcess::DrainStderr() {
  if (err_fd_ < 0) return;
  char buf[4096];
  while (true) {
    const ssize_t n = ::read(err_fd_, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    err_tail_.append(buf, static_cast<std::size_t>(n));
    if (err_tail_.size() > 2048) err_tail_.erase(0, err_tail_.size() - 2048);
  }
}

std::string ExecProcess::StderrTail() const {
  std::string t = err_tail_;
  while (!t.empty() && (t.back() == '\n' || t.back() == ' ')) t.pop_back();
  return t;
}

// After stdout ended: how the program ended (it is reaped here, waiting up to 1 s).
std::string ExecProcess::ExitDescription() {
  int status = 0;
  pid_t r = 0;
  for (int i = 0; i < 100; ++i) {
    r = waitpid(pid_, &status, WNOHANG);
    if (r != 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::string what = "closed its output";
  if (r == pid_) {
    pid_ = -1;
    // /bin/sh reports a command killed by signal S as its own exit status 128 + S.
    if (WIFEXITED(status) && WEXITSTATUS(status) > 128 && WEXITSTATUS(status) < 128 + 65)
      what = std::string("was killed by signal ") + std::to_string(WEXITSTATUS(status) - 128) + " (" +
             strsignal(WEXITSTATUS(status) - 128) + "; the shell's exit status " +
             std::to_string(WEXITSTATUS(status)) + ")";
    else if (WIFEXITED(status)) what = "exited with status " + std::to_string(WEXITSTATUS(status));
    else if (WIFSIGNALED(status))
      what = std::string("was killed by signal ") + std::to_string(WTERMSIG(status)) + " (" +
             strsignal(WTERMSIG(status)) + ")";
  }
  DrainStderr();  // it has ended: everything it wrote is in the pipe
  Kill();
  return what;
}

std::string ExecProcess::Exchange(const std::string& request_line, double timeout_s) {
  PB_CHECK(alive(), "ExecProcess::Exchange on a program that is not running");
  ++requests_;
  auto with_stderr = [this](std::string msg) {
    const std::string tail = StderrTail();
    if (!tail.empty()) msg += "; its stderr ends: " + ShortText(tail, 600);
    return msg;
  };
  if (!WritePipe(in_fd_, request_line + "\n")) {
    const std::string how = ExitDescription();
    throw PlannerError(with_stderr("the planner " + how + " before reading the request"));
  }
  const double deadline = WallSeconds() + timeout_s;
  char buf[65536];
  while (true) {
    if (const auto nl = out_buffer_.find('\n'); nl != std::string::npos) {
      std::string line = out_buffer_.substr(0, nl);
      out_buffer_.erase(0, nl + 1);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      return line;
    }
    if (out_buffer_.size() > config_.max_reply_bytes) {
      Kill();
      out_buffer_.clear();
      throw PlannerError("the planner's reply is longer than " + std::to_string(config_.max_reply_bytes) +
                         " bytes without a newline");
    }
    const double left = deadline - WallSeconds();
    if (left <= 0) {
      Kill();
      out_buffer_.clear();
      throw PlannerError(with_stderr("no reply within " + std::to_string(timeout_s).substr(0, 5) +
                                     " s (the planner was killed)"));
    }
    pollfd fds[2] = {{out_fd_, POLLIN, 0}, {err_fd_, POLLIN, 0}};
    const int r = poll(fds, 2, static_cast<int>(std::ceil(std::min(left, 1.0) * 1000)));
    if (r < 0 && errno != EINTR) {
      Kill();
      throw PlannerError(Errno("poll on the planner's output"));
    }
    if (fds[1].revents) DrainStderr();
    if (fds[0].revents) {
      const ssize_t n = ::read(out_fd_, buf, sizeof buf);
      if (n > 0) {
        out_buffer_.append(buf, static_cast<std::size_t>(n));
      } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
        DrainStderr();
        const std::string partial = out_buffer_;
        out_buffer_.clear();
        const std::string how = ExitDescription();
        throw PlannerError(with_stderr("the planner " + how + " before replying" +
                                       (partial.empty() ? "" : " (partial line: '" + ShortText(partial) + "')")));
      }
    }
  }
}

// ---- the request and the reply ----

nlohmann::json ExecRequest(int id, const std::filesystem::path& folder, const RgbdFrame& frame,
                           const std::string& target, const GripperSpec& gripper, std::uint64_t seed) {
  nlohmann::json X = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < 4; ++c) row.push_back(frame.X_BC.matrix()(r, c));
    X.push_back(row);
  }
  return {{"protocol", kExecProtocol},
          {"id", id},
          {"rgb", (folder / "rgb.png").string()},
          {"depth", (folder / "depth.png").string()},
          {"camera_info", (folder / "camera_info.yaml").string()},
          {"X_BC", X},
          {"target", target},
          {"seed", seed},
          {"gripper",
           {{"max_opening", gripper.max_opening},
            {"finger_width", gripper.finger_width},
            {"finger_depth", gripper.finger_depth},
            {"finger_thickness", gripper.finger_thickness},
            {"min_force", gripper.min_force},
            {"max_force", gripper.max_force}}}};
}

namespace {

[[noreturn]] void Malformed(const std::string& what) { throw PlannerError("malformed reply: " + what); }
[[noreturn]] void OutOfRange(const std::string& what) { throw PlannerError("reply out of range: " + what); }

void OnlyKeys(const nlohmann::json& j, const std::set<std::string>& keys, const std::string& where) {
  for (const auto& [k, v] : j.items())
    if (!keys.count(k)) {
      std::string list;
      for (const auto& n : keys) list += (list.empty() ? "" : ", ") + n;
      Malformed(where + "unknown key '" + k + "' (keys: " + list + ")");
    }
}

double Number(const nlohmann::json& j, const std::string& key, const std::string& where) {
  if (!j.contains(key)) Malformed(where + key + ": missing");
  if (!j[key].is_number()) Malformed(where + key + ": expected a number, got " + ShortText(j[key].dump(), 60));
  const double v = j[key].get<double>();
  if (!std::isfinite(v)) OutOfRange(where + key + ": not finite");
  return v;
}

Eigen::Vector3d Vec3(const nlohmann::json& j, const std::string& key, const std::string& where) {
  if (!j.contains(key)) Malformed(where + key + ": missing");
  const auto& a = j[key];
  if (!a.is_array() || a.size() != 3 || !a[0].is_number() || !a[1].is_number() || !a[2].is_number())
    Malformed(where + key + ": expected [x, y, z], got " + ShortText(a.dump(), 60));
  Eigen::Vector3d v(a[0].get<double>(), a[1].get<double>(), a[2].get<double>());
  if (!v.allFinite()) OutOfRange(where + key + ": not finite");
  return v;
}

Shape ShapeValue(const nlohmann::json& j, const std::string& key, const std::string& where) {
  if (!j.contains(key)) return Shape::kUnknown;
  if (!j[key].is_string()) Malformed(where + key + ": expected a string");
  const std::string s = j[key].get<std::string>();
  if (s == "unknown") return Shape::kUnknown;
  const Shape shape = ShapeFromString(s);
  if (shape == Shape::kUnknown) OutOfRange(where + key + ": '" + ShortText(s, 40) + "' (box, cylinder, sphere, mesh, unknown)");
  return shape;
}

}  // namespace

PlanResult ParseExecReply(const std::string& line, int id, const std::string& target, const GripperSpec& gripper,
                          const std::string& planner_name, const ExecPlannerConfig& config) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(line);
  } catch (const nlohmann::json::exception& e) {
    Malformed("not JSON (" + std::string(e.what()) + "): '" + ShortText(line) + "'");
  }
  if (!j.is_object()) Malformed("expected a JSON object, got '" + ShortText(line) + "'");
  OnlyKeys(j, {"id", "handles", "detected", "reason", "shape", "error"}, "");
  if (!j.contains("id") || !j["id"].is_number_integer()) Malformed("id: missing or not an integer");
  if (j["id"].get<long long>() != id)
    Malformed("id: " + j["id"].dump() + " answers another request (this one is " + std::to_string(id) + ")");
  if (j.contains("error")) {
    if (!j["error"].is_string()) Malformed("error: expected a string");
    throw PlannerError("the planner reported an error: " + j["error"].get<std::string>());
  }
  PlanResult out;
  if (j.contains("detected")) {
    if (!j["detected"].is_boolean()) Malformed("detected: expected true or false");
    out.target_detected = j["detected"].get<bool>();
  }
  if (j.contains("reason")) {
    if (!j["reason"].is_string()) Malformed("reason: expected a string");
    out.reason = j["reason"].get<std::string>();
  }
  out.detected_shape = ShapeValue(j, "shape", "");
  if (!j.contains("handles") || !j["handles"].is_array()) Malformed("handles: missing or not an array");
  const auto& hs = j["handles"];
  if (static_cast<int>(hs.size()) > config.max_handles)
    OutOfRange("handles: " + std::to_string(hs.size()) + " (at most " + std::to_string(config.max_handles) + ")");
  if (!out.target_detected && !hs.empty()) OutOfRange("detected is false but there are handles");
  for (std::size_t i = 0; i < hs.size(); ++i) {
    const std::string where = "handles[" + std::to_string(i) + "].";
    const auto& h = hs[i];
    if (!h.is_object()) Malformed(where.substr(0, where.size() - 1) + ": expected an object");
    OnlyKeys(h, {"position", "approach", "closing", "width", "score", "shape"}, where);
    const Eigen::Vector3d p = Vec3(h, "position", where);
    const Eigen::Vector3d a = Vec3(h, "approach", where);
    const Eigen::Vector3d c = Vec3(h, "closing", where);
    GraspHandle g;
    g.width = Number(h, "width", where);
    g.score = Number(h, "score", where);
    g.shape = ShapeValue(h, "shape", where);
    if (p.norm() > 10.0) OutOfRange(where + "position: " + std::to_string(p.norm()) + " m from the robot base (at most 10)");
    if (a.norm() < 1e-6) OutOfRange(where + "approach: zero vector");
    if (c.norm() < 1e-6) OutOfRange(where + "closing: zero vector");
    if (std::abs(a.normalized().dot(c.normalized())) > 0.99)
      OutOfRange(where + "closing: (nearly) parallel to the approach");
    if (g.width < 0 || g.width > gripper.max_opening)
      OutOfRange(where + "width: " + std::to_string(g.width) + " m (the gripper opens 0 to " +
                 std::to_string(gripper.max_opening) + ")");
    g.X_BT = ToolFrame(p, a, c);
    g.planner = planner_name;
    g.target = target;
    out.handles.push_back(g);
  }
  if (out.handles.empty() && out.reason.empty())
    out.reason = out.target_detected ? "the planner returned no handle" : "the planner did not find the target";
  return out;
}

// ---- ExecPlanner ----

namespace {

struct Registry {
  std::mutex mutex;
  std::map<std::string, std::shared_ptr<ExecProcess>> processes;
  std::map<std::string, std::shared_ptr<std::mutex>> locks;  // one plan at a time per program
};

Registry& Programs() {
  static Registry* r = new Registry;  // never destroyed: forked workers _exit, the main process ends them below
  static const bool at_exit = [] {
    std::atexit([] {
      std::lock_guard<std::mutex> lock(Programs().mutex);
      Programs().processes.clear();  // each ends its program and removes its folder
    });
    return true;
  }();
  (void)at_exit;
  return *r;
}

}  // namespace

ExecPlanner::ExecPlanner(ExecPlannerConfig config) : config_(std::move(config)) {
  if (config_.command.empty()) throw InputError("planner 'exec:': no command after 'exec:'");
  PB_CHECK(config_.timeout_s > 0 && config_.start_timeout_s > 0, "ExecPlannerConfig: timeouts must be > 0");
}

std::shared_ptr<ExecProcess> ExecPlanner::ProcessFor(const std::string& command) {
  Registry& r = Programs();
  std::lock_guard<std::mutex> lock(r.mutex);
  auto it = r.processes.find(command);
  if (it == r.processes.end() || !it->second->alive() || it->second->owner() != getpid()) return nullptr;
  return it->second;
}

PlanResult ExecPlanner::Plan(const RgbdFrame& frame, const std::string& target, const GripperSpec& gripper,
                             std::mt19937_64& rng) {
  Registry& r = Programs();
  std::shared_ptr<std::mutex> plan_lock;
  {
    std::lock_guard<std::mutex> lock(r.mutex);
    auto& l = r.locks[config_.command];
    if (!l) l = std::make_shared<std::mutex>();
    plan_lock = l;
  }
  std::lock_guard<std::mutex> plan_guard(*plan_lock);
  std::shared_ptr<ExecProcess> process = ProcessFor(config_.command);
  bool fresh = false;
  if (!process) {
    auto started = std::make_shared<ExecProcess>(config_);
    std::lock_guard<std::mutex> lock(r.mutex);
    r.processes[config_.command] = started;  // the dead or inherited one (if any) goes
    process = started;
    fresh = true;
  }
  const double w0 = WallSeconds();
  const std::filesystem::path folder = process->folder();
  WriteRgbPng(folder / "rgb.png", frame.rgb);
  WriteDepthPng16(folder / "depth.png", frame.depth);
  WriteCameraInfoYaml(folder / "camera_info.yaml", frame.intrinsics, frame.camera_name.empty() ? "camera" : frame.camera_name);
  const int id = process->requests() + 1;
  const std::string request = ExecRequest(id, folder, frame, target, gripper, rng()).dump();
  const double w1 = WallSeconds();
  const double timeout = fresh ? std::max(config_.timeout_s, config_.start_timeout_s) : config_.timeout_s;
  std::string line;
  try {
    line = process->Exchange(request, timeout);
  } catch (const PlannerError& e) {
    throw PlannerError("exec planner '" + config_.command + "' (request " + std::to_string(id) + "): " + e.what());
  }
  const double w2 = WallSeconds();
  PlanResult out;
  try {
    out = ParseExecReply(line, id, target, gripper, name(), config_);
  } catch (const PlannerError& e) {
    // A program that answers badly may be out of step with the requests: the next plan starts a fresh one.
    if (std::string(e.what()).rfind("the planner reported", 0) != 0) process->Kill();
    throw PlannerError("exec planner '" + config_.command + "' (request " + std::to_string(id) + "): " + e.what());
  }
  out.stage_seconds = {{"write_frame", w1 - w0}, {"planner", w2 - w1}, {"parse", WallSeconds() - w2}};
  return out;
}

}  // namespace pb
