// Taubin quadric fitting (G. Taubin, "Estimation of planar curves, surfaces and nonplanar
// space curves defined by implicit equations", PAMI 1991) and the curvature attribute of
// Kundu et al. 2021, section 2.3.1: fit one quadric to a segment, evaluate the maximum
// principal curvature at sampled points, radius of curvature = 1 / median curvature.
//
// Units: metres in, 1/m curvature out. Hand-written (Eigen does the linear algebra): neither
// PCL nor OpenCV has a general implicit quadric fit.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace pb {

// Implicit quadric F(y) = y^T A y + b^T y + c = 0 in normalised coordinates
// y = (x - centre) / scale, where x are the metric input coordinates.
struct TaubinQuadric {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double c = 0.0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // m
  double scale = 1.0;                                // m
  double eigenvalue = 0.0;  // Taubin's objective at the solution (mean squared normalised residual)

  double Value(const Eigen::Vector3d& x) const;  // F at metric point x (normalised units)
  // Moves x onto the surface along the gradient (a few Newton steps), metric in and out.
  Eigen::Vector3d Project(const Eigen::Vector3d& x) const;
  // Principal curvatures (1/m, signs dropped, larger first) at the surface point nearest x.
  Eigen::Vector2d PrincipalCurvatures(const Eigen::Vector3d& x) const;
};

struct TaubinFitResult {
  TaubinQuadric quadric;
  std::string reason;  // why there is no fit (empty when there is)
  bool ok() const { return reason.empty(); }
};

// Fits a quadric to points (>= 9, not collinear or coincident): centres them, scales them to
// unit RMS distance, and solves Taubin's generalised eigenproblem M a = lambda N a for the
// smallest lambda. Uses at most max_points of them (evenly strided).
TaubinFitResult FitTaubinQuadric(const std::vector<Eigen::Vector3f>& points,
                                 int max_points = 1500);
TaubinFitResult FitTaubinQuadric(const std::vector<Eigen::Vector3d>& points,
                                 int max_points = 1500);

struct SegmentCurvature {
  double median_max_curvature = 0.0;  // 1/m, median over the samples of max |k1|, |k2|
  double median_min_curvature = 0.0;  // 1/m, median of the smaller principal curvature
  double radius = 0.0;                // m, 1 / median_max_curvature (+inf when that is 0)
  int samples = 0;
  std::string reason;  // why there is no estimate (empty when there is)
  bool ok() const { return reason.empty(); }
};

// The paper's curvature attribute: Taubin fit, then the principal curvatures at `samples`
// points spread evenly over the segment (deterministic stride, no RNG).
SegmentCurvature EstimateSegmentCurvature(const std::vector<Eigen::Vector3f>& points,
                                          int max_fit_points = 1500, int samples = 101);

}  // namespace pb
