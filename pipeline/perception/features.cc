#include "pipeline/perception/features.h"

#include <cmath>
#include <limits>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "pipeline/core/check.h"

namespace pb {

void ValidateFeatureParams(const FeatureParams& p) {
  if (!(p.hue_offset >= 0.0 && p.hue_offset < 1.0)) {
    std::ostringstream os;
    os << "features: hue_offset = " << p.hue_offset << " is outside [0, 1)";
    throw InputError(os.str());
  }
  if (!(p.curvature_max > 0.0 && std::isfinite(p.curvature_max))) {
    std::ostringstream os;
    os << "features: curvature_max = " << p.curvature_max << " 1/m must be > 0";
    throw InputError(os.str());
  }
}

cv::Mat HueSaturation(const cv::Mat& rgb, const FeatureParams& params) {
  if (rgb.type() != CV_8UC3) throw InputError("features: rgb must be CV_8UC3 (R, G, B)");
  ValidateFeatureParams(params);
  // 8-bit full-range HSV: H in 0..255 for 0..360 deg (finer than the 0..179 of COLOR_RGB2HSV).
  cv::Mat hsv;
  cv::cvtColor(rgb, hsv, cv::COLOR_RGB2HSV_FULL);
  cv::Mat out(rgb.size(), CV_32FC2);
  const float off = static_cast<float>(params.hue_offset);
  for (int r = 0; r < hsv.rows; ++r) {
    const cv::Vec3b* in = hsv.ptr<cv::Vec3b>(r);
    cv::Vec2f* o = out.ptr<cv::Vec2f>(r);
    for (int c = 0; c < hsv.cols; ++c) {
      float h = in[c][0] / 256.0f + off;
      if (h >= 1.0f) h -= 1.0f;
      o[c] = cv::Vec2f(h, in[c][1] / 255.0f);
    }
  }
  return out;
}

PixelFeatures ExtractFeatures(const RgbdFrame& frame, const cv::Rect& box,
                              const cv::Mat& curvature, const FeatureParams& params) {
  ValidateFeatureParams(params);
  if (frame.rgb.type() != CV_8UC3) throw InputError("features: frame rgb must be CV_8UC3");
  if (frame.depth.type() != CV_32FC1) throw InputError("features: frame depth must be CV_32FC1");
  if (frame.rgb.size() != frame.depth.size())
    throw InputError("features: frame rgb and depth differ in size");
  if (!curvature.empty() &&
      (curvature.type() != CV_32FC1 || curvature.size() != frame.depth.size())) {
    std::ostringstream os;
    os << "features: the curvature image must be CV_32FC1 of the frame size "
       << frame.depth.cols << "x" << frame.depth.rows << " (got " << curvature.cols << "x"
       << curvature.rows << ", type " << curvature.type() << ")";
    throw InputError(os.str());
  }
  const cv::Rect clipped = box & cv::Rect(0, 0, frame.depth.cols, frame.depth.rows);
  if (clipped.area() <= 0) {
    std::ostringstream os;
    os << "features: box " << box << " does not overlap the " << frame.depth.cols << "x"
       << frame.depth.rows << " frame";
    throw InputError(os.str());
  }
  PixelFeatures out;
  out.box_pixels = clipped.area();
  const cv::Mat hs = HueSaturation(frame.rgb(clipped), params);
  out.values.create(clipped.area(), 3, CV_32FC1);
  out.pixels.reserve(static_cast<size_t>(clipped.area()));
  const float inv_cmax = static_cast<float>(1.0 / params.curvature_max);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  int n = 0;
  for (int r = 0; r < clipped.height; ++r) {
    const int v = clipped.y + r;
    const float* z = frame.depth.ptr<float>(v) + clipped.x;
    const float* k = curvature.empty() ? nullptr : curvature.ptr<float>(v) + clipped.x;
    const cv::Vec2f* h = hs.ptr<cv::Vec2f>(r);
    for (int c = 0; c < clipped.width; ++c) {
      if (!(z[c] > 0.0f) || !std::isfinite(z[c])) continue;
      float* row = out.values.ptr<float>(n++);
      row[0] = h[c][0];
      row[1] = h[c][1];
      row[2] = (k != nullptr && std::isfinite(k[c])) ? std::min(std::abs(k[c]) * inv_cmax, 1.0f)
                                                    : nan;
      out.pixels.emplace_back(clipped.x + c, v);
    }
  }
  out.values = out.values.rowRange(0, n).clone();
  return out;
}

}  // namespace pb
