#include "pipeline/core/image_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/core/check.h"
#include "tests/test_data.h"

namespace pb {
namespace {

const float kNaN = std::numeric_limits<float>::quiet_NaN();

TEST(ImageIoTest, DepthPngRoundTripWithinHalfMillimetre) {
  const auto dir = testing::ScratchDir("image_io_depth");
  cv::Mat depth(37, 53, CV_32FC1);
  cv::RNG rng(7);
  rng.fill(depth, cv::RNG::UNIFORM, 0.3, 6.0);
  depth.at<float>(0, 0) = kNaN;
  depth.at<float>(1, 0) = 0.0f;
  depth.at<float>(2, 0) = -0.5f;
  depth.at<float>(3, 0) = 70.0f;  // beyond 65.535 m
  depth.at<float>(4, 0) = 0.0004f;  // rounds to 0 mm, which means no reading
  depth.at<float>(5, 0) = 1.2345f;
  const auto path = dir / "depth.png";
  WriteDepthPng16(path, depth);

  // The file follows the convention: 16-bit millimetres, 0 = no reading.
  const cv::Mat raw = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16UC1);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 0), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(3, 0), 65535);
  EXPECT_EQ(raw.at<std::uint16_t>(5, 0), 1235);  // rounded, not truncated

  const cv::Mat back = ReadDepthPng16(path);
  ASSERT_EQ(back.type(), CV_32FC1);
  ASSERT_EQ(back.size(), depth.size());
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const float z = depth.at<float>(v, u), zb = back.at<float>(v, u);
      if (u == 0 && v <= 4) {
        if (v == 3) {
          EXPECT_FLOAT_EQ(zb, 65.535f);
        } else {
          EXPECT_TRUE(std::isnan(zb)) << v;  // NaN, 0, negative, < 0.5 mm -> 0 -> NaN
        }
        continue;
      }
      ASSERT_NEAR(zb, z, 0.0005 + 1e-6) << u << "," << v;
    }
  }
}

TEST(ImageIoTest, RgbPngIsStoredAsBgrForOpenCv) {
  const auto dir = testing::ScratchDir("image_io_rgb");
  cv::Mat rgb(4, 5, CV_8UC3, cv::Scalar(0, 0, 0));
  rgb.at<cv::Vec3b>(1, 2) = cv::Vec3b(250, 10, 20);  // red in R, G, B order
  WriteRgbPng(dir / "rgb.png", rgb);
  const cv::Mat bgr = cv::imread((dir / "rgb.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  EXPECT_EQ(bgr.at<cv::Vec3b>(1, 2), cv::Vec3b(20, 10, 250));
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
}

TEST(ImageIoTest, ErrorsNameThePath) {
  const auto dir = testing::ScratchDir("image_io_errors");
  auto expect = [](auto&& fn, const std::string& needle) {
    try {
      fn();
      ADD_FAILURE() << "no exception, expected one with " << needle;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const auto missing = dir / "missing.png";
  EXPECT_THROW(ReadDepthPng16(missing), InputError);
  expect([&] { ReadDepthPng16(missing); }, missing.string());

  const auto rgb_file = dir / "colour.png";
  WriteRgbPng(rgb_file, cv::Mat(3, 3, CV_8UC3, cv::Scalar(1, 2, 3)));
  EXPECT_THROW(ReadDepthPng16(rgb_file), InputError);
  expect([&] { ReadDepthPng16(rgb_file); }, rgb_file.string() + ": depth must be a 16-bit");

  const auto junk = dir / "junk.png";
  std::ofstream(junk) << "not a png";
  EXPECT_THROW(ReadDepthPng16(junk), InputError);

  const auto unwritable = dir / "no_such_dir" / "d.png";
  // A failed write is a run-time error (IoError, exit 1) naming the path, not bad input.
  EXPECT_THROW(WriteDepthPng16(unwritable, cv::Mat(2, 2, CV_32FC1, cv::Scalar(1.0))), IoError);
  expect([&] { WriteDepthPng16(unwritable, cv::Mat(2, 2, CV_32FC1, cv::Scalar(1.0))); },
         unwritable.string());
  EXPECT_THROW(WriteRgbPng(unwritable, cv::Mat(2, 2, CV_8UC3)), IoError);

  EXPECT_THROW(WriteDepthPng16(dir / "d.png", cv::Mat(2, 2, CV_16UC1)), CheckError);
  expect([&] { WriteDepthPng16(dir / "d.png", cv::Mat(2, 2, CV_16UC1)); },
         (dir / "d.png").string());
  EXPECT_THROW(WriteRgbPng(dir / "c.png", cv::Mat(2, 2, CV_8UC4)), CheckError);
}

}  // namespace
}  // namespace pb
