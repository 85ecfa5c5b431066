// Cell collision check: does the UR10 + RG2 + wrist camera at joint configuration q (and
// gripper opening o) come closer than a margin to any obstacle of the KNOWN CELL GEOMETRY (rack
// boards, floor, pedestal; never the objects in the bin)? It needs no simulator, so the same
// check runs before the real arm moves.
//
// No collision library is among the project's dependencies, so the geometry is written here
// by hand: capsule-box by the exact segment-to-box distance (piecewise-quadratic minimisation),
// box-box by the separating-axis test (exact overlap depth) and GJK (exact distance when
// apart), cylinder-box by GJK on support functions with a separating-axis estimate of the
// depth when they overlap. A broad phase (bounding sphere against box) skips far pairs.
//
// Frames: B = robot base (DH frame 0), F = flange (DH frame 6 = UR tool0 = RG2 frame G).
// Units: m, rad. Signed distance: > 0 apart (the exact distance), < 0 overlapping (minus a
// penetration measure whose kind depends on the shapes, see below: compare it with 0 and the
// margin, not across shapes).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <string>
#include <vector>

#include "pipeline/robot/ur10_kinematics.h"

namespace pb {

// An obstacle of the cell: a box of half extents `half_extents` (m) whose centre frame O has
// pose X_BO in the robot base frame.
struct CellBox {
  std::string name;
  Eigen::Isometry3d X_BO = Eigen::Isometry3d::Identity();
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();  // m, >= 0
};

// The static geometry of the cell in B. Cylinders and other shapes enter as their bounding
// boxes (conservative). floor_z: height in B of a horizontal floor plane below which nothing
// of the robot may go; -inf for none.
struct CellGeometry {
  std::vector<CellBox> boxes;
  double floor_z = -std::numeric_limits<double>::infinity();  // m, in B
};

// Shapes of robot parts.
enum class CollisionShape { kCapsule, kCylinder, kBox };

// One convex primitive in some frame A. Capsule and cylinder: the axis segment p0-p1 (for a
// cylinder, the centres of its end faces) and the radius; box: centre pose and half extents.
struct CollisionPrimitive {
  CollisionShape shape = CollisionShape::kBox;
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero(), p1 = Eigen::Vector3d::Zero();  // m, in A
  double radius = 0;                                                           // m
  Eigen::Isometry3d X_AP = Eigen::Isometry3d::Identity();  // box centre frame P in A
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();  // m

  // The same primitive expressed in frame C, given X_CA.
  CollisionPrimitive Transformed(const Eigen::Isometry3d& X_CA) const;
  // Bounding sphere (centre in A, radius).
  Eigen::Vector3d BoundingCentre() const;
  double BoundingRadius() const;
};

// What a robot part moves with: a DH frame of the arm, or a body of the RG2 finger linkage
// of models/rg2.xml (the finger link turns by the hinge angle about the pivot; the fingertip
// carrying the pad only translates).
enum class RobotPartMount { kDhFrame, kLeftFinger, kRightFinger, kLeftFingertip, kRightFingertip };

struct RobotPart {
  std::string name;  // the MuJoCo collision geom it mirrors
  RobotPartMount mount = RobotPartMount::kDhFrame;
  int dh_frame = 6;              // 0..6 when mount == kDhFrame (6 = the flange F)
  CollisionPrimitive geometry;   // in the mount frame
};

// Pose in F of an RG2 finger body (rg2_{left,right}_finger: at the pivot, turned by the hinge
// angle; rg2_{left,right}_fingertip: at the link end, parallel to F) at this opening (m).
Eigen::Isometry3d Rg2MountPose(RobotPartMount mount, double opening_m);


// The robot as convex primitives fixed in its moving frames.
struct RobotCollisionModel {
  std::vector<RobotPart> parts;
  Ur10Dh dh;

  // The collision geoms (group 3) of models/ur10.xml and models/rg2.xml plus the wrist camera
  // housing (geom wrist_camera_housing of sim/scene.cc: a box of half extents housing_half
  // centred at housing_centre in the camera frame C) at camera mount X_FC. The UR10 collision geoms are cylinders (and two capsules,
  // the link tubes), mirrored exactly; a capsule in place of a cylinder would reach r past
  // each end. The fixed base geom ur10_base_col is left out: it cannot move and rests 1 mm
  // above the pedestal by construction.
  // With a tool extension (extension_length > 0: the cell's gripper.extension), a cylinder
  // tool_extension of that length and radius on the flange and the RG2 moved along z by it.
  static RobotCollisionModel Ur10Rg2(const Eigen::Isometry3d& X_FC,
                                     const Eigen::Vector3d& housing_half = {0.1395, 0.019, 0.032},
                                     const Eigen::Vector3d& housing_centre = {0.0, 0.0, -0.034},
                                     double extension_length = 0.0, double extension_radius = 0.0315);
  // m along the flange's z from the flange to the RG2's mounting face.
  double gripper_offset = 0.0;

  // Index of the part with this name, -1 when absent.
  int PartIndex(const std::string& name) const;
  // Every part in B at (q, opening), in `parts` order. Throws CheckError on non-finite q or an
  // opening outside [0, kRg2MaxOpening].
  std::vector<CollisionPrimitive> PlaceParts(const Ur10Joints& q, double opening_m) const;
};

struct CollisionReport {
  bool collides = false;           // clearance < margin
  std::string robot_part, obstacle;  // the pair with the smallest clearance ("floor" for the plane)
  double clearance = std::numeric_limits<double>::infinity();  // smallest signed distance, m
};

// Checks one configuration against the cell: q (rad), gripper opening (m, between the pad
// faces), margin (m, >= 0): pairs closer than margin count as collisions. ignore_parts names
// robot parts left out of this call (e.g. the pads rg2_left_pad_col / rg2_right_pad_col for
// the last centimetres of an approach that ends on the bin floor); an unknown name is a
// CheckError. The clearance is exact (the minimum over all pairs; the broad phase only skips
// pairs that cannot be nearer). Throws CheckError on non-finite input or a cell box that is
// not a finite rigid pose with non-negative half extents.
CollisionReport CheckConfiguration(const RobotCollisionModel& robot, const CellGeometry& cell,
                                   const Ur10Joints& q, double opening_m, double margin,
                                   const std::vector<std::string>& ignore_parts = {});

// --- the geometry, exposed for tests; everything in one frame A ---

// Signed distance from point p to the box (X_AO, half): exact inside and out.
double PointBoxSignedDistance(const Eigen::Vector3d& p, const Eigen::Isometry3d& X_AO,
                              const Eigen::Vector3d& half);
// Segment p0-p1 to box. Apart: the exact distance. Crossing: minus the depth of the segment's
// deepest point (its largest distance inside to the box surface).
double SegmentBoxSignedDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                const Eigen::Isometry3d& X_AO, const Eigen::Vector3d& half);
// Box to box. Apart: the exact distance (GJK). Overlapping: minus the exact penetration depth
// (the smallest overlap over the 15 separating axes).
double BoxBoxSignedDistance(const Eigen::Isometry3d& X_AP, const Eigen::Vector3d& half_p,
                            const Eigen::Isometry3d& X_AO, const Eigen::Vector3d& half_o);
// Cylinder (end-face centres p0, p1, radius r) to box. Apart: the distance (GJK, to 1e-9 m;
// never above the true one by more).
// Overlapping: minus the smallest overlap over a set of candidate axes, which is at least the
// true penetration depth.
double CylinderBoxSignedDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r,
                                 const Eigen::Isometry3d& X_AO, const Eigen::Vector3d& half);
// Any primitive to a box: capsule = segment distance - radius (overlapping: minus the depth of
// the deepest axis point plus the radius, a lower bound of the true depth); cylinder and box
// as above.
double SignedDistance(const CollisionPrimitive& part, const Eigen::Isometry3d& X_AO,
                      const Eigen::Vector3d& half);
// Height of the primitive's lowest point above the plane z = floor_z of frame A.
double FloorDistance(const CollisionPrimitive& part, double floor_z);

}  // namespace pb
