// Surface extraction, geometric half (Kundu et al. 2021, section 2.2.1): organised points and
// normals of an RGB-D frame inside a detector box, region growing on the angle between
// neighbouring normals, merging of neighbouring patches whose mean normals agree, and the
// per-segment attributes the shape rules need (centroid, mean normal, PCA axes and extents,
// normal variance of eq. 4, Taubin radius of curvature).
//
// Frames and units: everything here is in the camera optical frame C of the RgbdFrame, in
// metres, float for the per-pixel data. Pixel indices are frame-wide: v * width + u.
// Data problems (an empty box, no valid depth, too few points) are reported in `reason`
// strings, never thrown; bad parameters throw pb::CheckError.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <limits>
#include <string>
#include <vector>

#include "pipeline/core/rgbd_frame.h"

namespace pb {

struct NormalParams {
  // pcl::IntegralImageNormalEstimation method: the covariance method (a plane fit per
  // window, also gives the surface variation that SegmentationParams uses) or the faster
  // average 3D gradient (a cross product of smoothed gradients; surface variation then unknown).
  enum class Method { kCovariance, kAverage3dGradient } method = Method::kCovariance;
  // Side of the square integral-image window (px) over which each normal is averaged
  // (pcl::IntegralImageNormalEstimation, covariance method). Larger: smoother, blunter edges.
  int window_px = 7;
  // Pixels whose depth changes by more than this fraction of the depth towards a neighbour
  // are depth edges; normal windows do not reach across them.
  double max_depth_change_factor = 0.02;
  // Extra pixels around the box that get points and normals, so box-border pixels have
  // full windows.
  int margin_px = 8;
};

// Organised points and normals of the pixels of `roi` (the box clipped to the frame, grown by
// NormalParams::margin_px). Entry (u, v) of the frame sits at index
// (v - roi.y) * roi.width + (u - roi.x) of both clouds. NaN xyz where the depth is NaN,
// <= 0 or not finite; NaN normal where it could not be estimated. Normals are unit length
// and point towards the camera.
struct OrganizedGeometry {
  cv::Rect box;   // the requested box clipped to the frame (may be empty)
  cv::Rect roi;   // box grown by the margin, clipped to the frame
  int frame_width = 0, frame_height = 0;
  pcl::PointCloud<pcl::PointXYZ>::Ptr points;   // roi.width x roi.height, camera frame C
  pcl::PointCloud<pcl::Normal>::Ptr normals;    // same layout
  int valid_points_in_box = 0;   // pixels of `box` with a point
  int valid_normals_in_box = 0;  // pixels of `box` with a point and a normal
  std::string reason;            // why there is nothing usable (empty when there is)

  bool ok() const { return reason.empty(); }
  // Index into points/normals of frame pixel (u, v), which must lie inside roi.
  int Index(int u, int v) const { return (v - roi.y) * roi.width + (u - roi.x); }
  bool HasNormal(int u, int v) const;
};

// Points and normals of `box` (any rectangle; the part outside the frame is ignored).
// Throws pb::InputError on a malformed frame (types and sizes as in ToOrganizedCloud) and
// pb::CheckError on bad params. An empty or depth-less box gives reason != "".
OrganizedGeometry ComputeOrganizedGeometry(const RgbdFrame& frame, const cv::Rect& box,
                                           const NormalParams& params = {});

struct SegmentationParams {
  // Region growing: 4-neighbours join when their normals differ by less than this angle and
  // their points are closer than max_jump_per_m * depth (m per m of depth).
  double neighbour_angle_deg = 9.0;
  double max_jump_per_m = 0.015;
  // Pixels whose normal window is far from planar (PCL's surface variation
  // lambda0 / (lambda0 + lambda1 + lambda2) above this: face edges, silhouettes) join nothing.
  // Flat faces under Kinect noise at 0.65 m sit below 0.08.
  double max_surface_variation = 0.12;
  // Pixels within this many pixels of a depth edge (a jump as above, or a pixel without
  // depth) join nothing: their normal windows are truncated and noisy.
  int edge_margin_px = 2;
  // Merging: neighbouring patches join when the dot product of their mean normals exceeds
  // this (cos 15 deg).
  double merge_min_dot = 0.966;
  // Segments with fewer pixels are dropped (after merging and after restricting to a mask).
  int min_segment_points = 120;
  // Region-growing patches smaller than this (noise, blurred edges) are discarded before merging.
  int min_patch_points = 8;
  // Taubin fit per segment (0 = skip it; radius_of_curvature then stays NaN).
  int taubin_max_fit_points = 1500;
  int taubin_curvature_samples = 101;
};

// One surface segment. Axes are unit vectors in C; extents are full spans (m) of the points
// along them (0.5 % and 99.5 % quantiles, so single stray pixels do not count).
struct SurfaceSegment {
  int id = 0;                           // index in the vector it came in
  std::vector<int> pixels;              // frame-wide pixel indices v * width + u
  std::vector<Eigen::Vector3f> points;  // camera frame C, same order as pixels
  std::vector<Eigen::Vector3f> normals; // unit, towards the camera
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   // mean normal, unit, towards the camera
  // PCA of the points projected into the plane orthogonal to `normal`.
  Eigen::Vector3d major_axis = Eigen::Vector3d::UnitX();
  Eigen::Vector3d minor_axis = Eigen::Vector3d::UnitY();
  double major_extent = 0.0, minor_extent = 0.0;  // m
  double depth_extent = 0.0;  // m, span of the points along `normal`
  // Eq. 4 summed over the three components: E(|n|^2) - |E(n)|^2 = 1 - |mean of n|^2.
  double normal_variance = 0.0;
  // Taubin radius of curvature (m): 1 / median of the maximum principal curvature; +inf for a
  // plane, NaN when the fit was skipped or failed (curvature_reason says why).
  double radius_of_curvature = std::numeric_limits<double>::quiet_NaN();
  std::string curvature_reason;
  int size() const { return static_cast<int>(pixels.size()); }
};

struct SegmentationResult {
  std::vector<SurfaceSegment> segments;  // largest first
  int patches_before_merge = 0;          // region-growing patches of >= min_patch_points
  std::string reason;                    // why there are no segments (empty when there are)
  bool ok() const { return reason.empty(); }
};

// Region growing + merging inside geometry.box (needs the OrganizedGeometry of the frame).
SegmentationResult SegmentSurfaces(const OrganizedGeometry& geometry,
                                   const SegmentationParams& params = {});

// Convenience: ComputeOrganizedGeometry + SegmentSurfaces.
SegmentationResult SegmentSurfaces(const RgbdFrame& frame, const cv::Rect& box,
                                   const NormalParams& normal_params = {},
                                   const SegmentationParams& params = {});

// Keeps only the pixels of each segment where keep_mask (CV_8UC1, frame-sized) is non-zero,
// drops segments left with fewer than params.min_segment_points and recomputes the
// attributes of the rest (ids renumbered, largest first). An empty keep_mask keeps all.
// Throws pb::CheckError if the mask has the wrong type or size for frame_width x height.
SegmentationResult RestrictSegments(const SegmentationResult& segments, const cv::Mat& keep_mask,
                                    int frame_width, int frame_height,
                                    const SegmentationParams& params = {});

// (Re)computes centroid, normal, axes, extents, variance and Taubin radius of a segment from
// its points and normals (which must have the same, non-zero length).
void DescribeSegment(SurfaceSegment& segment, const SegmentationParams& params = {});

// Checks params; throws pb::CheckError naming the bad field.
void ValidateParams(const NormalParams& params);
void ValidateParams(const SegmentationParams& params);

}  // namespace pb
