// Draws a grasp handle on a frame's colour image, for people: the approach axis as an arrow
// ending at the tool centre, the two finger pads at +-width/2 along the closing axis, and a
// label. Points behind the camera are skipped.
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "pipeline/robot/grasp_handle.h"
#include "pipeline/robot/rg2_geometry.h"
#include "pipeline/core/rgbd_frame.h"

namespace pb {

// Returns a copy of frame.rgb (R, G, B order) with the handle drawn in `color` (R, G, B).
cv::Mat DrawHandle(const RgbdFrame& frame, const GraspHandle& handle, const GripperSpec& gripper,
                   const std::string& label, const cv::Scalar& color = cv::Scalar(0, 255, 0));

}  // namespace pb
