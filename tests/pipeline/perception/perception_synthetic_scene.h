// Synthetic RGB-D frames for the perception tests and benchmarks: analytic boxes, cylinders,
// spheres and planes ray-cast into a pinhole camera, with seeded Gaussian depth noise and an
// instance mask (the ideal "GMM" target mask). Base frame B: x into the bin, y left, z up.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "pipeline/core/rgbd_frame.h"

namespace pb::testing {

struct SynthShape {
  enum Kind { kBox, kCylinder, kSphere, kPlane } kind = kBox;
  Eigen::Isometry3d X_BS = Eigen::Isometry3d::Identity();  // shape frame (cylinder axis = z)
  Eigen::Vector3d half = Eigen::Vector3d::Constant(0.03);    // box half extents
  double radius = 0.03;                                      // cylinder, sphere
  double half_length = 0.05;                                 // cylinder
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();         // plane (point = X_BS origin)
  cv::Vec3b colour{200, 60, 40};
};

inline SynthShape SynthBox(const Eigen::Vector3d& centre, const Eigen::Vector3d& size,
                           double yaw = 0.0) {
  SynthShape s;
  s.kind = SynthShape::kBox;
  s.X_BS = Eigen::Translation3d(centre) * Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ());
  s.half = size / 2;
  return s;
}
inline SynthShape SynthCylinder(const Eigen::Vector3d& centre, const Eigen::Vector3d& axis,
                                double radius, double length) {
  SynthShape s;
  s.kind = SynthShape::kCylinder;
  s.X_BS = Eigen::Translation3d(centre) *
           Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis.normalized());
  s.radius = radius;
  s.half_length = length / 2;
  s.colour = {40, 160, 60};
  return s;
}
inline SynthShape SynthSphere(const Eigen::Vector3d& centre, double radius) {
  SynthShape s;
  s.kind = SynthShape::kSphere;
  s.X_BS = Eigen::Isometry3d(Eigen::Translation3d(centre));
  s.radius = radius;
  s.colour = {50, 60, 200};
  return s;
}
inline SynthShape SynthPlane(const Eigen::Vector3d& point, const Eigen::Vector3d& normal) {
  SynthShape s;
  s.kind = SynthShape::kPlane;
  s.X_BS = Eigen::Isometry3d(Eigen::Translation3d(point));
  s.normal = normal.normalized();
  s.colour = {150, 150, 150};
  return s;
}

// Smallest ray parameter t > 0 of o + t d hitting the shape (d in B), or +inf.
inline double RayHit(const SynthShape& s, const Eigen::Vector3d& o_B, const Eigen::Vector3d& d_B) {
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::Isometry3d X_SB = s.X_BS.inverse();
  const Eigen::Vector3d o = X_SB * o_B, d = X_SB.linear() * d_B;
  switch (s.kind) {
    case SynthShape::kPlane: {
      const double den = d.dot(s.normal);
      if (std::abs(den) < 1e-12) return inf;
      const double t = -o.dot(s.normal) / den;
      return t > 0 ? t : inf;
    }
    case SynthShape::kSphere: {
      const double b = o.dot(d), a = d.squaredNorm(), c = o.squaredNorm() - s.radius * s.radius;
      const double disc = b * b - a * c;
      if (disc < 0) return inf;
      const double t = (-b - std::sqrt(disc)) / a;
      return t > 0 ? t : inf;
    }
    case SynthShape::kBox: {
      double t0 = -inf, t1 = inf;
      for (int i = 0; i < 3; ++i) {
        if (std::abs(d(i)) < 1e-12) {
          if (std::abs(o(i)) > s.half(i)) return inf;
          continue;
        }
        double ta = (-s.half(i) - o(i)) / d(i), tb = (s.half(i) - o(i)) / d(i);
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
      }
      return (t0 <= t1 && t0 > 0) ? t0 : inf;
    }
    case SynthShape::kCylinder: {
      double best = inf;
      const double a = d.x() * d.x() + d.y() * d.y();
      if (a > 1e-12) {
        const double b = o.x() * d.x() + o.y() * d.y();
        const double c = o.x() * o.x() + o.y() * o.y() - s.radius * s.radius;
        const double disc = b * b - a * c;
        if (disc >= 0) {
          const double t = (-b - std::sqrt(disc)) / a;
          if (t > 0 && std::abs(o.z() + t * d.z()) <= s.half_length) best = t;
        }
      }
      if (std::abs(d.z()) > 1e-12) {
        for (double zc : {-s.half_length, s.half_length}) {
          const double t = (zc - o.z()) / d.z();
          const Eigen::Vector3d p = o + t * d;
          if (t > 0 && p.x() * p.x() + p.y() * p.y() <= s.radius * s.radius) best = std::min(best, t);
        }
      }
      return best;
    }
  }
  return inf;
}

// Camera at distance `dist` from `target`, looking at it from the front (-x) and above at
// `elevation` rad, as the wrist camera looks into a shelf bin.
inline Eigen::Isometry3d LookAtCamera(const Eigen::Vector3d& target, double dist = 0.65,
                                      double elevation = 0.55, double azimuth = 0.0) {
  const Eigen::Vector3d back(-std::cos(elevation) * std::cos(azimuth),
                             -std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  const Eigen::Vector3d eye = target + dist * back;
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = x;
  X.linear().col(1) = y;
  X.linear().col(2) = z;
  X.translation() = eye;
  return X;
}

// Ray-casts the shapes (instance k + 1 = shapes[k]) into a 640x480 Kinect-like frame. Depth
// noise: Gaussian with sigma_m, seeded. Pixels that hit nothing or lie beyond max_range are NaN.
inline RgbdFrame RenderSynthetic(const std::vector<SynthShape>& shapes,
                                 const Eigen::Isometry3d& X_BC, double sigma_m = 0.0,
                                 std::uint64_t seed = 1, double max_range = 3.0) {
  RgbdFrame f;
  f.X_BC = X_BC;
  f.camera_name = "synthetic";
  const CameraIntrinsics& k = f.intrinsics;
  f.rgb = cv::Mat(k.height, k.width, CV_8UC3, cv::Scalar(0, 0, 0));
  f.depth = cv::Mat(k.height, k.width, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  f.instance_mask = cv::Mat(k.height, k.width, CV_16UC1, cv::Scalar(0));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const Eigen::Vector3d o = X_BC.translation();
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      // Unnormalised ray with z_C = 1, so t is the depth along the optical axis.
      const Eigen::Vector3d d_C((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
      const Eigen::Vector3d d_B = X_BC.linear() * d_C;
      double best = std::numeric_limits<double>::infinity();
      int hit = -1;
      for (std::size_t i = 0; i < shapes.size(); ++i) {
        const double t = RayHit(shapes[i], o, d_B);
        if (t < best) {
          best = t;
          hit = static_cast<int>(i);
        }
      }
      const double n = noise(rng);
      if (hit < 0 || best > max_range) continue;
      f.depth.at<float>(v, u) = static_cast<float>(best + sigma_m * n);
      f.rgb.at<cv::Vec3b>(v, u) = shapes[static_cast<std::size_t>(hit)].colour;
      f.instance_mask.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(hit + 1);
    }
  }
  return f;
}

// CV_8UC1 mask of the pixels of instance id (1-based shape index).
inline cv::Mat InstanceMask(const RgbdFrame& f, int id) {
  cv::Mat m = (f.instance_mask == id);
  return m;
}

// Bounding box of an instance in the image, grown by pad px.
inline cv::Rect InstanceBox(const RgbdFrame& f, int id, int pad = 4) {
  int x0 = f.depth.cols, y0 = f.depth.rows, x1 = -1, y1 = -1;
  for (int v = 0; v < f.depth.rows; ++v)
    for (int u = 0; u < f.depth.cols; ++u)
      if (f.instance_mask.at<std::uint16_t>(v, u) == id) {
        x0 = std::min(x0, u);
        y0 = std::min(y0, v);
        x1 = std::max(x1, u);
        y1 = std::max(y1, v);
      }
  if (x1 < 0) return {};
  return cv::Rect(x0 - pad, y0 - pad, x1 - x0 + 1 + 2 * pad, y1 - y0 + 1 + 2 * pad) &
         cv::Rect(0, 0, f.depth.cols, f.depth.rows);
}

}  // namespace pb::testing
