// Per-pixel "depth curvature" (1/m) for the colour + curvature GMM of Kundu et al. 2021,
// section 2.2.2: the maximum principal curvature of the surface around each pixel.
//
// Cheaper equivalent of a local quadric fit per pixel: the normals are already a local
// least-squares plane fit (integral-image covariance method, see surface_segments.h), so the
// second-order term is taken from how they turn. With p and n the point and normal
// window_px / 2 pixels away along u and along v (on the side where the normal turns less, so
// a box edge does not count on the face next to it), the shape operator S (dn = S dp in the
// tangent plane) is solved from the two difference pairs, symmetrised, and its largest
// |eigenvalue| is the curvature. Where only one direction has valid neighbours the
// normal curvature |dn| / |dp| along it is used. Hand-written (a few dozen flops per pixel).
#pragma once

#include <opencv2/core.hpp>

#include "pipeline/perception/surface_segments.h"
#include "pipeline/core/rgbd_frame.h"

namespace pb {

// CV_32FC1 of the frame's size: curvature (1/m) at the pixels of `box` (clipped to the frame)
// that have a normal and valid neighbours, NaN everywhere else (an empty or depth-less box
// gives an all-NaN image). window_px: odd or even, 3..31 (else pb::CheckError). Neighbours
// across a depth jump (more than max_jump_per_m * depth per pixel) are not used.
cv::Mat DepthCurvatureImage(const RgbdFrame& frame, const cv::Rect& box, int window_px = 15);

// The same from normals already computed for the box (no second normal estimation).
cv::Mat DepthCurvatureImage(const OrganizedGeometry& geometry, int window_px = 15,
                            double max_jump_per_m = 0.015);

}  // namespace pb
