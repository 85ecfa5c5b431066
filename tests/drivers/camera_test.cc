// Cameras: frame folders, the Kinect calibration and warps, fakenect recordings, and a
// recording played back through libfreenect's fakenect library end to end.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>

#include "drivers/camera/fakenect_recording.h"
#include "drivers/camera/frame_folder.h"
#include "drivers/camera/kinect_calibration.h"
#include "drivers/camera/kinect_camera.h"
#include "pipeline/core/camera_info.h"
#include "pipeline/core/check.h"
#include "pipeline/core/image_io.h"
#include "tests/drivers/process_util.h"
#include "tests/test_data.h"

namespace pb {
namespace {

#define EXPECT_THROW_WITH(stmt, type, text)                                       \
  do {                                                                            \
    try {                                                                         \
      stmt;                                                                       \
      ADD_FAILURE() << "no exception from " #stmt;                                \
    } catch (const type& e) {                                                     \
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what(); \
    }                                                                             \
  } while (false)

// A scene seen from the colour camera: a wall at `far`, a box face at `near` in the middle.
cv::Mat SceneDepth(double far_m, double near_m) {
  cv::Mat d(480, 640, CV_32FC1, cv::Scalar(static_cast<float>(far_m)));
  d(cv::Rect(260, 180, 140, 120)).setTo(static_cast<float>(near_m));
  return d;
}

cv::Mat SceneRgb(int marker) {
  cv::Mat rgb(480, 640, CV_8UC3);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) rgb.at<cv::Vec3b>(v, u) = cv::Vec3b(u % 256, v % 256, (u + v) % 256);
  }
  rgb.at<cv::Vec3b>(0, 0) = cv::Vec3b(static_cast<uint8_t>(marker), 7, 9);
  return rgb;
}

// Compares a registered depth image with the scene away from depth edges (3 px) inside the
// region the IR camera covers. Returns the coverage there; fails on any value off by more
// than half a quantisation step (plus 0.1 mm). The step is taken along the IR camera's ray,
// which the ~1 deg rotation between the cameras stretches by up to ~2 % in colour depth.
double CompareWithScene(const KinectCalibration& c, const cv::Mat& got, const cv::Mat& truth) {
  int inside = 0, valid = 0;
  for (int v = 60; v < 420; ++v) {
    for (int u = 80; u < 560; ++u) {
      bool near_edge = false;
      const float z0 = truth.at<float>(v, u);
      for (int dv = -3; dv <= 3 && !near_edge; ++dv) {
        for (int du = -3; du <= 3; ++du) near_edge = near_edge || truth.at<float>(v + dv, u + du) != z0;
      }
      if (near_edge) continue;
      ++inside;
      const float z = got.at<float>(v, u);
      if (std::isnan(z)) continue;
      ++valid;
      const double tol = 0.5 * KinectDepthStep(c, z0) * 1.03 + 1e-4;
      if (std::abs(z - z0) > tol) {
        ADD_FAILURE() << "pixel (" << u << ", " << v << "): " << z << " m, scene " << z0 << " m, tol " << tol;
        return 0.0;
      }
    }
  }
  return static_cast<double>(valid) / inside;
}

// ---- frame folders ------------------------------------------------------------------------
TEST(FrameFolder, ReadsWhatRenderWrites) {
  const testing::ScopedScratchDir scratch_dir("frame_folder");
  const auto dir = scratch_dir.path();
  CameraIntrinsics k;
  const cv::Mat depth = SceneDepth(1.25, 0.8);
  cv::Mat with_hole = depth.clone();
  with_hole.at<float>(10, 10) = std::numeric_limits<float>::quiet_NaN();
  WriteRgbPng(dir / "rgb.png", SceneRgb(42));
  WriteDepthPng16(dir / "depth.png", with_hole);
  WriteCameraInfoYaml(dir / "camera_info.yaml", k, "wrist_rgb");
  const RgbdFrame f = ReadFrameFolder(dir);
  EXPECT_EQ(f.camera_name, "wrist_rgb");
  EXPECT_EQ(f.intrinsics.fx, 525.0);
  EXPECT_EQ(f.rgb.at<cv::Vec3b>(0, 0), cv::Vec3b(42, 7, 9));  // R, G, B order kept
  EXPECT_EQ(f.rgb.at<cv::Vec3b>(5, 300), SceneRgb(0).at<cv::Vec3b>(5, 300));
  EXPECT_NEAR(f.depth.at<float>(200, 300), 0.8, 1e-6);
  EXPECT_NEAR(f.depth.at<float>(400, 600), 1.25, 1e-6);
  EXPECT_TRUE(std::isnan(f.depth.at<float>(10, 10)));

  const Eigen::Isometry3d X_BC = Eigen::Translation3d(0.1, 0.2, 0.9) * Eigen::Isometry3d::Identity();
  FrameFolderCamera cam({dir}, [&] { return X_BC; });
  const RgbdFrame c = cam.Capture(0.1);
  EXPECT_TRUE(c.X_BC.isApprox(X_BC));
  EXPECT_EQ(c.camera_name, "wrist_rgb");
}

TEST(FrameFolder, PlaysFoldersInOrderThenHoldsTheLast) {
  const testing::ScopedScratchDir scratch_root("frame_folders");
  const auto root = scratch_root.path();
  std::vector<std::filesystem::path> dirs;
  for (int i = 0; i < 2; ++i) {
    const auto d = root / std::to_string(i);
    std::filesystem::create_directories(d);
    WriteRgbPng(d / "rgb.png", SceneRgb(i));
    WriteDepthPng16(d / "depth.png", SceneDepth(1.0 + i, 0.5));
    WriteCameraInfoYaml(d / "camera_info.yaml", CameraIntrinsics{}, "");
    dirs.push_back(d);
  }
  FrameFolderCamera cam(dirs);
  EXPECT_EQ(cam.Capture(0).rgb.at<cv::Vec3b>(0, 0)[0], 0);
  EXPECT_EQ(cam.Capture(0).rgb.at<cv::Vec3b>(0, 0)[0], 1);
  const RgbdFrame last = cam.Capture(0);
  EXPECT_EQ(last.rgb.at<cv::Vec3b>(0, 0)[0], 1);
  EXPECT_EQ(last.camera_name, "frame_folder");
  EXPECT_TRUE(last.X_BC.isApprox(Eigen::Isometry3d::Identity()));
}

TEST(FrameFolder, BadFoldersNameTheFile) {
  const testing::ScopedScratchDir scratch_dir("frame_folder_bad");
  const auto dir = scratch_dir.path();
  EXPECT_THROW_WITH(ReadFrameFolder(dir / "nope"), InputError, "no such directory");
  EXPECT_THROW_WITH(ReadFrameFolder(dir), InputError, "camera_info.yaml: missing");
  WriteCameraInfoYaml(dir / "camera_info.yaml", CameraIntrinsics{}, "c");
  EXPECT_THROW_WITH(ReadFrameFolder(dir), InputError, "rgb.png: missing");
  WriteRgbPng(dir / "rgb.png", SceneRgb(1));
  EXPECT_THROW_WITH(ReadFrameFolder(dir), InputError, "depth.png: missing");
  cv::Mat small(240, 320, CV_32FC1, cv::Scalar(1.0f));
  WriteDepthPng16(dir / "depth.png", small);
  EXPECT_THROW_WITH(ReadFrameFolder(dir), InputError, "depth.png: image is 320x240");
  std::ofstream(dir / "rgb.png") << "not a png";
  EXPECT_THROW_WITH(ReadFrameFolder(dir), InputError, "rgb.png: cannot read");
  EXPECT_THROW_WITH(FrameFolderCamera({}), InputError, "no folders");
}

// ---- Kinect calibration -------------------------------------------------------------------
TEST(KinectCalibrationTest, DisparityLawRoundTripsWithinHalfAStep) {
  const KinectCalibration c;
  for (double z = 0.45; z <= 4.0; z += 0.0137) {
    const uint16_t raw = KinectDepthToDisparity(c, z);
    ASSERT_LT(raw, kKinectNoReading) << z;
    EXPECT_LE(std::abs(KinectDisparityToDepth(c, raw) - z), 0.5 * KinectDepthStep(c, z) * 1.01 + 1e-9) << z;
  }
  EXPECT_NEAR(KinectDepthStep(c, 1.0), 0.0030711016, 1e-12);  // 3 mm at 1 m, z^2 growth
  EXPECT_NEAR(KinectDepthStep(c, 2.0), 4 * 0.0030711016, 1e-12);
  EXPECT_TRUE(std::isnan(KinectDisparityToDepth(c, kKinectNoReading)));
  EXPECT_EQ(KinectDepthToDisparity(c, 0.2), kKinectNoReading);  // nearer than 0.4 m
  EXPECT_EQ(KinectDepthToDisparity(c, 20.0), kKinectNoReading);
  EXPECT_EQ(KinectDepthToDisparity(c, std::nan("")), kKinectNoReading);
  // Farther is a larger raw value (disparity falls as 1/z, the raw code rises).
  EXPECT_LT(KinectDepthToDisparity(c, 0.8), KinectDepthToDisparity(c, 1.6));
  // The default extrinsics: ~2 cm baseline along x.
  EXPECT_NEAR(c.X_CD.translation().x(), 0.019985, 1e-6);
  EXPECT_TRUE((c.X_CD.linear() * c.X_CD.linear().transpose()).isIdentity(1e-12));
}

TEST(KinectCalibrationTest, DepthToRawAndRegistrationRoundTrip) {
  const KinectCalibration c;
  const cv::Mat truth = SceneDepth(1.3, 0.9);
  const cv::Mat raw = KinectDepthToRawDisparity(c, truth);
  ASSERT_EQ(raw.type(), CV_16UC1);
  const cv::Mat back = RegisterKinectDepthToColor(c, raw);
  EXPECT_GT(CompareWithScene(c, back, truth), 0.97);
  // The border the IR camera does not see stays empty rather than invented.
  int border_valid = 0;
  for (int v = 0; v < 480; ++v) border_valid += !std::isnan(back.at<float>(v, 2));
  EXPECT_EQ(border_valid, 0);
  EXPECT_THROW(RegisterKinectDepthToColor(c, cv::Mat(10, 10, CV_16UC1)), CheckError);
  EXPECT_THROW(KinectDepthToRawDisparity(c, cv::Mat(480, 640, CV_16UC1)), CheckError);
}

TEST(KinectCalibrationTest, TiltedSurfaceStaysWithinQuantisationAndResampling) {
  const KinectCalibration c;
  cv::Mat truth(480, 640, CV_32FC1);
  // z grows along u: 1.0 m to 1.5 m across the image.
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) truth.at<float>(v, u) = static_cast<float>(1.0 + 0.5 * u / 639.0);
  }
  const cv::Mat back = RegisterKinectDepthToColor(c, KinectDepthToRawDisparity(c, truth));
  const double slope = 0.5 / 639.0;  // m per pixel
  int valid = 0;
  for (int v = 60; v < 420; ++v) {
    for (int u = 80; u < 560; ++u) {
      const float z = back.at<float>(v, u);
      if (std::isnan(z)) continue;
      ++valid;
      const double z0 = truth.at<float>(v, u);
      // Half a step of quantisation, plus up to a pixel of nearest-pixel resampling each way.
      EXPECT_LE(std::abs(z - z0), 0.5 * KinectDepthStep(c, z0) + 2.0 * slope + 1e-4) << u << "," << v;
    }
  }
  EXPECT_GT(valid, 0.95 * 360 * 480);
}

// ---- fakenect recordings ------------------------------------------------------------------
RgbdFrame SceneFrame(int marker, double far_m) {
  RgbdFrame f;
  f.rgb = SceneRgb(marker);
  f.depth = SceneDepth(far_m, 0.9);
  return f;
}

TEST(FakenectRecording, WritesTheIndexAndFilesFakenectReads) {
  const testing::ScopedScratchDir scratch_dir("fakenect_write");
  const auto dir = scratch_dir.path() / "rec";
  FakenectRecordingWriter w(dir);
  w.Add(SceneFrame(1, 1.2), 1.0);
  w.Add(SceneFrame(2, 1.4), 1.05);
  std::ifstream index(dir / "INDEX.txt");
  std::vector<std::string> lines;
  for (std::string l; std::getline(index, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0], "d-1.000000-1000.pgm");
  EXPECT_EQ(lines[1], "r-1.000000-1000.ppm");
  EXPECT_EQ(lines[2], "d-1.050000-2000.pgm");
  // Sizes: one-line header plus raw data.
  EXPECT_EQ(std::filesystem::file_size(dir / lines[0]), std::string("P5 640 480 65535\n").size() + 640 * 480 * 2);
  EXPECT_EQ(std::filesystem::file_size(dir / lines[1]), std::string("P6 640 480 255\n").size() + 640 * 480 * 3);
  const cv::Mat raw = ReadFakenectDepth(dir / lines[0]);
  const cv::Mat expect = KinectDepthToRawDisparity(w.calibration(), SceneDepth(1.2, 0.9));
  EXPECT_EQ(cv::countNonZero(raw != expect), 0);
  const auto sum = ValidateFakenectRecording(dir);
  EXPECT_EQ(sum.depth_frames, 2u);
  EXPECT_EQ(sum.rgb_frames, 2u);
  // Refuses to overwrite, to go back in time, or another camera model.
  EXPECT_THROW_WITH(FakenectRecordingWriter{dir}, InputError, "exists already");
  EXPECT_THROW_WITH(w.Add(SceneFrame(3, 1.0), 1.01), CheckError, "must be positive and increase");
  RgbdFrame other = SceneFrame(3, 1.0);
  other.intrinsics.fx = 600;
  EXPECT_THROW_WITH(w.Add(other, 2.0), CheckError, "differ from the Kinect calibration");
}

TEST(FakenectRecording, ValidationNamesTheBrokenLine) {
  const testing::ScopedScratchDir scratch_dir("fakenect_bad");
  const auto dir = scratch_dir.path();
  EXPECT_THROW_WITH(ValidateFakenectRecording(dir), InputError, "INDEX.txt: cannot open");
  std::ofstream(dir / "INDEX.txt") << "";
  EXPECT_THROW_WITH(ValidateFakenectRecording(dir), InputError, "INDEX.txt: empty");
  std::ofstream(dir / "INDEX.txt") << "d-1.0-5.pgm\n";
  EXPECT_THROW_WITH(ValidateFakenectRecording(dir), InputError, "INDEX.txt:1: " + (dir / "d-1.0-5.pgm").string() + ": missing");
  std::ofstream(dir / "d-1.0-5.pgm") << "P5 640 480 65535\nshort";
  EXPECT_THROW_WITH(ValidateFakenectRecording(dir), InputError, "needs 614417");
  std::ofstream(dir / "d-1.0-5.pgm") << "P2 640 480 65535\n";
  EXPECT_THROW_WITH(ValidateFakenectRecording(dir), InputError, "header must be 'P5 640 480 65535'");
  std::ofstream(dir / "INDEX.txt") << "depth.pgm\n";
  EXPECT_THROW_WITH(ValidateFakenectRecording(dir), InputError, "INDEX.txt:1: 'depth.pgm' is not a TYPE-TIME-TIMESTAMP");
  std::ofstream(dir / "INDEX.txt") << "../d-1.0-5.pgm\n";
  EXPECT_THROW_WITH(ValidateFakenectRecording(dir), InputError, "not a TYPE-TIME-TIMESTAMP");
}

TEST(FakenectFuzz, RandomIndexFilesGiveClearErrorsOnly) {
  const testing::ScopedScratchDir scratch_dir("fakenect_fuzz");
  const auto dir = scratch_dir.path();
  {
    FakenectRecordingWriter w(dir / "good");
    w.Add(SceneFrame(1, 1.2), 1.0);
  }
  std::ifstream good(dir / "good" / "INDEX.txt");
  const std::string base((std::istreambuf_iterator<char>(good)), std::istreambuf_iterator<char>());
  for (const auto& e : std::filesystem::directory_iterator(dir / "good")) {
    if (e.path().filename() != "INDEX.txt") std::filesystem::copy(e.path(), dir / e.path().filename());
  }
  std::mt19937_64 rng(11);
  int ok = 0, errors = 0;
  for (int iter = 0; iter < 400; ++iter) {
    std::string text = base;
    for (int e = 0; e < 1 + static_cast<int>(rng() % 3); ++e) {
      const std::size_t pos = rng() % (text.size() + 1);
      if (rng() % 2 && pos < text.size()) {
        text[pos] = static_cast<char>(rng() % 256);
      } else {
        text = text.substr(0, pos) + static_cast<char>("dr-.0123456789\n/a"[rng() % 17]) + text.substr(pos);
      }
    }
    std::ofstream(dir / "INDEX.txt", std::ios::binary | std::ios::trunc) << text;
    try {
      ValidateFakenectRecording(dir);
      ++ok;
    } catch (const InputError& e) {
      ++errors;
      EXPECT_NE(std::string(e.what()).find("INDEX.txt"), std::string::npos) << e.what();
    }
  }
  EXPECT_GT(errors, 200);
}

// ---- libfreenect ---------------------------------------------------------------------------
TEST(KinectCamera, WithoutADeviceSaysSoAndHowToPlayARecording) {
  if (FakenectLibraryLoaded()) GTEST_SKIP() << "running under fakenect";
  ::unsetenv("FAKENECT_PATH");
  try {
    KinectCamera cam;
    ADD_FAILURE() << "a Kinect is attached?";
  } catch (const CheckError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("Kinect 'kinect'"), std::string::npos) << what;
    if (what.find("freenect_init failed") == std::string::npos) {
      EXPECT_NE(what.find("no Kinect found"), std::string::npos) << what;
      EXPECT_NE(what.find(FakenectLibraryDir()), std::string::npos) << what;
    }
  }
}

// Writes a recording from known depth images, then runs this test binary again with
// libfreenect's fakenect library first on the library path; the child reads the recording
// through the real KinectCamera code path and compares depth within the quantisation.
TEST(KinectCamera, FakenectRecordingPlaysThroughLibfreenect) {
  const char* child = std::getenv("PICKBENCH_FAKENECT_CHILD");
  if (child == nullptr) {
    ASSERT_TRUE(std::filesystem::exists(FakenectLibraryDir() + "/libfreenect.so.0.5"))
        << "libfreenect's fakenect library missing: run tools/setup (libfreenect-dev)";
    const testing::ScopedScratchDir scratch_dir("fakenect_play");
    const auto dir = scratch_dir.path() / "rec";
    FakenectRecordingWriter w(dir);
    // 0.25 s apart: the child checks a frame (tens of ms on a loaded machine) before it asks
    // for the next one, and Capture() only takes frames that arrive while it waits.
    for (int k = 0; k < 4; ++k) w.Add(SceneFrame(10 + k, 1.0 + 0.2 * k), 1.0 + 0.25 * k);
    const auto r = testing::RunProcess(
        {"/proc/self/exe", "--gtest_filter=KinectCamera.FakenectRecordingPlaysThroughLibfreenect"}, 60.0,
        {"LD_LIBRARY_PATH=" + FakenectLibraryDir(), "FAKENECT_PATH=" + dir.string(),
         "PICKBENCH_FAKENECT_CHILD=1"});
    ASSERT_FALSE(r.timed_out) << r.output;
    EXPECT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("[  PASSED  ] 1 test"), std::string::npos) << r.output;
    // The first frame may play before the first Capture() starts waiting.
    EXPECT_TRUE(r.output.find("fakenect frames checked: 3") != std::string::npos ||
                r.output.find("fakenect frames checked: 4") != std::string::npos)
        << r.output;
    return;
  }
  // The child.
  ASSERT_TRUE(FakenectLibraryLoaded()) << "libfreenect here is not the fakenect one";
  const KinectCalibration calib;
  int checked = 0, last = -1;
  {
    KinectCamera cam;
    // The first pair plays at once (possibly before this call), the others 0.25 s apart.
    for (;;) {
      RgbdFrame f;
      try {
        f = cam.Capture(1.0);
      } catch (const CheckError& e) {
        EXPECT_NE(std::string(e.what()).find("recording has played out"), std::string::npos) << e.what();
        break;
      }
      const int k = f.rgb.at<cv::Vec3b>(0, 0)[0] - 10;
      ASSERT_GE(k, 0);
      ASSERT_LT(k, 4);
      EXPECT_GT(k, last);  // in recording order
      last = k;
      EXPECT_EQ(f.intrinsics.fx, calib.color.fx);
      EXPECT_EQ(cv::countNonZero(f.rgb.reshape(1) != SceneRgb(10 + k).reshape(1)), 0);
      EXPECT_GT(CompareWithScene(calib, f.depth, SceneDepth(1.0 + 0.2 * k, 0.9)), 0.97) << "frame " << k;
      ++checked;
    }
  }
  std::printf("fakenect frames checked: %d\n", checked);
}

}  // namespace
}  // namespace pb
