#include "drivers/camera/fakenect_stream.h"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "pipeline/core/check.h"

namespace pb {

namespace {

constexpr const char* kDepthHeader = "P5 640 480 65535\n";
constexpr const char* kRgbHeader = "P6 640 480 255\n";

void WriteBinary(const std::filesystem::path& path, const char* header, const void* data, std::size_t size) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f.write(header, static_cast<std::streamsize>(std::strlen(header)));
    f.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    f.close();
    if (!f) throw InputError(tmp.string() + ": cannot write");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw InputError(path.string() + ": cannot rename: " + ec.message());
}

}  // namespace

FakenectLiveWriter::FakenectLiveWriter(std::filesystem::path dir, KinectCalibration calibration, double keep_s)
    : dir_(std::move(dir)), calibration_(std::move(calibration)), keep_s_(keep_s) {
  PB_CHECK(keep_s_ > 0, "keep_s must be > 0");
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  const auto index = dir_ / "INDEX.txt";
  if (::mkfifo(index.c_str(), 0644) != 0)
    throw InputError(index.string() + ": cannot create the index pipe (" + std::strerror(errno) +
                     "); a live recording needs a new folder");
  // Read-write: the open never blocks, and the pipe lives while no reader has it open yet.
  index_fd_ = ::open(index.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (index_fd_ < 0) throw InputError(index.string() + ": cannot open the index pipe: " + std::strerror(errno));
}

FakenectLiveWriter::~FakenectLiveWriter() { Close(); }

void FakenectLiveWriter::Close() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (index_fd_ >= 0) ::close(index_fd_);
  index_fd_ = -1;
}

std::size_t FakenectLiveWriter::skipped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return skipped_;
}

void FakenectLiveWriter::SetFrame(const RgbdFrame& frame) {
  PB_CHECK(frame.rgb.type() == CV_8UC3 && frame.rgb.cols == kKinectWidth && frame.rgb.rows == kKinectHeight,
           "fakenect frames are CV_8UC3 640x480 colour");
  PB_CHECK(frame.depth.type() == CV_32FC1 && frame.depth.cols == kKinectWidth && frame.depth.rows == kKinectHeight,
           "fakenect frames have CV_32FC1 640x480 depth");
  const cv::Mat raw = KinectDepthToRawDisparity(calibration_, frame.depth);
  const cv::Mat rgb = frame.rgb.isContinuous() ? frame.rgb : frame.rgb.clone();
  uint64_t n = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    n = ++frames_;
  }
  const std::string d = ".frame_" + std::to_string(n) + ".pgm", r = ".frame_" + std::to_string(n) + ".ppm";
  WriteBinary(dir_ / d, kDepthHeader, raw.data, raw.total() * raw.elemSize());
  WriteBinary(dir_ / r, kRgbHeader, rgb.data, rgb.total() * rgb.elemSize());
  std::string old_d, old_r;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    old_d = base_depth_, old_r = base_rgb_;
    base_depth_ = d, base_rgb_ = r;
  }
  // The listed links keep the old data; only its hidden names go.
  std::error_code ec;
  if (!old_d.empty()) std::filesystem::remove(dir_ / old_d, ec);
  if (!old_r.empty()) std::filesystem::remove(dir_ / old_r, ec);
}

bool FakenectLiveWriter::has_frame() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return !base_depth_.empty();
}

std::size_t FakenectLiveWriter::ticks() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return ticks_;
}

bool FakenectLiveWriter::Tick(double time_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (base_depth_.empty() || index_fd_ < 0) return false;
  if (time_s <= last_time_) time_s = last_time_ + 1e-3;
  last_time_ = time_s;
  // A reader more than max_backlog ticks behind (descheduled): this tick is not listed, so it
  // never lags by more than that, and never reaches a file removed keep_s after listing.
  int unread = 0;
  if (::ioctl(index_fd_, FIONREAD, &unread) == 0 && unread > 0) {
    const std::size_t line_pair = 2 * std::strlen("d-1.000000-1000.pgm\n");
    if (static_cast<std::size_t>(unread) > max_backlog_ * line_pair) {
      ++skipped_;
      return false;
    }
  }
  const auto ts = static_cast<uint32_t>(ticks_ * 1000u + 1000u);
  // Recorded times 1 ms apart: fakenect sleeps the recorded difference less the time it took,
  // so a reader behind plays the backlog at once; the pipe paces it (it waits for the line).
  const double recorded = 1.0 + 1e-3 * static_cast<double>(ticks_);
  char d[96], r[96];
  std::snprintf(d, sizeof d, "d-%f-%u.pgm", recorded, ts);
  std::snprintf(r, sizeof r, "r-%f-%u.ppm", recorded, ts);
  for (const auto& [from, to] : {std::pair<std::string, std::string>{base_depth_, d}, {base_rgb_, r}}) {
    if (::link((dir_ / from).c_str(), (dir_ / to).c_str()) != 0)
      throw InputError((dir_ / to).string() + ": cannot link the frame: " + std::strerror(errno));
  }
  // Both lines in one write (under PIPE_BUF: atomic): a reader never sees half of them.
  const std::string lines = std::string(d) + "\n" + r + "\n";
  const ssize_t n = ::write(index_fd_, lines.data(), lines.size());
  if (n < 0 && errno == EAGAIN) {
    std::error_code ec;
    std::filesystem::remove(dir_ / d, ec);
    std::filesystem::remove(dir_ / r, ec);
    ++skipped_;
    return false;
  }
  if (n != static_cast<ssize_t>(lines.size()))
    throw InputError((dir_ / "INDEX.txt").string() + ": cannot append: " + std::strerror(errno));
  ++ticks_;
  listed_.emplace_back(time_s, d);
  listed_.emplace_back(time_s, r);
  std::error_code ec;
  while (!listed_.empty() && listed_.front().first < time_s - keep_s_) {
    std::filesystem::remove(dir_ / listed_.front().second, ec);
    listed_.pop_front();
  }
  return true;
}

}  // namespace pb
