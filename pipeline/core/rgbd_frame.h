// The RGB-D frame every camera backend produces and every perception stage consumes.
//
// Conventions: SI units; the camera frame C is the optical frame of OpenCV and ROS
// (x right, y down, z forward along the optical axis); X_BC is the pose of C in the robot
// base frame B. Pixel (u, v) = (column, row) with (0, 0) the centre of the top-left pixel.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <string>

namespace pb {

// Pinhole intrinsics in pixels (no distortion: the simulator renders an ideal pinhole).
struct CameraIntrinsics {
  int width = 640;    // px
  int height = 480;   // px
  double fx = 525.0;  // px
  double fy = 525.0;  // px
  double cx = 319.5;  // px
  double cy = 239.5;  // px

  // Pixel coordinates of a point in the camera frame (z > 0).
  Eigen::Vector2d Project(const Eigen::Vector3d& p_C) const {
    return {fx * p_C.x() / p_C.z() + cx, fy * p_C.y() / p_C.z() + cy};
  }
  // The point at depth z (m, along the optical axis) seen at pixel (u, v).
  Eigen::Vector3d Backproject(double u, double v, double z) const {
    return {(u - cx) / fx * z, (v - cy) / fy * z, z};
  }
};

struct RgbdFrame {
  cv::Mat rgb;    // CV_8UC3, channels in R, G, B order, height x width
  cv::Mat depth;  // CV_32FC1, metres along the optical axis; NaN where there is no reading
  // CV_16UC1 object instance per pixel: 0 = no object (cell, robot, background),
  // k = object k - 1 of the scene. Only the simulator fills it; empty on real cameras.
  cv::Mat instance_mask;
  CameraIntrinsics intrinsics;
  Eigen::Isometry3d X_BC = Eigen::Isometry3d::Identity();  // camera pose in the base frame
  std::string camera_name;
  double stamp = 0.0;  // s, simulated or wall time of the capture
};

}  // namespace pb
