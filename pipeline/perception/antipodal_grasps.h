// Antipodal two-contact grasps on one segment (Rao et al., section VI): the segment's points in
// a gravity-aligned frame give a 3-D bounding box (VI.A); the object is completed by assuming
// symmetry about its vertical axis (the visible points turned by 180 deg about a vertical
// axis, VI.B-C: the vertical line that the points' normal lines pass nearest, as they all
// meet the axis of a surface of revolution; else through the bounding box centre); random initial grasp points P get a normal n by PCA of the
// depth around them; the opposite contact P1 is where the line P - t n leaves the completed
// object (or its bounding box); the remaining degree of freedom, the approach direction about
// n, is discretised and the first direction whose fingers and hand are clear of every point
// of the frame (handle_search.h's check) is taken, starting from the camera's horizontal view
// direction and at most max_approach_from_view from it (the bin's opening). Valid
// grasps are collected until `wanted` (the paper's 30) and ranked by the distance of their
// centre to the centroid of the completed object (closest first).
//
// Deviations, as the harness's gripper is an RG2 and not STAIR2's three-finger hand: the
// palm-placement test (d_g vs d_h) is the finger and hand clearance check; among clear
// approach directions the one nearest the view is taken instead of the largest d_g. The
// paper's triangle mesh is replaced by the completed point set (what the mesh is built from).
//
// Frames and units: handles in the robot base frame B, metres, radians. Hand-written.
#pragma once

#include <random>
#include <string>
#include <vector>

#include "pipeline/robot/grasp_handle.h"
#include "pipeline/perception/handle_search.h"
#include "pipeline/robot/rg2_geometry.h"
#include "pipeline/core/rgbd_frame.h"

namespace pb {

struct AntipodalParams {
  int samples = 150;            // initial grasp points drawn at most
  int wanted = 30;              // stop after this many valid grasps (paper VI.C)
  int max_segment_points = 3000;  // completed object built from at most this many points
  int normal_window_px = 4;     // half window of the PCA normal (px)
  double normal_radius = 0.012; // m: window points farther from P are ignored
  double line_radius = 0.005;   // m: completed points this close to the line P - t n count
  // The symmetry axis from the normal lines only where they cross: the smaller eigenvalue of
  // their normal equations at least this fraction of the sum (measured on ray-cast frames with
  // Kinect-like noise: cylinder, sphere, box seen at a corner 0.36-0.40; one flat face 0.14).
  double min_axis_crossing = 0.2;
  double min_width = 0.008;     // m: thinner spans are no grasp
  double width_margin = 0.01;   // m per side: spans must be <= D - 2 width_margin
  int approach_angles = 12;     // the approach DOF about n, discretised over 360 deg
  double max_upward_approach = 0.3;  // z of the unit approach in B (from below: never)
  // Approaches within this angle of the camera's horizontal view direction only (the arm
  // enters the bin through the opening the wrist camera looks through; chosen).
  double max_approach_from_view = 1.05;  // rad (60 deg)
  HandleSearchParams clearance; // finger and hand volumes (opening_margin, clearance, ...)
};
void ValidateParams(const AntipodalParams& params);

struct AntipodalResult {
  std::vector<GraspHandle> handles;  // best first; score = -distance to the centroid (m)
  Eigen::Vector3d centroid_B = Eigen::Vector3d::Zero();  // of the completed object
  Eigen::AlignedBox3d box_G;         // 3-D bounding box in the gravity frame G
  Eigen::Matrix3d R_BG = Eigen::Matrix3d::Identity();  // gravity frame axes in B
  Eigen::Vector2d axis_G = Eigen::Vector2d::Zero();   // the vertical symmetry axis (x, y in G)
  bool axis_from_normals = false;    // from the normal lines (else the bounding box centre)
  int sampled = 0, no_normal = 0, no_opposite = 0, too_wide = 0, too_thin = 0, blocked = 0;
  std::string reason;  // why there are none (empty when there are)
  bool ok() const { return !handles.empty(); }
};

// Grasps on the segment given by frame-wide pixel indices (those with depth are used).
AntipodalResult AntipodalGrasps(const RgbdFrame& frame, const std::vector<int>& pixels,
                                const SceneCloud& scene, const GripperSpec& gripper,
                                const AntipodalParams& params, std::mt19937_64& rng);

}  // namespace pb
