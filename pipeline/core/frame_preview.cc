#include "pipeline/core/frame_preview.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/check.h"

namespace pb {

cv::Mat MakeFramePreview(const RgbdFrame& f, double near_m, double far_m) {
  PB_CHECK(f.rgb.type() == CV_8UC3 && f.depth.type() == CV_32FC1 && f.rgb.size() == f.depth.size(),
           "preview needs CV_8UC3 colour and CV_32FC1 depth of one size");
  PB_CHECK(far_m > near_m, "far " << far_m << " must exceed near " << near_m);
  cv::Mat bgr;
  cv::cvtColor(f.rgb, bgr, cv::COLOR_RGB2BGR);
  cv::Mat depth8(f.depth.size(), CV_8UC1), valid(f.depth.size(), CV_8UC1);
  for (int r = 0; r < f.depth.rows; ++r)
    for (int c = 0; c < f.depth.cols; ++c) {
      const float z = f.depth.at<float>(r, c);
      const bool ok = std::isfinite(z) && z > 0;
      valid.at<uchar>(r, c) = ok ? 255 : 0;
      const double t = ok ? std::clamp((z - near_m) / (far_m - near_m), 0.0, 1.0) : 0.0;
      depth8.at<uchar>(r, c) = static_cast<uchar>(255 * (1 - t));
    }
  cv::Mat depth_color;
  cv::applyColorMap(depth8, depth_color, cv::COLORMAP_JET);
  depth_color.setTo(cv::Scalar(0, 0, 0), valid == 0);
  std::vector<cv::Mat> panels{bgr, depth_color};
  if (!f.instance_mask.empty()) {
    cv::Mat overlay = bgr.clone();
    for (int r = 0; r < overlay.rows; ++r)
      for (int c = 0; c < overlay.cols; ++c) {
        const int id = f.instance_mask.at<std::uint16_t>(r, c);
        if (id == 0) continue;
        // A fixed, well-spread colour per instance id.
        const cv::Vec3b col((id * 67) % 200 + 55, (id * 151) % 200 + 55, (id * 233) % 200 + 55);
        cv::Vec3b& p = overlay.at<cv::Vec3b>(r, c);
        for (int k = 0; k < 3; ++k) p[k] = static_cast<uchar>((p[k] + 2 * col[k]) / 3);
      }
    panels.push_back(overlay);
  }
  cv::Mat out;
  cv::hconcat(panels, out);
  return out;
}

}  // namespace pb
