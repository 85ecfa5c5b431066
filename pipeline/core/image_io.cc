#include "pipeline/core/image_io.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"

namespace pb {

namespace {

// Encodes in memory and writes the bytes with the checked writer: the format does not depend on
// the extension and a failed write (a full disk) is an IoError naming the path and the errno.
void WritePng(const std::filesystem::path& path, const cv::Mat& image) {
  std::vector<uchar> bytes;
  try {
    PB_CHECK(cv::imencode(".png", image, bytes), path.string() << ": PNG encoding failed");
  } catch (const cv::Exception& e) {
    PB_CHECK(false, path.string() << ": PNG encoding failed: " << e.what());
  }
  WriteFile(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

}  // namespace

void WriteDepthPng16(const std::filesystem::path& path, const cv::Mat& depth_m) {
  PB_CHECK(depth_m.type() == CV_32FC1, path.string() << ": depth must be CV_32FC1 (metres), got "
                                                     << cv::typeToString(depth_m.type()));
  PB_CHECK(!depth_m.empty(), path.string() << ": depth image is empty");
  cv::Mat mm(depth_m.size(), CV_16UC1);
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* in = depth_m.ptr<float>(v);
    std::uint16_t* out = mm.ptr<std::uint16_t>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      const double z_mm = static_cast<double>(in[u]) * 1000.0;
      // !(z > 0) is true for NaN as well; +inf clamps to the largest value.
      out[u] = !(z_mm > 0.0) ? 0 : static_cast<std::uint16_t>(std::min(std::round(z_mm), 65535.0));
    }
  }
  WritePng(path, mm);
}

cv::Mat ReadDepthPng16(const std::filesystem::path& path) {
  if (!std::filesystem::is_regular_file(path)) {
    throw InputError(path.string() + ": depth image not found");
  }
  const cv::Mat mm = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (mm.empty()) throw InputError(path.string() + ": cannot decode as an image");
  if (mm.type() != CV_16UC1) {
    throw InputError(path.string() + ": depth must be a 16-bit single-channel PNG in mm, got " +
                     cv::typeToString(mm.type()));
  }
  cv::Mat depth(mm.size(), CV_32FC1);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < mm.rows; ++v) {
    const std::uint16_t* in = mm.ptr<std::uint16_t>(v);
    float* out = depth.ptr<float>(v);
    for (int u = 0; u < mm.cols; ++u) out[u] = in[u] == 0 ? nan : static_cast<float>(in[u] * 1e-3);
  }
  return depth;
}

void WriteRgbPng(const std::filesystem::path& path, const cv::Mat& rgb) {
  PB_CHECK(rgb.type() == CV_8UC3,
           path.string() << ": rgb must be CV_8UC3, got " << cv::typeToString(rgb.type()));
  PB_CHECK(!rgb.empty(), path.string() << ": rgb image is empty");
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  WritePng(path, bgr);
}

}  // namespace pb
