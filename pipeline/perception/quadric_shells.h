// Handle-like grasp affordances (ten Pas and Platt's localisation, as used by the mobile
// picking paper, section 3.3, steps 1-5): a Taubin quadric fitted to a local neighbourhood
// gives the surface normal and the principal curvature directions at the sample (step 3,
// eigenvectors of (I - N N^T) grad N); the axis of a cylindrical shell is the direction of
// minor principal curvature; the neighbourhood projected onto the plane orthogonal to the
// axis gets a circle fit (step 4); a linear search over the inner radius looks for a gap
// between the inner and the outer cylinder that the fingers fit in (step 5: the gap holds no
// points, the inner diameter stays below the hand's aperture). Here the gap is tested in the
// two sectors the fingers of a two-finger gripper pass through, for approach directions
// turned about the axis, and a gap only counts where the camera saw through it (occlusion
// test). Handles are sets of shells with aligned axes and similar radii.
//
// Frames and units: camera optical frame C, metres, radians. Hand-written: principal
// directions of the quadric, the circle fit, the gap search, the occlusion test and the
// grouping; no Debian library provides them (PCL has no cylindrical-shell search).
#pragma once

#include <Eigen/Core>
#include <random>
#include <string>
#include <vector>

#include "pipeline/perception/taubin.h"
#include "pipeline/core/rgbd_frame.h"

namespace pb {

// Normal and principal curvatures of a quadric at the surface point nearest x.
struct QuadricCurvatureFrame {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   // on the surface, m
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ(); // unit, grad F / |grad F| (sign arbitrary)
  double k_major = 0.0, k_minor = 0.0;               // |principal curvature|, 1/m, major >= minor
  Eigen::Vector3d dir_major = Eigen::Vector3d::UnitX();  // unit, tangent
  Eigen::Vector3d dir_minor = Eigen::Vector3d::UnitY();  // unit, tangent: the shell axis
  bool ok = false;  // false where the gradient vanishes
};
QuadricCurvatureFrame CurvatureFrame(const TaubinQuadric& quadric, const Eigen::Vector3d& x);

// Geometric least-squares circle through 2-D points (algebraic Kasa fit, then Gauss-Newton).
struct CircleFit {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double radius = 0.0;
  double rms = 0.0;  // RMS of |p - centre| - radius
  std::string reason;  // why there is none (too few, collinear, diverged)
  bool ok() const { return reason.empty(); }
};
CircleFit FitCircle(const std::vector<Eigen::Vector2d>& points);

struct ShellParams {
  // Step 1: neighbourhoods sampled uniformly over the valid pixels of the box.
  int samples = 400;                 // neighbourhoods per plan (chosen; ten Pas used thousands)
  double neighbourhood_radius = 0.03;  // m, ball around each sample (chosen for 2-5 cm radii)
  int min_neighbourhood_points = 25;
  int max_fit_points = 250;          // Taubin fit on at most this many (evenly strided)
  int pixel_stride = 2;              // px between neighbourhood pixels
  // Step 3: a curved surface, not a plane: the major curvature must exceed this (chosen);
  // with min_curvature_ratio > 1 it must also be that many times the minor one (a sphere's
  // are equal). 1 keeps the paper's rule, which takes any surface's minor direction.
  double min_major_curvature = 5.0;  // 1/m (radius 0.2 m)
  double min_curvature_ratio = 1.0;
  // Step 4: circle fit of the neighbourhood in the plane orthogonal to the axis.
  double max_circle_rms = 0.004;     // m (Kinect v1 noise at 0.6-0.9 m is 1.5-3 mm)
  double min_radius = 0.008;         // m
  // Step 5: the gap. Inner radius searched from radius + gap_start_rms x rms in steps of
  // gap_search_step; the inner diameter must stay below D - 2 width_margin (the aperture
  // rule of step 5, with the margin that gmm_handles also keeps).
  double width_margin = 0.01;        // m per side
  double gap_start_rms = 2.5;
  double gap_search_step = 0.002;    // m
  // Radial width of the gap: the finger thickness h plus this clearance on each side.
  double gap_clearance = 0.003;      // m
  // Half the angular sector a finger occupies about its side of the section (rad), and half
  // the shell's height along the axis beyond the finger's half width (m).
  double finger_sector = 0.5;        // rad
  double height_clearance = 0.003;   // m
  // Approach directions orthogonal to the axis, turned from the camera's side by up to
  // max_approach_turn in steps of approach_turn_step (rad); approaches rising more steeply
  // than max_upward_approach (z of the unit approach in B) are not tried.
  double max_approach_turn = 1.05;   // rad (60 deg)
  double approach_turn_step = 0.35;  // rad (20 deg)
  double max_upward_approach = 0.3;
  // Occlusion: sample points of the finger gaps must be seen through (the depth at their
  // pixel at most occlusion_tolerance in front of them, or behind them) in at least this
  // fraction; a pixel without depth counts as unseen.
  double occlusion_tolerance = 0.01;  // m
  double min_observed_fraction = 0.6;
  // Handles: shells whose axes differ by less than align_angle, whose centres lie within
  // align_distance of each other's axis line and whose radii differ by less than
  // align_radius form one handle; at least min_shells of them.
  double align_angle = 0.35;         // rad (20 deg)
  double align_distance = 0.01;      // m
  double align_radius = 0.01;        // m
  int min_shells = 3;
};
void ValidateParams(const ShellParams& params);

struct CylindricalShell {
  Eigen::Vector3d sample = Eigen::Vector3d::Zero();  // the sampled point, C
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // on the axis, in the sample's section, C
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();   // unit, C
  double radius = 0.0;        // m, fitted circle
  double inner_radius = 0.0;  // m, where the gap begins
  double fit_rms = 0.0;       // m
  Eigen::Vector3d approach = Eigen::Vector3d::UnitZ();  // unit, C: fingers pass the gap this way
  double observed_fraction = 0.0;
  int points = 0;             // neighbourhood points
};

// Why shell candidates failed, counted over one search.
struct ShellStats {
  int samples = 0, few_points = 0, no_quadric = 0, not_cylindrical = 0, bad_circle = 0,
      too_wide = 0, no_gap = 0, occluded = 0, shells = 0;
  std::string Summary() const;
};

// Fits one shell at the sample pixel (u, v) of the frame; `up_C` is the vertical of the
// robot base in C (for the upward-approach rule). Returns false (and counts why in stats)
// when there is none.
bool FitShellAt(const RgbdFrame& frame, int u, int v, const Eigen::Vector3d& up_C,
                double finger_thickness, double finger_width, double max_opening,
                const ShellParams& params, CylindricalShell* shell, ShellStats* stats);

// Step 1-5 over `samples` random pixels (with depth) of `box`.
struct ShellSearchResult {
  std::vector<CylindricalShell> shells;
  ShellStats stats;
  std::string reason;  // why there are none (empty when there are)
};
ShellSearchResult SearchShells(const RgbdFrame& frame, const cv::Rect& box, double finger_thickness,
                               double finger_width, double max_opening, const ShellParams& params,
                               std::mt19937_64& rng);

// A handle: aligned shells (camera frame C).
struct ShellHandle {
  std::vector<int> members;   // indices into the shells
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // on the axis, mean of the members
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  double radius = 0.0;        // median of the members
  double length = 0.0;        // m, span of the member centres along the axis
};

// Greedy grouping: the shell with the most aligned shells and those shells make a handle;
// repeat on the rest. Handles of fewer than min_shells are dropped; most shells first.
std::vector<ShellHandle> GroupShells(const std::vector<CylindricalShell>& shells,
                                     const ShellParams& params);

}  // namespace pb
