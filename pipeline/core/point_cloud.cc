#include "pipeline/core/point_cloud.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "pipeline/core/check.h"

namespace pb {

namespace {

std::string SizeText(const cv::Mat& m) {
  std::ostringstream os;
  os << m.cols << "x" << m.rows;
  return os.str();
}

void CheckFrame(const RgbdFrame& frame) {
  const CameraIntrinsics& k = frame.intrinsics;
  std::ostringstream err;
  if (frame.depth.type() != CV_32FC1) {
    err << "depth must be CV_32FC1 (metres), got type " << cv::typeToString(frame.depth.type());
  } else if (frame.rgb.type() != CV_8UC3) {
    err << "rgb must be CV_8UC3, got type " << cv::typeToString(frame.rgb.type());
  } else if (frame.depth.cols != k.width || frame.depth.rows != k.height) {
    err << "depth is " << SizeText(frame.depth) << " but the intrinsics say " << k.width << "x"
        << k.height;
  } else if (frame.rgb.cols != k.width || frame.rgb.rows != k.height) {
    err << "rgb is " << SizeText(frame.rgb) << " but the intrinsics say " << k.width << "x"
        << k.height;
  } else if (!(k.fx > 0.0) || !(k.fy > 0.0)) {
    err << "focal lengths must be positive, got fx = " << k.fx << ", fy = " << k.fy;
  } else {
    return;
  }
  const std::string name = frame.camera_name.empty() ? "" : " '" + frame.camera_name + "'";
  throw InputError("ToOrganizedCloud: frame" + name + ": " + err.str());
}

}  // namespace

pcl::PointCloud<pcl::PointXYZRGB>::Ptr ToOrganizedCloud(const RgbdFrame& frame,
                                                        CloudFrame which) {
  CheckFrame(frame);
  const CameraIntrinsics& k = frame.intrinsics;
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZRGB>>(
      static_cast<std::uint32_t>(k.width), static_cast<std::uint32_t>(k.height));
  cloud->is_dense = false;
  const bool to_base = which == CloudFrame::kBase;
  // O is the output frame: C itself, or B.
  // Identity for kCamera, so both frames share one loop.
  const Eigen::Isometry3d X_OC = to_base ? frame.X_BC : Eigen::Isometry3d::Identity();
  const float nan = std::numeric_limits<float>::quiet_NaN();

  for (int v = 0; v < k.height; ++v) {
    const float* depth_row = frame.depth.ptr<float>(v);
    const cv::Vec3b* rgb_row = frame.rgb.ptr<cv::Vec3b>(v);
    const double y_over_z = (v - k.cy) / k.fy;
    for (int u = 0; u < k.width; ++u) {
      pcl::PointXYZRGB& p = (*cloud)(static_cast<std::size_t>(u), static_cast<std::size_t>(v));
      p.r = rgb_row[u][0];
      p.g = rgb_row[u][1];
      p.b = rgb_row[u][2];
      const double z = depth_row[u];
      // !(z > 0) also catches NaN.
      if (!(z > 0.0) || !std::isfinite(z)) {
        p.x = p.y = p.z = nan;
        continue;
      }
      const Eigen::Vector3d p_CP((u - k.cx) / k.fx * z, y_over_z * z, z);
      const Eigen::Vector3d p_OP = X_OC * p_CP;
      p.x = static_cast<float>(p_OP.x());
      p.y = static_cast<float>(p_OP.y());
      p.z = static_cast<float>(p_OP.z());
    }
  }
  return cloud;
}

}  // namespace pb
