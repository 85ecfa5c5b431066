// Kinect v1 depth calibration: the raw 11-bit disparity <-> metric depth law, the IR (depth)
// and colour camera intrinsics and the pose between them, and the two warps that use it:
// registering a raw disparity image to the colour camera (what a Kinect source does) and its
// inverse, turning a metric depth image seen from the colour camera into the raw disparity
// the IR camera would report (what a fakenect recording written by the simulator needs).
//
// The defaults are one published calibration, not this cell's Kinect: Nicolas Burrus'
// (nicolas.burrus.name, "Kinect calibration"): depth z = 1 / (a d + b) with a = -0.0030711016,
// b = 3.3309495161 (m, d the raw disparity, 2047 = no reading), IR intrinsics fx 594.21,
// fy 591.04, cx 339.31, cy 242.74, and p_C = R p_D + T with R ~ 1 deg and T = (1.9985,
// -0.0744, -1.0917) cm. The colour intrinsics default to the pipeline's Kinect model
// (fx = fy = 525, cx 319.5, cy 239.5; FACTS.md) rather than Burrus' colour values, so that a
// simulated colour camera and the registered depth share one pinhole. Lens distortion is not
// modelled (the pipeline assumes rectified images). Calibrate a real Kinect and put its
// numbers here.
//
// Units: m, px. Depth images are CV_32FC1 (NaN = no reading); raw disparity CV_16UC1.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>

#include "pipeline/core/rgbd_frame.h"

namespace pb {

inline constexpr uint16_t kKinectNoReading = 2047;  // raw value without a measurement
inline constexpr int kKinectWidth = 640;
inline constexpr int kKinectHeight = 480;

struct KinectCalibration {
  CameraIntrinsics depth{kKinectWidth, kKinectHeight, 594.21434211923247, 591.04053696870778,
                         339.30780975300314, 242.73913761751615};
  CameraIntrinsics color{};  // 640 x 480, fx = fy = 525, (319.5, 239.5)
  // Pose of the IR (depth) camera D in the colour camera C: p_C = X_CD p_D.
  Eigen::Isometry3d X_CD = DefaultX_CD();
  double disparity_a = -0.0030711016;  // 1/m per raw unit
  double disparity_b = 3.3309495161;   // 1/m
  double min_depth_m = 0.4;            // nearer surfaces give no reading (FACTS.md)
  double max_depth_m = 8.0;            // farther ones too

  static Eigen::Isometry3d DefaultX_CD();
};

// Metric depth (m) of a raw value; NaN for kKinectNoReading, values outside the calibrated
// law or outside [min_depth_m, max_depth_m].
double KinectDisparityToDepth(const KinectCalibration& c, uint16_t raw);
// The raw value that reads back nearest to z; kKinectNoReading for NaN or out of range.
uint16_t KinectDepthToDisparity(const KinectCalibration& c, double z_m);
// Depth step between neighbouring raw values at depth z: -a z^2 (m); the quantisation.
double KinectDepthStep(const KinectCalibration& c, double z_m);

// Raw disparity in the IR camera (CV_16UC1, depth.width x depth.height) -> metric depth in
// the colour camera (CV_32FC1, color.width x color.height): each IR pixel is back-projected,
// moved into C and splatted to the nearest colour pixel, the nearest surface winning.
// Colour pixels nothing lands on stay NaN. Throws pb::CheckError on a wrong size or type.
cv::Mat RegisterKinectDepthToColor(const KinectCalibration& c, const cv::Mat& raw_disparity);

// The inverse: metric depth seen from the colour camera (CV_32FC1, color size) -> raw
// disparity in the IR camera. Per IR pixel, the depth along its ray is found by a fixed-point
// iteration through the colour image (the baseline is 2.5 cm, so it converges in a few
// steps); rays that hit no reading, leave the colour image or do not converge get
// kKinectNoReading.
cv::Mat KinectDepthToRawDisparity(const KinectCalibration& c, const cv::Mat& depth_color);

}  // namespace pb
