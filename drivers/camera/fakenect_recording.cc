#include "drivers/camera/fakenect_recording.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "pipeline/core/check.h"

namespace pb {

namespace {

constexpr const char* kDepthHeader = "P5 640 480 65535\n";
constexpr const char* kRgbHeader = "P6 640 480 255\n";
constexpr std::size_t kDepthBytes = 640 * 480 * 2;
constexpr std::size_t kRgbBytes = 640 * 480 * 3;

bool SameIntrinsics(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  return a.width == b.width && a.height == b.height && std::abs(a.fx - b.fx) < 1e-9 &&
         std::abs(a.fy - b.fy) < 1e-9 && std::abs(a.cx - b.cx) < 1e-9 &&
         std::abs(a.cy - b.cy) < 1e-9;
}

}  // namespace

FakenectRecordingWriter::FakenectRecordingWriter(std::filesystem::path dir,
                                                 KinectCalibration calibration)
    : dir_(std::move(dir)), calibration_(std::move(calibration)) {
  PB_CHECK(calibration_.depth.width == kKinectWidth && calibration_.depth.height == kKinectHeight &&
               calibration_.color.width == kKinectWidth && calibration_.color.height == kKinectHeight,
           "fakenect recordings are 640 x 480");
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  const auto index = dir_ / "INDEX.txt";
  if (std::filesystem::exists(index)) {
    throw InputError(index.string() + ": exists already; write a recording into a new folder");
  }
  index_.open(index, std::ios::out | std::ios::trunc);
  if (!index_) throw InputError(index.string() + ": cannot create");
}

std::string FakenectRecordingWriter::WriteFile(char type, double time_s, uint32_t timestamp,
                                               const std::string& header, const void* data,
                                               std::size_t size) {
  char name[96];
  std::snprintf(name, sizeof(name), "%c-%f-%u.%s", type, time_s, timestamp,
                type == 'd' ? "pgm" : "ppm");
  const auto path = dir_ / name;
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(header.data(), static_cast<std::streamsize>(header.size()));
  f.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  f.close();
  if (!f) throw InputError(path.string() + ": cannot write");
  return name;
}

void FakenectRecordingWriter::Add(const RgbdFrame& frame, double time_s) {
  PB_CHECK(SameIntrinsics(frame.intrinsics, calibration_.color),
           "frame intrinsics (" << frame.intrinsics.width << "x" << frame.intrinsics.height << ", fx "
                                << frame.intrinsics.fx << ") differ from the Kinect calibration's "
                                "colour camera (fx " << calibration_.color.fx << ")");
  PB_CHECK(frame.rgb.type() == CV_8UC3 && frame.rgb.cols == kKinectWidth &&
               frame.rgb.rows == kKinectHeight,
           "rgb must be CV_8UC3 640x480");
  PB_CHECK(frame.depth.type() == CV_32FC1 && frame.depth.cols == kKinectWidth &&
               frame.depth.rows == kKinectHeight,
           "depth must be CV_32FC1 640x480");
  PB_CHECK(std::isfinite(time_s) && time_s > 0.0 && time_s > last_time_,
           "frame time " << time_s << " s must be positive and increase (last " << last_time_ << ")");
  last_time_ = time_s;
  const cv::Mat raw = KinectDepthToRawDisparity(calibration_, frame.depth);
  const cv::Mat rgb = frame.rgb.isContinuous() ? frame.rgb : frame.rgb.clone();
  // Device timestamps: the Kinect's clock ticks are meaningless here; a frame counter scaled
  // like a 30 Hz stream keeps them increasing.
  const auto ts = static_cast<uint32_t>(frames_ * 1000u + 1000u);
  const std::string d = WriteFile('d', time_s, ts, kDepthHeader, raw.data, kDepthBytes);
  const std::string r = WriteFile('r', time_s, ts, kRgbHeader, rgb.data, kRgbBytes);
  index_ << d << "\n" << r << "\n";
  index_.flush();
  if (!index_) throw InputError((dir_ / "INDEX.txt").string() + ": cannot write");
  ++frames_;
}

cv::Mat ReadFakenectDepth(const std::filesystem::path& file) {
  std::ifstream f(file, std::ios::binary);
  if (!f) throw InputError(file.string() + ": cannot open");
  std::string header;
  std::getline(f, header);
  if (header + "\n" != kDepthHeader) {
    throw InputError(file.string() + ": header must be 'P5 640 480 65535', got '" +
                     header.substr(0, 40) + "'");
  }
  cv::Mat raw(kKinectHeight, kKinectWidth, CV_16UC1);
  f.read(reinterpret_cast<char*>(raw.data), static_cast<std::streamsize>(kDepthBytes));
  if (f.gcount() != static_cast<std::streamsize>(kDepthBytes)) {
    throw InputError(file.string() + ": truncated: " + std::to_string(f.gcount()) + " of " +
                     std::to_string(kDepthBytes) + " data bytes");
  }
  return raw;
}

FakenectIndexSummary ValidateFakenectRecording(const std::filesystem::path& dir) {
  const auto index = dir / "INDEX.txt";
  // A live recording's index is a pipe (drivers/camera/fakenect_stream.h): its lines are
  // still to come and reading it here would take them from the player.
  if (std::filesystem::is_fifo(index)) return {};
  std::ifstream f(index, std::ios::binary);
  if (!f) throw InputError(index.string() + ": cannot open (not a fakenect recording?)");
  FakenectIndexSummary sum;
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    ++n;
    const std::string where = index.string() + ":" + std::to_string(n) + ": ";
    if (line.empty()) throw InputError(where + "empty line (fakenect would stop here)");
    if (line.size() > 200) throw InputError(where + "file name longer than 200 characters");
    char type = 0;
    double t = 0.0;
    unsigned int ts = 0;
    char rest = 0;
    // fakenect reads "%c-%lf-%u-%*s"; the name must at least give type, time and timestamp.
    if (std::sscanf(line.c_str(), "%c-%lf-%u%c", &type, &t, &ts, &rest) < 3 ||
        (type != 'd' && type != 'r' && type != 'a') || !std::isfinite(t)) {
      throw InputError(where + "'" + line.substr(0, 60) +
                       "' is not a TYPE-TIME-TIMESTAMP name with TYPE d, r or a");
    }
    if (line.find('/') != std::string::npos) {
      throw InputError(where + "'" + line.substr(0, 60) + "' must be a file name in the folder");
    }
    const auto file = dir / line;
    std::error_code ec;
    const auto size = std::filesystem::file_size(file, ec);
    if (ec) throw InputError(where + file.string() + ": missing");
    if (type == 'a') continue;
    const std::string header = type == 'd' ? kDepthHeader : kRgbHeader;
    const std::size_t bytes = type == 'd' ? kDepthBytes : kRgbBytes;
    std::ifstream g(file, std::ios::binary);
    std::string got(header.size(), '\0');
    g.read(got.data(), static_cast<std::streamsize>(got.size()));
    if (got != header) {
      throw InputError(where + file.string() + ": header must be '" +
                       header.substr(0, header.size() - 1) + "'");
    }
    if (size < header.size() + bytes) {
      throw InputError(where + file.string() + ": " + std::to_string(size) + " bytes, needs " +
                       std::to_string(header.size() + bytes));
    }
    (type == 'd' ? sum.depth_frames : sum.rgb_frames)++;
  }
  if (n == 0) throw InputError(index.string() + ": empty");
  return sum;
}

}  // namespace pb
