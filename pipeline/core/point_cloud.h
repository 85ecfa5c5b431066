// Point clouds from RGB-D frames: the bridge from the depth image to PCL-based geometry
// (segmentation, shape fitting, grasp planning).
//
// Units are metres. The cloud is organised: point (u, v) sits at cloud->at(u, v), so image
// neighbourhoods stay usable downstream.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "pipeline/core/rgbd_frame.h"

namespace pb {

// Which frame the points of a cloud are expressed in.
enum class CloudFrame {
  kCamera,  // C: the optical frame of the camera
  kBase,    // B: the robot base frame, via frame.X_BC
};

// Organised XYZRGB cloud (width x height = image size, is_dense = false): point (u, v) is the
// back-projection of depth(v, u) with colour rgb(v, u); NaN xyz where depth is NaN or <= 0
// (the colour is still filled in). kBase applies frame.X_BC. Throws pb::InputError if depth
// is not CV_32FC1, rgb is not CV_8UC3 or their sizes disagree with the intrinsics.
pcl::PointCloud<pcl::PointXYZRGB>::Ptr ToOrganizedCloud(const RgbdFrame& frame, CloudFrame which);

}  // namespace pb
