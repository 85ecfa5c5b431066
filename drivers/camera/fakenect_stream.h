// A live fakenect recording: frames appear in a recording folder while a KinectCamera plays it
// (libfreenect's fake library, drivers/camera/kinect_camera.h), so that a renderer (the twin)
// feeds the real camera code path as a Kinect would.
//
// libfreenect's fake device reads INDEX.txt one line per call, reads the next line as soon as
// it has delivered a frame, and ends the stream for good at the end of the file; it paces
// playback by the differences of the recorded times. So the writer lists the newest frame
// under a new name at a fixed rate (Tick), as hard links of one converted depth and colour
// file (no copy), and a reader that starts `lead` ticks after the first frame stays that far
// behind without ever reaching the end. Frames listed more than keep_s ago are removed (the
// reader has played them). Same file format as FakenectRecordingWriter.
#pragma once

#include <cstdint>
#include <deque>
#include <filesystem>
#include <mutex>
#include <string>

#include "drivers/camera/kinect_calibration.h"
#include "pipeline/core/rgbd_frame.h"

namespace pb {

class FakenectLiveWriter {
 public:
  // Creates `dir` with an empty INDEX.txt (pb::InputError if one exists already).
  explicit FakenectLiveWriter(std::filesystem::path dir, KinectCalibration calibration = {},
                              double keep_s = 5.0);
  ~FakenectLiveWriter();
  FakenectLiveWriter(const FakenectLiveWriter&) = delete;
  FakenectLiveWriter& operator=(const FakenectLiveWriter&) = delete;

  // Converts a frame (640 x 480, the calibration's colour intrinsics; depth m, NaN = none) to
  // raw disparity and colour files; later Ticks list it. Thread-safe against Tick.
  void SetFrame(const RgbdFrame& frame);
  bool has_frame() const;
  // Lists the current frame at wall time time_s (increasing); false before the first frame.
  bool Tick(double time_s);
  std::size_t ticks() const;
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  KinectCalibration calibration_;
  double keep_s_;
  int index_fd_ = -1;
  mutable std::mutex mutex_;
  std::string base_depth_, base_rgb_;  // hidden files of the current frame
  uint64_t frames_ = 0;
  std::size_t ticks_ = 0;
  double last_time_ = 0;
  std::deque<std::pair<double, std::string>> listed_;  // (time, file) of listed links
};

}  // namespace pb
