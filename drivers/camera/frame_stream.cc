#include "drivers/camera/frame_stream.h"

#include <chrono>
#include <cstdio>
#include <sstream>
#include <thread>
#include <vector>

#include "pipeline/core/camera_info.h"
#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/image_io.h"

namespace pb {

namespace {

constexpr const char* kPrefix = "frame_";

std::string FrameName(uint64_t n) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%s%08llu", kPrefix, static_cast<unsigned long long>(n));
  return buf;
}

}  // namespace

uint64_t FrameStreamIndex(const std::string& name) {
  const std::string p = kPrefix;
  if (name.size() <= p.size() || name.compare(0, p.size(), p) != 0 || name.size() > p.size() + 18) return 0;
  uint64_t n = 0;
  for (std::size_t i = p.size(); i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return 0;
    n = n * 10 + static_cast<uint64_t>(name[i] - '0');
  }
  return n;
}

uint64_t NewestFrameIndex(const std::filesystem::path& dir) {
  uint64_t newest = 0;
  std::error_code ec;
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    newest = std::max(newest, FrameStreamIndex(it->path().filename().string()));
  return newest;
}

FrameStreamWriter::FrameStreamWriter(std::filesystem::path dir, int keep) : dir_(std::move(dir)), keep_(keep) {
  PB_CHECK(keep_ >= 2, "FrameStreamWriter: keep at least 2 frames, got " << keep_);
  CreateDirectories(dir_);
  next_ = NewestFrameIndex(dir_) + 1;
}

uint64_t FrameStreamWriter::Add(const RgbdFrame& frame) {
  const uint64_t n = next_++;
  const std::filesystem::path tmp = dir_ / (".tmp_" + FrameName(n));
  std::error_code ec;
  std::filesystem::remove_all(tmp, ec);
  CreateDirectories(tmp);
  WriteRgbPng(tmp / "rgb.png", frame.rgb);
  WriteDepthPng16(tmp / "depth.png", frame.depth);
  WriteCameraInfoYaml(tmp / "camera_info.yaml", frame.intrinsics, frame.camera_name);
  std::filesystem::rename(tmp, dir_ / FrameName(n), ec);
  if (ec) throw InputError((dir_ / FrameName(n)).string() + ": cannot rename the finished frame: " + ec.message());
  // Drop the oldest beyond `keep` (a reader takes the newest ones).
  if (n > static_cast<uint64_t>(keep_)) std::filesystem::remove_all(dir_ / FrameName(n - keep_), ec);
  return n;
}

FrameStreamCamera::FrameStreamCamera(std::filesystem::path dir, CameraPoseFn pose, double settle_s,
                                     std::string camera_name)
    : dir_(std::move(dir)), pose_(std::move(pose)), settle_s_(settle_s), name_(std::move(camera_name)) {
  if (!std::filesystem::is_directory(dir_))
    throw InputError(dir_.string() + ": camera '" + name_ + "': no such frame folder");
}

RgbdFrame FrameStreamCamera::Capture(double timeout_s) {
  using Clock = std::chrono::steady_clock;
  if (settle_s_ > 0) std::this_thread::sleep_for(std::chrono::duration<double>(settle_s_));
  std::filesystem::path dir = dir_;
  if (!std::filesystem::exists(dir_ / "rgb.png")) {
    const uint64_t seen = NewestFrameIndex(dir_);
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(timeout_s));
    uint64_t next = 0;
    while ((next = NewestFrameIndex(dir_)) <= seen) {
      if (Clock::now() > deadline) {
        std::ostringstream os;
        os << "camera '" << name_ << "': no new frame in " << dir_.string() << " within " << timeout_s
           << " s (newest frame_" << seen << ")";
        throw TimeoutError(os.str());
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    dir = dir_ / FrameName(next);
  }
  RgbdFrame f;
  try {
    f = ReadFrameFolder(dir);
  } catch (const InputError& e) {
    throw DeviceError("camera '" + name_ + "': " + e.what());
  }
  if (f.camera_name.empty()) f.camera_name = name_;
  f.X_BC = pose_ ? pose_() : Eigen::Isometry3d::Identity();
  f.stamp = std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
  return f;
}

}  // namespace pb
