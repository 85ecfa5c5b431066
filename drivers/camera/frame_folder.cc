#include "drivers/camera/frame_folder.h"

#include <chrono>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/camera_info.h"
#include "pipeline/core/check.h"
#include "pipeline/core/image_io.h"

namespace pb {

RgbdFrame ReadFrameFolder(const std::filesystem::path& dir) {
  if (!std::filesystem::is_directory(dir)) {
    throw InputError(dir.string() + ": not a frame folder (no such directory)");
  }
  RgbdFrame f;
  const auto info = dir / "camera_info.yaml";
  if (!std::filesystem::exists(info)) throw InputError(info.string() + ": missing");
  f.intrinsics = ReadCameraInfoYaml(info, &f.camera_name);

  const auto rgb_path = dir / "rgb.png";
  if (!std::filesystem::exists(rgb_path)) throw InputError(rgb_path.string() + ": missing");
  cv::Mat bgr = cv::imread(rgb_path.string(), cv::IMREAD_UNCHANGED);
  if (bgr.empty()) throw InputError(rgb_path.string() + ": cannot read as an image");
  if (bgr.type() != CV_8UC3) {
    throw InputError(rgb_path.string() + ": expected 8-bit 3-channel colour, got " +
                     std::to_string(bgr.channels()) + " channel(s) of depth code " +
                     std::to_string(bgr.depth()));
  }
  cv::cvtColor(bgr, f.rgb, cv::COLOR_BGR2RGB);

  const auto depth_path = dir / "depth.png";
  if (!std::filesystem::exists(depth_path)) throw InputError(depth_path.string() + ": missing");
  f.depth = ReadDepthPng16(depth_path);

  const auto& k = f.intrinsics;
  auto check_size = [&](const cv::Mat& m, const std::filesystem::path& p) {
    if (m.cols != k.width || m.rows != k.height) {
      throw InputError(p.string() + ": image is " + std::to_string(m.cols) + "x" +
                       std::to_string(m.rows) + " but " + info.string() + " says " +
                       std::to_string(k.width) + "x" + std::to_string(k.height));
    }
  };
  check_size(f.rgb, rgb_path);
  check_size(f.depth, depth_path);
  return f;
}

FrameFolderCamera::FrameFolderCamera(std::vector<std::filesystem::path> folders, CameraPoseFn pose,
                                     std::string camera_name)
    : pose_(std::move(pose)), name_(std::move(camera_name)) {
  if (folders.empty()) throw InputError("frame folder camera '" + name_ + "': no folders given");
  for (const auto& d : folders) frames_.push_back(ReadFrameFolder(d));
}

RgbdFrame FrameFolderCamera::Capture(double /*timeout_s*/) {
  RgbdFrame f = frames_[std::min(next_, frames_.size() - 1)];
  if (next_ < frames_.size()) ++next_;
  f.rgb = f.rgb.clone();
  f.depth = f.depth.clone();
  if (f.camera_name.empty()) f.camera_name = name_;
  f.X_BC = pose_ ? pose_() : Eigen::Isometry3d::Identity();
  f.stamp = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  return f;
}

}  // namespace pb
