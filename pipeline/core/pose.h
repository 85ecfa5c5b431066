// Small pose helpers shared by the pipeline and the backends (Eigen, SI units).
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "pipeline/core/config.h"

namespace pb {

// Rotation from roll-pitch-yaw (rad): R = Rz(yaw) Ry(pitch) Rx(roll).
inline Eigen::Matrix3d RotationFromRpy(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// Roll-pitch-yaw (rad) of a rotation, inverse of RotationFromRpy away from pitch = +-pi/2.
inline Eigen::Vector3d RpyFromRotation(const Eigen::Matrix3d& R) {
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  return {roll, pitch, yaw};
}

inline Eigen::Isometry3d MakeIsometry(const Eigen::Vector3d& p, const Eigen::Matrix3d& R) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R;
  X.translation() = p;
  return X;
}

// A rigid pose in a config file: position (m) and roll-pitch-yaw (rad, applied as
// Rz(yaw) Ry(pitch) Rx(roll)).
struct PoseConfig {
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d rpy = Eigen::Vector3d::Zero();  // rad
  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("xyz", xyz);
    v("rpy", rpy, Between(-10.0, 10.0));
  }
  Eigen::Isometry3d ToIsometry() const { return MakeIsometry(xyz, RotationFromRpy(rpy)); }
};

}  // namespace pb
