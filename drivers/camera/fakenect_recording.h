// Writes recordings in libfreenect's fake-device ("fakenect") format, so that frames the
// simulator renders play through the real Kinect code path (KinectCamera with libfreenect's
// fakenect library on the library path, see drivers/camera/kinect_camera.h).
//
// Format (libfreenect v0.5.3 fakenect/record.c and fakenect.c, DRIVER_FACTS.md section 5):
// a folder with INDEX.txt listing one file name per line, in playback order. Names are
// "TYPE-TIME-TIMESTAMP.EXT" written as "%c-%f-%u.%s": TYPE 'd' (depth) or 'r' (RGB), TIME the
// wall time in s (playback sleeps the differences), TIMESTAMP the device timestamp (uint32).
// A depth file is a one-line header "P5 640 480 65535\n" and 640 x 480 raw 11-bit disparity
// values as uint16 in host byte order (not the big-endian of standard 16-bit PGM); an RGB file
// is "P6 640 480 255\n" and 640 x 480 x 3 bytes R, G, B. The 0.5.3 fake device serves only
// FREENECT_DEPTH_11BIT and FREENECT_VIDEO_RGB at 640 x 480, so metric depth is converted to
// raw disparity here (KinectDepthToRawDisparity), which also reproduces the Kinect's
// quantisation and the IR camera's viewpoint.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "drivers/camera/kinect_calibration.h"
#include "pipeline/core/rgbd_frame.h"

namespace pb {

class FakenectRecordingWriter {
 public:
  // Creates `dir` (and parents). Throws pb::InputError if INDEX.txt already exists there (as
  // fakenect's record tool refuses to overwrite) or cannot be created.
  explicit FakenectRecordingWriter(std::filesystem::path dir, KinectCalibration calibration = {});

  // Appends one frame at `time_s` (s, increasing): its depth (converted to raw disparity in
  // the IR camera) then its colour. frame.intrinsics must equal calibration.color and be
  // 640 x 480; rgb CV_8UC3 (R, G, B), depth CV_32FC1 (m, NaN = none). Throws pb::CheckError
  // on a mismatch, pb::InputError if a file cannot be written. INDEX.txt is flushed after
  // each frame, so a reader can start while frames are still being added.
  void Add(const RgbdFrame& frame, double time_s);

  const std::filesystem::path& dir() const { return dir_; }
  std::size_t frames() const { return frames_; }
  const KinectCalibration& calibration() const { return calibration_; }

 private:
  std::string WriteFile(char type, double time_s, uint32_t timestamp, const std::string& header,
                        const void* data, std::size_t size);

  std::filesystem::path dir_;
  KinectCalibration calibration_;
  std::ofstream index_;
  std::size_t frames_ = 0;
  double last_time_ = -1.0;
};

// Reads one fakenect depth file back (header check included), for tests and tools. Throws
// pb::InputError naming the file on a wrong header or size.
cv::Mat ReadFakenectDepth(const std::filesystem::path& file);

// Checks a recording the way fakenect will read it, so that a broken one fails with a clear
// error here instead of fakenect's exit(1): INDEX.txt readable and non-empty, every listed
// file present with a "TYPE-TIME-TIMESTAMP" name, a one-line header and the right size.
// Returns the number of depth and RGB files. Throws pb::InputError naming the line.
struct FakenectIndexSummary {
  std::size_t depth_frames = 0;
  std::size_t rgb_frames = 0;
};
// A live recording's INDEX.txt (a named pipe, drivers/camera/fakenect_stream.h) is not read:
// zero counts.
FakenectIndexSummary ValidateFakenectRecording(const std::filesystem::path& dir);

}  // namespace pb
