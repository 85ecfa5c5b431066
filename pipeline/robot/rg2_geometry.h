// OnRobot RG2 geometry in closed form, free of any simulator: the figures of the datasheet,
// the finger linkage of models/rg2.xml (opening <-> hinge angle, depth of the tool centre)
// and the GripperSpec that grasp planners use. Frame G = the flange frame (UR tool0): z is
// the approach axis pointing away from the flange, the fingers close along y. Units: m, rad, N.
#pragma once

namespace pb {

// Datasheet figures.
inline constexpr double kRg2MaxOpening = 0.110;  // m, between the pad faces
inline constexpr double kRg2MinForce = 3.0;      // N, grip force per pad
inline constexpr double kRg2MaxForce = 40.0;     // N

// Linkage geometry of models/rg2.xml (*unverified*: chosen so the pads span 0-110 mm with the
// links parallel to z at mid opening, not measured on a real RG2). Each finger is a link of
// length kRg2LinkLength on a hinge at (0, +-kRg2PivotY, kRg2PivotDepth) in G, carrying a pad
// that stays parallel to z (a parallelogram). Hinge angle theta = 0 is mid opening.
inline constexpr double kRg2LinkLength = 0.055;             // m
inline constexpr double kRg2PivotY = 0.035;                 // m, each side of the z axis
inline constexpr double kRg2PivotDepth = 0.135;             // m, along z from the flange
inline constexpr double kRg2PadInset = 0.0075;              // m, pad face inward of link end
inline constexpr double kRg2PadBelowLinkEnd = 0.020;        // m, pad centre below link end
inline constexpr double kRg2MaxHingeAngle = 0.5235987755982988;  // rad (pi/6) either way

// Finger and body extents for planners (clearance checks), in G.
inline constexpr double kRg2FingerWidth = 0.025;      // m, pad extent along x
inline constexpr double kRg2PadHeight = 0.035;        // m, pad extent along z
inline constexpr double kRg2FingerThickness = 0.0115; // m, from a pad face outward along y
inline constexpr double kRg2HousingHalfX = 0.025;     // m, housing half extent along x
inline constexpr double kRg2HousingHalfY = 0.044;     // m, housing half extent along y
inline constexpr double kRg2HousingDepth = 0.140;     // m, flange to the bottom of the housing

// Opening between the pad faces (m) at finger hinge angle theta (rad):
// 2 (kRg2PivotY - kRg2PadInset + L sin theta). Not clamped: the soft joint limit may be
// exceeded by a hair in simulation.
double Rg2OpeningFromAngle(double hinge_rad);

// The inverse; opening_m must lie in [0, kRg2MaxOpening] (1 um slack), else pb::CheckError.
double Rg2AngleFromOpening(double opening_m);

// Distance along z from the flange to the pad centres (the TCP, midpoint of the pad sites) at
// this opening: kRg2PivotDepth + L cos theta + kRg2PadBelowLinkEnd. Largest at mid opening.
double Rg2TcpDepth(double opening_m);


// What a two-finger grasp planner needs to know about the gripper (the paper's D, h, w).
struct GripperSpec {
  double max_opening = kRg2MaxOpening;       // m, D: widest object span between the pads
  double finger_width = kRg2FingerWidth;     // m, pad extent across the closing direction (x)
  double finger_depth = kRg2PadHeight;       // m, w: pad extent along the approach axis
  double finger_thickness = kRg2FingerThickness;  // m, h: finger from the pad face outward
  double min_force = kRg2MinForce, max_force = kRg2MaxForce;  // N
  // m along z from the flange to the RG2's own mounting face: the length of a tool extension
  // between them (0: the RG2 on the flange). Every RG2 figure above is from that face.
  double mount_offset = 0;
  // Distance along z from the flange to the pad centres (the TCP) at this opening.
  double TcpDepth(double opening_m) const { return mount_offset + Rg2TcpDepth(opening_m); }
  // Distance along z from the flange to the bottom of the RG2's housing.
  double HousingDepth() const { return mount_offset + kRg2HousingDepth; }
};

}  // namespace pb
