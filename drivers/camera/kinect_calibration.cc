#include "drivers/camera/kinect_calibration.h"

#include <cmath>
#include <limits>

#include "pipeline/core/check.h"

namespace pb {

Eigen::Isometry3d KinectCalibration::DefaultX_CD() {
  Eigen::Matrix3d R;
  R << 9.9984628826577793e-01, 1.2635359098409581e-03, -1.7487233004436643e-02,
      -1.4779096108364480e-03, 9.9992385683542895e-01, -1.2251380107679535e-02,
      1.7470421412464927e-02, 1.2275341476520762e-02, 9.9977202419716948e-01;
  // The published matrix is orthonormal to ~1e-8; make it exactly a rotation.
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  X.translation() = Eigen::Vector3d(1.9985242312092553e-02, -7.4423738761617583e-04,
                                    -1.0916736334336222e-02);
  return X;
}

double KinectDisparityToDepth(const KinectCalibration& c, uint16_t raw) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (raw >= kKinectNoReading) return nan;
  const double inv = c.disparity_a * raw + c.disparity_b;
  if (!(inv > 0.0)) return nan;
  const double z = 1.0 / inv;
  if (z < c.min_depth_m || z > c.max_depth_m) return nan;
  return z;
}

uint16_t KinectDepthToDisparity(const KinectCalibration& c, double z) {
  if (!std::isfinite(z) || z < c.min_depth_m || z > c.max_depth_m) return kKinectNoReading;
  const double d = std::round((1.0 / z - c.disparity_b) / c.disparity_a);
  if (!(d >= 0.0 && d < kKinectNoReading)) return kKinectNoReading;
  const auto raw = static_cast<uint16_t>(d);
  // Rounding at the range ends may step outside [min, max]: then there is no reading.
  if (std::isnan(KinectDisparityToDepth(c, raw))) return kKinectNoReading;
  return raw;
}

double KinectDepthStep(const KinectCalibration& c, double z) {
  return std::abs(c.disparity_a) * z * z;
}

cv::Mat RegisterKinectDepthToColor(const KinectCalibration& c, const cv::Mat& raw) {
  PB_CHECK(raw.type() == CV_16UC1 && raw.cols == c.depth.width && raw.rows == c.depth.height,
           "raw disparity must be CV_16UC1 " << c.depth.width << "x" << c.depth.height << ", got type "
                                             << raw.type() << " " << raw.cols << "x" << raw.rows);
  cv::Mat out(c.color.height, c.color.width, CV_32FC1,
              cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  // Depth per raw value, computed once.
  std::vector<double> z_of(kKinectNoReading + 1);
  for (int d = 0; d <= kKinectNoReading; ++d) z_of[d] = KinectDisparityToDepth(c, static_cast<uint16_t>(d));
  for (int v = 0; v < raw.rows; ++v) {
    const auto* row = raw.ptr<uint16_t>(v);
    for (int u = 0; u < raw.cols; ++u) {
      const uint16_t d = std::min<uint16_t>(row[u], kKinectNoReading);
      const double z = z_of[d];
      if (std::isnan(z)) continue;
      const Eigen::Vector3d p_C = c.X_CD * c.depth.Backproject(u, v, z);
      if (!(p_C.z() > 0.0)) continue;
      const Eigen::Vector2d px = c.color.Project(p_C);
      const int iu = static_cast<int>(std::lround(px.x()));
      const int iv = static_cast<int>(std::lround(px.y()));
      if (iu < 0 || iv < 0 || iu >= out.cols || iv >= out.rows) continue;
      float& dst = out.at<float>(iv, iu);
      const auto zc = static_cast<float>(p_C.z());
      if (std::isnan(dst) || zc < dst) dst = zc;
    }
  }
  return out;
}

cv::Mat KinectDepthToRawDisparity(const KinectCalibration& c, const cv::Mat& depth_color) {
  PB_CHECK(depth_color.type() == CV_32FC1 && depth_color.cols == c.color.width &&
               depth_color.rows == c.color.height,
           "colour-frame depth must be CV_32FC1 " << c.color.width << "x" << c.color.height
                                                  << ", got type " << depth_color.type() << " "
                                                  << depth_color.cols << "x" << depth_color.rows);
  const Eigen::Isometry3d X_DC = c.X_CD.inverse();
  cv::Mat raw(c.depth.height, c.depth.width, CV_16UC1, cv::Scalar(kKinectNoReading));
  constexpr int kMaxIterations = 8;
  constexpr double kConverged = 1e-5;  // m
  for (int v = 0; v < raw.rows; ++v) {
    auto* row = raw.ptr<uint16_t>(v);
    for (int u = 0; u < raw.cols; ++u) {
      const Eigen::Vector3d ray_D = c.depth.Backproject(u, v, 1.0);  // z = 1
      double z = 1.0;
      bool ok = false;
      for (int it = 0; it < kMaxIterations; ++it) {
        const Eigen::Vector3d p_C = c.X_CD * (ray_D * z);
        if (!(p_C.z() > 0.0)) break;
        const Eigen::Vector2d px = c.color.Project(p_C);
        const int iu = static_cast<int>(std::lround(px.x()));
        const int iv = static_cast<int>(std::lround(px.y()));
        if (iu < 0 || iv < 0 || iu >= depth_color.cols || iv >= depth_color.rows) break;
        const float zc = depth_color.at<float>(iv, iu);
        if (!std::isfinite(zc) || zc <= 0.0f) break;
        // The surface point on the colour ray through px; at the fixed point it lies on the
        // IR ray too.
        const Eigen::Vector3d surface_C = p_C * (static_cast<double>(zc) / p_C.z());
        const double z_new = (X_DC * surface_C).z();
        if (std::abs(z_new - z) < kConverged) {
          z = z_new;
          ok = true;
          break;
        }
        z = z_new;
      }
      if (ok) row[u] = KinectDepthToDisparity(c, z);
    }
  }
  return raw;
}

}  // namespace pb
