// Shape matching of the grasp-refinement paper (Hong et al., "Plug-and-play shape matching
// module", section IV.D): a partial point cloud is fitted with a box, a cylinder and a sphere,
// each by minimising the mean Huber loss (eq. 3-4) of its point-to-surface residuals with
// Ceres (sphere eq. 5; cylinder eq. 6-7, here with end caps: the signed distance to a finite
// cylinder, since the caps a camera sees are part of the object; box: the signed distance to
// the box surface); the primitive
// with the lowest mean robust error wins (model selection, IV.D.3); when every error exceeds
// tau_robust the cloud is a non-primitive. The covariance descriptor (eq. 1-2) classifies
// planar patches (P / S > tau_plane), which only a box explains.
//
// A single view does not see an object's back: a box's extent along an unseen axis is
// undetermined, so a weak prior on the box's half extents (and the cylinder's half length)
// picks the smallest primitive that holds the points (not in the paper, which does not say
// how it resolves this). Radii are bounded.
//
// Frames and units: any Cartesian frame, metres; `view_dir` is the direction from the camera
// to the points in that frame. Data problems are reasons; bad parameters throw CheckError.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "pipeline/robot/grasp_handle.h"

namespace pb {

struct PrimitiveFitParams {
  double huber_delta = 0.003;   // m: delta of eq. 4 (the paper's "universal threshold"; chosen
                                // near the Kinect's noise at 0.7 m)
  double min_radius = 0.005;    // m: bounds of the sphere and cylinder radii
  double max_radius = 0.15;     // m
  double max_half_extent = 0.3; // m: bound of a box's half extents
  double box_size_prior = 0.02; // weight of the residual prior * half extent (per axis)
  double plane_ratio = 25.0;    // tau_plane of eq. 2's P / S
  // tau_robust: the mean Huber loss (m^2) above which no primitive explains the cloud;
  // 2 delta^2 is the loss of residuals of about 2 delta.
  double max_robust_error = 1.8e-5;
  int max_points = 600;         // fitted on at most this many (evenly strided)
  int max_iterations = 60;      // Ceres iterations per fit
};
void ValidateParams(const PrimitiveFitParams& params);

// One fitted primitive.
struct FittedPrimitive {
  Shape shape = Shape::kUnknown;
  // The volume centroid: box, sphere and (finite) cylinder centre.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  // box: edge directions (columns)
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();  // box, m
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();     // cylinder, unit
  double radius = 0.0;   // m, cylinder and sphere
  double length = 0.0;   // m, cylinder: length between the caps
  double robust_error = 0.0;  // mean Huber loss of eq. 3 at the solution (m^2)
  bool converged = false;
  std::string reason;    // why the fit failed (empty when it did not)

  // The object's span (m) along unit direction d through the centroid.
  double SpanAlong(const Eigen::Vector3d& d) const;
  // Half of the largest extent (m): the length scale for rescoring.
  double Size() const;
};

struct ShapeMatch {
  FittedPrimitive best;                  // shape kUnknown when none explains the cloud
  std::vector<FittedPrimitive> fits;     // every primitive tried (box, cylinder, sphere)
  double planarity = 0.0, sphericity = 0.0;  // eq. 2
  bool planar = false;
  std::string reason;                    // why there is no primitive (empty when there is)
  bool ok() const { return best.shape != Shape::kUnknown; }
};

// Fits the three primitives to the points (and their unit normals, same length, pointing
// towards the camera; used for the initial guesses) and selects one.
ShapeMatch MatchPrimitive(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<Eigen::Vector3d>& normals, const Eigen::Vector3d& view_dir,
                          const PrimitiveFitParams& params = {});

// The single fits (exposed for tests).
FittedPrimitive FitSphere(const std::vector<Eigen::Vector3d>& points, const PrimitiveFitParams& params = {});
FittedPrimitive FitCylinder(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<Eigen::Vector3d>& normals, const PrimitiveFitParams& params = {});
FittedPrimitive FitBox(const std::vector<Eigen::Vector3d>& points, const std::vector<Eigen::Vector3d>& normals,
                       const Eigen::Vector3d& view_dir, const PrimitiveFitParams& params = {});

// The paper's Huber loss rho(e) of eq. 4.
double HuberRho(double e, double delta);

}  // namespace pb
