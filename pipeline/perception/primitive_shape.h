// Primitive shape fitting (Kundu et al. 2021, section 2.3, Figs. 6-7): empirical rules on the
// surface segments of one target. A segment is flat when its Taubin radius exceeds r1 and its
// normal variance is below sigma1; flat faces make a box (confirmed by orthogonal adjacent
// faces, or a single face of object size); curved segments make a sphere when their normal
// lines meet in a point, a cylinder when they meet a line.
//
// Input segments come in the camera frame C (surface_segments.h) and should already be
// restricted to the target (RestrictSegments with the GMM mask); the fit is returned in the
// robot base frame B. Units: m. Data problems give shape kUnknown and a reason.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pipeline/robot/grasp_handle.h"
#include "pipeline/perception/surface_segments.h"
#include "pipeline/core/rgbd_frame.h"

namespace pb {

struct PrimitiveParams {
  double flat_min_radius = 0.10;   // m, r1: flat needs a larger Taubin radius
  double flat_max_variance = 0.10; // sigma1: ... and a smaller normal variance (eq. 4, summed)
  // Curved segments: sphere when the RMS distance of the normal lines from their common point
  // is below this fraction of the radius (a cylinder's lines miss any point by ~length/3.5).
  double sphere_max_point_rms = 0.25;
  // Two flat faces are a box's adjacent faces when |n1 . n2| is below this and their points
  // come within box_adjacent_gap of each other.
  double box_max_face_dot = 0.2;
  double box_adjacent_gap = 0.015;  // m
  // A single flat face larger than this (major extent) is not a graspable box (bin wall, floor).
  double box_max_face_extent = 0.30;  // m
  // Plausible radii of curved objects.
  double min_radius = 0.005, max_radius = 0.25;  // m
  // Segments lose about this many pixels at each depth edge (SegmentationParams::
  // edge_margin_px + 1): added back to the measured extents, at the segment's depth.
  double edge_compensation_px = 3.0;
  int max_fit_points = 3000;  // subsample for the normal-line fits
};

enum class SegmentRole {
  kFlat,    // radius > r1 and variance < sigma1
  kCurved,  // radius <= r1 (or no radius and variance >= sigma1)
  kNoise,   // radius > r1 but variance >= sigma1: normals scatter without curving; ignored
};
std::string ToString(SegmentRole role);

struct PrimitiveFit {
  Shape shape = Shape::kUnknown;
  // Pose of the primitive in B. Box: origin at the centre, axes along its edges, x = the
  // normal of the largest visible face (pointing out of the object, towards the camera).
  // Cylinder: origin at the centre of the seen part, z = axis (pointing up in B, else +y,
  // else +x). Sphere: origin at the centre, axes of B.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  // Full sizes along the pose axes (m). Box: 0 along an axis no face spans (a single face
  // gives no depth; its centre then lies on that face). Cylinder: (2r, 2r, seen length).
  // Sphere: (2r, 2r, 2r).
  Eigen::Vector3d extent = Eigen::Vector3d::Zero();
  double radius = 0.0;  // m, cylinder and sphere
  double length = 0.0;  // m, cylinder (the seen part of the axis)
  std::vector<int> segments;      // indices into the input segments that form the shape
  std::vector<int> box_faces;     // box: the face segments (subset of segments), largest first
  int cap_segment = -1;           // cylinder: the flat end cap, if seen
  std::vector<SegmentRole> roles; // per input segment
  // RMS distances (m) of the curved segments' normal lines from their best point and line.
  double point_rms = 0.0, line_rms = 0.0;
  std::string reason;  // why this shape (or why none): rule and the figures that decided it
  bool ok() const { return shape != Shape::kUnknown; }
};

// Applies the rules to the segments (camera frame) of one target seen in `frame`
// (X_BC and intrinsics are used). Empty input or only noise segments give kUnknown + reason.
// Throws pb::CheckError on bad params.
PrimitiveFit FitPrimitive(const std::vector<SurfaceSegment>& segments, const RgbdFrame& frame,
                          const PrimitiveParams& params = {});

SegmentRole ClassifySegment(const SurfaceSegment& segment, const PrimitiveParams& params = {});

// A sphere from its outline: the pixels `mask` (CV_8UC1, non-zero) marks on `frame` whose
// depth puts them within 2 fit.radius of fit's centre (the sphere's own pixels, whatever
// else the mask holds) bound a box; a sphere's outline subtends a cone of half-angle alpha
// about the ray rho through that box's centre, sin alpha = r / d (d the camera-to-centre
// distance), so each of those points p at angle beta < 0.8 alpha from rho gives
// d = |p| / (cos beta - sqrt(sin^2 alpha - sin^2 beta)). The fit's radius and centre become
// d sin alpha and d rho for the median d. Unchanged (false) unless fit is a sphere, the box
// is off the image border and square within 12 % (not cut by a neighbour, a shadow or the
// frame), at least 20 points fall in the cone and the radius is within the params' limits.
bool SphereFromOutline(const cv::Mat& mask, const RgbdFrame& frame, const PrimitiveParams& params,
                       PrimitiveFit& fit);

void ValidateParams(const PrimitiveParams& params);

}  // namespace pb
