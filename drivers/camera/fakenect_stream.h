// A live fakenect recording: frames appear in a recording folder while a KinectCamera plays it
// (libfreenect's fake library, drivers/camera/kinect_camera.h), so that a renderer (the twin)
// feeds the real camera code path as a Kinect would.
//
// libfreenect's fake device reads INDEX.txt one line per call, ends the stream for good at the
// end of the file, and paces playback by the differences of the recorded times - measured from
// the end of its previous call, so every oversleep and every callback adds to its lag, which
// grows without bound on a loaded machine (a growing lag once reached a removed file, and
// fakenect exit(1)s on a missing file). So INDEX.txt here is a named pipe (FIFO): the reader
// waits in fgetc for the next line instead of reaching an end, the recorded times are 1 ms
// apart so a reader that fell behind catches up at once, and a reader more than max_backlog
// ticks behind gets no new line until it has caught up. The writer lists the newest frame
// under a new name at a fixed rate (Tick), as hard links of one converted depth and colour
// file (no copy); frames listed more than keep_s ago are removed. Close() (or the destructor)
// ends the stream: the reader reads the end of the pipe. Same file format as
// FakenectRecordingWriter, except that INDEX.txt is a pipe (ValidateFakenectRecording accepts it).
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
  // Creates `dir` with INDEX.txt as a named pipe (pb::InputError if one exists already).
  explicit FakenectLiveWriter(std::filesystem::path dir, KinectCalibration calibration = {},
                              double keep_s = 5.0);
  ~FakenectLiveWriter();
  FakenectLiveWriter(const FakenectLiveWriter&) = delete;
  FakenectLiveWriter& operator=(const FakenectLiveWriter&) = delete;

  // Converts a frame (640 x 480, the calibration's colour intrinsics; depth m, NaN = none) to
  // raw disparity and colour files; later Ticks list it. Thread-safe against Tick.
  void SetFrame(const RgbdFrame& frame);
  bool has_frame() const;
  // Lists the current frame at wall time time_s (increasing); false before the first frame,
  // after Close(), and when the reader is more than max_backlog ticks behind (skipped()).
  bool Tick(double time_s);
  std::size_t ticks() const;
  std::size_t skipped() const;
  // Ends the stream (the reader gets the end of INDEX.txt after the lines it has not read).
  void Close();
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
  std::size_t skipped_ = 0;
  std::size_t max_backlog_ = 10;
  double last_time_ = 0;
  std::deque<std::pair<double, std::string>> listed_;  // (time, file) of listed links
};

}  // namespace pb
