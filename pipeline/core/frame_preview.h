// A picture of a frame for people: colour, depth as a colour map (black = no reading) and
// the instance mask blended over the colour, side by side. Not used by any algorithm.
#pragma once

#include <opencv2/core.hpp>

#include "pipeline/core/rgbd_frame.h"

namespace pb {

// Returns a CV_8UC3 image in OpenCV's B, G, R order, three frames wide (two when the frame
// has no instance mask). Depth is mapped from near_m (red) to far_m (blue).
cv::Mat MakeFramePreview(const RgbdFrame& frame, double near_m = 0.4, double far_m = 1.2);

}  // namespace pb
