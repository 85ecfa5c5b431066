// Synthetic RGB-D frames for the perception unit tests: a camera looking down at a flat bin
// floor with a back wall, and coloured box-like objects standing on the floor.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/rgbd_frame.h"

namespace pb::testing {

struct SyntheticObject {
  cv::Rect rect;          // px, its visible pixels
  cv::Vec3b rgb;          // R, G, B
  double height = 0.08;   // m above the floor
  float curvature = 0.f;  // 1/m, for the curvature image
};

struct SyntheticScene {
  RgbdFrame frame;
  cv::Mat curvature;  // CV_32FC1, 1/m
};

// 640 x 480, floor at 0.8 m facing the camera (tilted slightly), a back wall in the top 60
// rows, objects as flat-topped blocks standing on the floor; colour noise of +-noise levels
// from `seed`. instance_mask k = objects[k - 1].
inline SyntheticScene MakeBinScene(const std::vector<SyntheticObject>& objects, unsigned seed,
                                   int noise = 6) {
  SyntheticScene s;
  RgbdFrame& f = s.frame;
  const int w = 640, h = 480;
  f.rgb = cv::Mat(h, w, CV_8UC3);
  f.depth = cv::Mat(h, w, CV_32FC1);
  f.instance_mask = cv::Mat::zeros(h, w, CV_16UC1);
  s.curvature = cv::Mat::zeros(h, w, CV_32FC1);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> nz(-noise, noise);
  auto clamp8 = [](int v) { return static_cast<uchar>(std::min(255, std::max(0, v))); };
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      // Floor: z = 0.8 + 0.0004 (v - 240) (a gentle tilt); the wall: a plane nearer the top.
      float z = 0.8f + 0.0004f * static_cast<float>(v - 240);
      cv::Vec3b c(150, 145, 135);
      if (v < 60) {
        z = 0.75f + 0.002f * static_cast<float>(60 - v);
        c = cv::Vec3b(190, 180, 160);
      }
      f.depth.at<float>(v, u) = z;
      f.rgb.at<cv::Vec3b>(v, u) = c;
    }
  }
  for (size_t k = 0; k < objects.size(); ++k) {
    const SyntheticObject& o = objects[k];
    for (int v = o.rect.y; v < o.rect.y + o.rect.height; ++v) {
      for (int u = o.rect.x; u < o.rect.x + o.rect.width; ++u) {
        f.depth.at<float>(v, u) = f.depth.at<float>(v, u) - static_cast<float>(o.height);
        f.rgb.at<cv::Vec3b>(v, u) = o.rgb;
        f.instance_mask.at<uint16_t>(v, u) = static_cast<uint16_t>(k + 1);
        s.curvature.at<float>(v, u) = o.curvature;
      }
    }
  }
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      cv::Vec3b& c = f.rgb.at<cv::Vec3b>(v, u);
      c = cv::Vec3b(clamp8(c[0] + nz(rng)), clamp8(c[1] + nz(rng)), clamp8(c[2] + nz(rng)));
      s.curvature.at<float>(v, u) += 0.5f * static_cast<float>(nz(rng));
    }
  }
  return s;
}

}  // namespace pb::testing
