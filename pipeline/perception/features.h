// Per-pixel features of the main paper's GMM stage (section 2.2.2): hue h, saturation s and
// depth curvature d, each scaled to about [0, 1].
//
//   h = frac(H / 360 deg + hue_offset): OpenCV's HSV hue of the pixel's RGB. Hue is an angle;
//       the features keep it one-dimensional (as in the paper) and cut the circle where the
//       objects' colours are rare. The default hue_offset 0.5 puts the cut at cyan (180 deg)
//       instead of at red (0 deg), because red objects are common and cyan ones rare; a colour
//       that does straddle the cut is covered by two mixture components, one at each end.
//       The offset is stored with a trained model so training and classification agree.
//   s = S / 255.
//   d = min(|c| / curvature_max, 1) with c the depth curvature (1/m) from the curvature image
//       given by the caller (e.g. the geometry stage's DepthCurvatureImage); NaN where that
//       image is NaN (unknown curvature, e.g. too few neighbours).
// V is discarded, as in the paper, against illumination changes.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/core/rgbd_frame.h"

namespace pb {

struct FeatureParams {
  double hue_offset = 0.5;      // added to the hue (in turns) before wrapping into [0, 1)
  double curvature_max = 50.0;  // 1/m mapped to d = 1 (a 2 cm radius); larger ones clamp to 1
};

// Throws pb::InputError naming the parameter that is out of range.
void ValidateFeatureParams(const FeatureParams& params);

struct PixelFeatures {
  cv::Mat values;                  // N x 3 CV_32FC1: h, s, d per row; d NaN where unknown
  std::vector<cv::Point> pixels;   // N frame pixels (x = column, y = row), row-major order
  int box_pixels = 0;              // pixels in the (clipped) box
};

// Features of the pixels inside `box` (clipped to the frame) that have valid depth (finite,
// > 0). `curvature` is CV_32FC1 of the frame's size, 1/m, NaN unknown; an empty Mat means no
// curvature at all (every d NaN). Throws pb::InputError for a wrong rgb/depth/curvature type
// or size, or a box that does not overlap the frame. An empty result (no valid depth in the
// box) is not an error here; callers report it.
PixelFeatures ExtractFeatures(const RgbdFrame& frame, const cv::Rect& box,
                              const cv::Mat& curvature, const FeatureParams& params = {});

// h and s of every pixel of an R, G, B image as CV_32FC2 in [0, 1) x [0, 1] (the same mapping
// as ExtractFeatures).
cv::Mat HueSaturation(const cv::Mat& rgb, const FeatureParams& params = {});

}  // namespace pb
