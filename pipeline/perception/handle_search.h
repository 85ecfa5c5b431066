// Grasp localisation for a two-finger parallel gripper (Kundu et al. 2021, section 2.4,
// Figs. 9-10): from a fitted primitive, candidate tool poses that approach against a visible
// surface normal, close across an object span below the gripper's opening D (with a margin),
// and leave room for both fingers (thickness h x width x pad height w, swept back along the
// approach) and the bottom of the hand, checked against every valid point of the frame.
// The search starts at the centre of the face and steps along the major axis (box, cylinder)
// or turns the closing direction about the approach (sphere, cylinder end cap).
//
// Frames and units: handles and the scene cloud in the robot base frame B, metres, radians.
// GraspHandle::X_BT: origin at the TCP (between the pads), z = approach into the object,
// y = closing axis (pb::ToolFrame).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "pipeline/robot/grasp_handle.h"
#include "pipeline/perception/primitive_shape.h"
#include "pipeline/perception/surface_segments.h"
#include "pipeline/robot/rg2_geometry.h"
#include "pipeline/core/rgbd_frame.h"

namespace pb {

// All valid depth pixels of a frame (every `stride`-th pixel in u and v) as points in B:
// the obstacles for the clearance check. Build it once per frame.
struct SceneCloud {
  std::vector<Eigen::Vector3f> points_B;
  Eigen::Vector3d camera_B = Eigen::Vector3d::Zero();  // camera position in B
  int stride = 1;
};
// Throws pb::InputError on a malformed depth image, pb::CheckError on stride < 1.
SceneCloud MakeSceneCloud(const RgbdFrame& frame, int stride = 2);

struct HandleSearchParams {
  double width_margin = 0.01;      // m: accepted spans are <= D - 2 width_margin
  double opening_margin = 0.012;   // m per side: pre-grasp opening = span + 2 opening_margin (<= D)
  double clearance = 0.003;        // m: finger and hand volumes grown by this
  double approach_travel = 0.06;   // m: finger volume swept back along -z (the approach path)
  // When the fingers or the hand would touch the scene at the nominal depth (the pads
  // centred up to w/2 inside the object), the tool is pulled back along the approach in steps
  // of pullback_step, at most max_pullback (the pads then still overlap the object by about
  // w - max_pullback).
  double max_pullback = 0.015;     // m
  double pullback_step = 0.005;    // m
  double search_step = 0.01;       // m between positions along the major axis
  int max_steps_each_side = 4;     // positions on each side of the centre
  int sphere_closing_angles = 6;   // closing directions over 180 deg (sphere, cylinder cap)
  // Extra approach directions turned about the cylinder axis / tilted towards horizontal (rad).
  double approach_tilt = 0.4;
  // Cylinder side grasps are also tried with the approach pitched down by this (rad).
  double approach_pitch = 0.35;
  // Score per metre of tool centre above the object's centre (higher grasps first).
  double height_preference = 4.0;
  // Approaches rising more steeply than this (z component of the approach, into the object)
  // come from below the object, through the floor: never generated.
  double max_upward_approach = 0.3;
  bool check_hand = true;          // also keep the bottom of the hand clear
  double hand_half_x = kRg2HousingHalfX, hand_half_y = kRg2HousingHalfY;  // m
  double hand_check_depth = 0.04;  // m of housing above its bottom face that is checked
  double scene_radius = 0.30;      // m around the object: scene points farther are ignored
  int max_handles = 48;
  // Two handles count as the same when closer than this (m) and within this angle (rad).
  double distinct_distance = 0.004, distinct_angle = 0.2;
};

struct HandleSearchResult {
  std::vector<GraspHandle> handles;  // best first; planner/target fields left empty
  std::string reason;                // why there are none (empty when there are)
  int candidates = 0, rejected_width = 0, rejected_collision = 0;
  bool ok() const { return !handles.empty(); }
};

// Candidate handles for a fitted primitive (segments: the ones FitPrimitive got, camera frame).
HandleSearchResult SearchHandles(const PrimitiveFit& fit, const std::vector<SurfaceSegment>& segments,
                                 const RgbdFrame& frame, const SceneCloud& scene,
                                 const GripperSpec& gripper,
                                 const HandleSearchParams& params = {});

// Whether the fingers (at `opening`, pads centred on the TCP) and the bottom of the hand of
// X_BT are free of scene points; `hits` receives the number of points inside.
bool HandleIsClear(const Eigen::Isometry3d& X_BT, double opening, const SceneCloud& scene,
                   const GripperSpec& gripper, const HandleSearchParams& params = {},
                   int* hits = nullptr);

void ValidateParams(const HandleSearchParams& params);

}  // namespace pb
