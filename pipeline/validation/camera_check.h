// Calibration check of a cell against a recorded depth frame: the empty cell's depth is
// rendered from the cell model (the rack boards the simulator builds, ray-cast per pixel) at
// the camera pose the cell file predicts, compared with the recorded depth on the rack and
// bin surfaces, and the camera pose error that best explains the difference is estimated: a
// point-to-plane fit of the recorded points to the boards' faces (Ceres, Huber loss,
// re-associated a few times as the estimate moves). One view at one joint configuration
// cannot tell a wrong camera mount from a wrong base pose: the estimate is the correction of
// the camera's pose, given in the camera frame and as the mount correction it implies.
// Units: m, rad. Frames: B robot base, C camera optical frame (z forward, y down).
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "pipeline/core/rgbd_frame.h"
#include "pipeline/robot/cell_collision.h"

namespace pb {

// The empty cell's depth seen from X_BC: depth (CV_32FC1, m along the optical axis, NaN where
// no board is within max_range), the board index per pixel (CV_32SC1, -1 none) and the face
// hit (CV_8UC1: 2 * axis + (side > 0), 255 none). Every `stride`-th pixel in each direction.
struct CellDepthRender {
  cv::Mat depth, board, face;
  int stride = 1;
};
CellDepthRender RenderCellDepth(const CellGeometry& cell, const CameraIntrinsics& K, const Eigen::Isometry3d& X_BC,
                                double max_range, int stride = 1);

struct CameraCheckConfig {
  int stride = 4;            // px between the pixels used
  double max_range = 4.0;    // m
  double huber = 0.005;      // m, the Huber loss' scale
  double gates[4] = {0.10, 0.05, 0.03, 0.015};  // m, |recorded - rendered| kept, per round
};

struct CameraCheck {
  int pixels = 0;              // pixels where the model sees a board and the frame has depth
  double median_abs = 0;       // m, median |recorded - rendered| at the predicted pose
  double within_1cm = 0;       // fraction of those pixels within 1 cm
  double median_abs_after = 0; // m, the same at the corrected pose
  int inliers = 0;             // points in the last fit
  Eigen::Isometry3d X_CC = Eigen::Isometry3d::Identity();  // correction: X_BC_true = X_BC * X_CC
  double translation_error = 0;  // m, |X_CC translation|
  double rotation_error = 0;     // rad, angle of X_CC
  std::string solver;            // Ceres' brief report of the last round
};

// X_BC: where the cell file puts the camera when the frame was recorded.
CameraCheck CheckCameraAgainstCell(const cv::Mat& recorded_depth, const CameraIntrinsics& K,
                                   const Eigen::Isometry3d& X_BC, const CellGeometry& cell,
                                   const CameraCheckConfig& config = {});

}  // namespace pb
