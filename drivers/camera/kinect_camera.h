// A Kinect v1 camera through libfreenect (Debian libfreenect-dev, async API): 640 x 480
// 11-bit disparity and RGB, converted to an RgbdFrame with metric depth registered to the
// colour camera (drivers/camera/kinect_calibration.h).
//
// The same binary plays a fakenect recording instead of USB when libfreenect's fake library
// is found first on the library path and FAKENECT_PATH names the recording:
//   LD_LIBRARY_PATH=$(FakenectLibraryDir()) FAKENECT_PATH=/path/to/recording pickbench ...
// Fakenect calls exit(1) on a missing or broken recording, so when it is the library in use,
// the recording is checked first (ValidateFakenectRecording) and a problem is an error here.
// A recording plays once at its recorded pace; after its last frame Capture() times out.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "drivers/camera/frame_folder.h"
#include "drivers/camera/kinect_calibration.h"
#include "pipeline/robot/robot.h"

// libfreenect's opaque types (libfreenect.h stays in the .cc).
struct _freenect_context;
struct _freenect_device;

namespace pb {

// Where Debian installs libfreenect's fake library (…/lib/<arch>/fakenect), found at build
// time from libfreenect's pkg-config libdir.
std::string FakenectLibraryDir();
// Whether the libfreenect loaded into this process is the fakenect one.
bool FakenectLibraryLoaded();

struct KinectOptions {
  int device_index = 0;
  KinectCalibration calibration;
  std::string camera_name = "kinect";
};

class KinectCamera : public Camera {
 public:
  // Opens the device and starts both streams. Throws pb::CheckError "no Kinect found" (or the
  // libfreenect call that failed), pb::InputError for a bad fakenect recording.
  explicit KinectCamera(KinectOptions options = {}, CameraPoseFn pose = {});
  // Stops the streams and the event thread, closes the device.
  ~KinectCamera() override;
  KinectCamera(const KinectCamera&) = delete;
  KinectCamera& operator=(const KinectCamera&) = delete;

  // The first depth + colour pair that both arrive after the call, registered. Throws
  // pb::CheckError naming the camera when none arrives within timeout_s, or when the stream
  // ended (a recording played out, the device went away).
  RgbdFrame Capture(double timeout_s) override;

  // The newest raw disparity (CV_16UC1, IR camera), for tests and diagnostics; empty if none.
  cv::Mat LatestRawDisparity() const;
  uint64_t depth_frames() const { return depth_count_.load(); }
  uint64_t video_frames() const { return video_count_.load(); }

 private:
  static void DepthCallback(::_freenect_device* dev, void* data, uint32_t timestamp);
  static void VideoCallback(::_freenect_device* dev, void* data, uint32_t timestamp);
  void EventLoop();

  KinectOptions options_;
  CameraPoseFn pose_;
  ::_freenect_context* ctx_ = nullptr;
  ::_freenect_device* dev_ = nullptr;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<uint16_t> depth_;
  std::vector<uint8_t> video_;
  uint32_t depth_timestamp_ = 0, video_timestamp_ = 0;
  std::atomic<uint64_t> depth_count_{0}, video_count_{0};
  std::atomic<bool> running_{false};
  std::atomic<bool> ended_{false};
  std::string end_reason_;
  std::thread thread_;
};

}  // namespace pb
