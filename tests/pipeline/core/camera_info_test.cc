#include "pipeline/core/camera_info.h"

#include <gtest/gtest.h>

#include <fstream>

#include "pipeline/core/check.h"
#include "tests/test_data.h"

namespace pb {
namespace {

void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

// A file as ROS camera_calibration writes it (for a rectified, zero-distortion camera).
const char* const kRosFile = R"(image_width: 640
image_height: 480
camera_name: wrist_rgb
camera_matrix:
  rows: 3
  cols: 3
  data: [525, 0, 319.5, 0, 525, 239.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0, 0, 0, 0, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [525, 0, 319.5, 0, 0, 525, 239.5, 0, 0, 0, 1, 0]
)";

// Expects InputError whose message contains each of the needles.
void ExpectReadError(const std::filesystem::path& path, std::initializer_list<std::string> needles) {
  try {
    ReadCameraInfoYaml(path);
    ADD_FAILURE() << "no exception for " << path;
  } catch (const InputError& e) {
    for (const auto& needle : needles) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
          << "'" << needle << "' not in: " << e.what();
    }
  }
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(CameraInfoTest, RoundTripIsExact) {
  const auto dir = testing::ScratchDir("camera_info_round_trip");
  const CameraIntrinsics k{.width = 1280, .height = 720, .fx = 912.3456789012345,
                           .fy = 911.0000000001, .cx = 640.1, .cy = 359.87654321};
  WriteCameraInfoYaml(dir / "cam.yaml", k, "wrist: left");
  std::string name;
  const CameraIntrinsics back = ReadCameraInfoYaml(dir / "cam.yaml", &name);
  EXPECT_EQ(name, "wrist: left");
  EXPECT_EQ(back.width, k.width);
  EXPECT_EQ(back.height, k.height);
  EXPECT_EQ(back.fx, k.fx);
  EXPECT_EQ(back.fy, k.fy);
  EXPECT_EQ(back.cx, k.cx);
  EXPECT_EQ(back.cy, k.cy);
  // Names that YAML would otherwise read as null, a number or a map survive too.
  for (const std::string odd : {"", "null", "~", "123", "a: b", "x # y"}) {
    WriteCameraInfoYaml(dir / "odd.yaml", k, odd);
    ReadCameraInfoYaml(dir / "odd.yaml", &name);
    EXPECT_EQ(name, odd);
  }
}

TEST(CameraInfoTest, ReadsRosFile) {
  const auto dir = testing::ScratchDir("camera_info_ros");
  WriteText(dir / "ros.yaml", kRosFile);
  std::string name;
  const CameraIntrinsics k = ReadCameraInfoYaml(dir / "ros.yaml", &name);
  EXPECT_EQ(name, "wrist_rgb");
  EXPECT_EQ(k.width, 640);
  EXPECT_EQ(k.height, 480);
  EXPECT_EQ(k.fx, 525.0);
  EXPECT_EQ(k.fy, 525.0);
  EXPECT_EQ(k.cx, 319.5);
  EXPECT_EQ(k.cy, 239.5);
  EXPECT_NO_THROW(ReadCameraInfoYaml(dir / "ros.yaml"));  // camera_name pointer is optional
}

TEST(CameraInfoTest, MalformedFilesNameFileLineAndKey) {
  const auto dir = testing::ScratchDir("camera_info_bad");
  const auto path = dir / "bad.yaml";

  // camera_matrix.data is on line 7.
  WriteText(path, Replace(kRosFile, "0, 0, 1]\ndistortion", "0, 0]\ndistortion"));
  ExpectReadError(path, {path.string() + ":7:", "camera_matrix.data", "expected 9 numbers"});

  WriteText(path, Replace(kRosFile, "image_height: 480\n", ""));
  ExpectReadError(path, {path.string(), "image_height", "missing key"});

  WriteText(path, Replace(kRosFile, "image_width: 640", "image_width: wide"));
  ExpectReadError(path, {path.string() + ":1:", "image_width", "expected an integer"});

  WriteText(path, Replace(kRosFile, "  rows: 1\n  cols: 5", "  rows: 1\n  colz: 5"));
  ExpectReadError(path, {path.string() + ":11:", "distortion_coefficients.colz", "unknown key"});

  WriteText(path, Replace(kRosFile, "camera_name:", "camera_nam:"));
  ExpectReadError(path, {path.string() + ":3:", "camera_nam", "unknown key"});

  WriteText(path, Replace(kRosFile, "  rows: 3\n  cols: 4", "  rows: 4\n  cols: 3"));
  ExpectReadError(path, {path.string(), "projection_matrix", "expected 3x4, got 4x3"});

  WriteText(path, Replace(kRosFile, "data: [525, 0, 319.5, 0, 525", "data: [525, 0, 319.5, 0, x"));
  ExpectReadError(path, {path.string() + ":7:", "camera_matrix.data", "expected a number"});

  WriteText(path, "image_width: [640\nimage_height: 480\n");
  ExpectReadError(path, {path.string(), "YAML syntax error"});

  ExpectReadError(dir / "missing.yaml", {(dir / "missing.yaml").string(), "no such file"});
}

TEST(CameraInfoTest, NonPinholeFilesAreRejected) {
  const auto dir = testing::ScratchDir("camera_info_non_pinhole");
  const auto path = dir / "cam.yaml";

  WriteText(path, Replace(kRosFile, "data: [0, 0, 0, 0, 0]", "data: [0.1, -0.2, 0, 0, 0]"));
  ExpectReadError(path, {path.string() + ":12:", "distortion_coefficients", "must all be zero",
                         "rectify"});

  // Another model with zero coefficients is an undistorted pinhole too.
  WriteText(path, Replace(Replace(kRosFile, "plumb_bob", "rational_polynomial"),
                          "  rows: 1\n  cols: 5\n  data: [0, 0, 0, 0, 0]",
                          "  rows: 1\n  cols: 8\n  data: [0, 0, 0, 0, 0, 0, 0, 0]"));
  EXPECT_NO_THROW(ReadCameraInfoYaml(path));

  WriteText(path, Replace(kRosFile, "[1, 0, 0, 0, 1, 0, 0, 0, 1]",
                          "[0.9998, 0.02, 0, -0.02, 0.9998, 0, 0, 0, 1]"));
  ExpectReadError(path, {path.string(), "rectification_matrix", "identity"});

  // The right camera of a stereo pair: P has a baseline term.
  WriteText(path, Replace(kRosFile, "319.5, 0, 0, 525, 239.5, 0", "319.5, -39.4, 0, 525, 239.5, 0"));
  ExpectReadError(path, {path.string(), "projection_matrix", "[camera_matrix | 0]"});

  WriteText(path, Replace(kRosFile, "[525, 0, 319.5, 0, 525, 239.5, 0, 0, 1]",
                          "[525, 1.5, 319.5, 0, 525, 239.5, 0, 0, 1]"));
  ExpectReadError(path, {path.string(), "camera_matrix", "skew"});
}

// A write that fails is a run-time error (IoError, exit 1) naming the path, not bad input.
TEST(CameraInfoTest, UnwritablePathThrowsIoError) {
  const auto dir = testing::ScratchDir("camera_info_unwritable");
  EXPECT_THROW(WriteCameraInfoYaml(dir / "no_such_dir" / "cam.yaml", CameraIntrinsics{}, "x"),
               IoError);
}

}  // namespace
}  // namespace pb
