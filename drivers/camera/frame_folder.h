// A camera that reads RGB-D frames from folders, in the layout `pickbench render` writes and a
// real cell's recorder can write too: rgb.png (8-bit colour), depth.png (16-bit millimetres,
// 0 = no reading) and camera_info.yaml (ROS camera_info, an undistorted pinhole; see
// pipeline/camera_info.h). The camera pose is not in the folder: it comes from a callback
// (the measured flange pose times the cell file's hand-eye mount) at capture time.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "pipeline/core/rgbd_frame.h"
#include "pipeline/robot/robot.h"

namespace pb {

// X_BC at capture time. An empty function means X_BC = identity.
using CameraPoseFn = std::function<Eigen::Isometry3d()>;

// Reads one frame folder. Throws pb::InputError naming the file when a file is missing or
// unreadable, an image has the wrong type, or the image sizes disagree with camera_info.yaml.
// depth is CV_32FC1 metres with NaN for no reading; rgb is CV_8UC3 in R, G, B order.
RgbdFrame ReadFrameFolder(const std::filesystem::path& dir);

// Plays frame folders in order, one per Capture(), then keeps returning the last one (a
// static scene). The frames are read at construction, so a bad folder fails early.
class FrameFolderCamera : public Camera {
 public:
  FrameFolderCamera(std::vector<std::filesystem::path> folders, CameraPoseFn pose = {},
                    std::string camera_name = "frame_folder");
  // Never waits: the frames are on disk. Sets X_BC from the pose callback and stamp to the
  // steady clock (s).
  RgbdFrame Capture(double timeout_s) override;
  std::size_t size() const { return frames_.size(); }

 private:
  std::vector<RgbdFrame> frames_;
  std::size_t next_ = 0;
  CameraPoseFn pose_;
  std::string name_;
};

}  // namespace pb
