// Frame streams: a recorder (the real cell's, or the twin's renderer) keeps adding frame
// folders (drivers/camera/frame_folder.h layout) to one folder, each as frame_NNNNNNNN written
// under a temporary name and renamed when complete; a camera takes the first frame that
// appears after it was asked. A folder that holds rgb.png itself is one static frame.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "drivers/camera/frame_folder.h"
#include "pipeline/core/rgbd_frame.h"
#include "pipeline/robot/robot.h"

namespace pb {

// Writes frames into `dir` (created), numbered from 1, keeping the newest `keep` (older ones
// are removed). Throws pb::InputError naming the path when a file cannot be written.
class FrameStreamWriter {
 public:
  explicit FrameStreamWriter(std::filesystem::path dir, int keep = 6);
  // Writes one frame folder; returns its number.
  uint64_t Add(const RgbdFrame& frame);
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  int keep_;
  uint64_t next_ = 1;
};

// The number of a stream folder name ("frame_00000042" -> 42), or 0 for any other name.
uint64_t FrameStreamIndex(const std::string& name);
// The highest frame number in `dir` (0 when none).
uint64_t NewestFrameIndex(const std::filesystem::path& dir);

// A camera over a frame stream (or one static frame folder). Capture() waits `settle_s`, then
// up to timeout_s for a frame folder numbered above the newest one present at that moment,
// and reads it; X_BC comes from the pose callback at that time. A static folder is read at
// every call. Throws pb::TimeoutError when no new frame arrives, pb::DeviceError when a frame
// cannot be read (both name the camera and the folder).
class FrameStreamCamera : public Camera {
 public:
  FrameStreamCamera(std::filesystem::path dir, CameraPoseFn pose, double settle_s,
                    std::string camera_name = "frames");
  RgbdFrame Capture(double timeout_s) override;

 private:
  std::filesystem::path dir_;
  CameraPoseFn pose_;
  double settle_s_;
  std::string name_;
};

}  // namespace pb
