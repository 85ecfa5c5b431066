// The work cell as configuration and as the pick cycle sees it: the shelf rack and the bin that
// is picked from, the robot's base pose and kinematics, the wrist camera's model and mount,
// the gripper, and the safety limits. The same structs are read from a cell file
// (models/cells/*.yaml, pipeline/pick/cell_file.h) by the simulator, which builds the MuJoCo
// scene from them, and by the real backend, which checks every motion against them.
//
// Frames: W world (floor), B robot base (DH frame 0), R rack (on the floor at the centre of its
// front face, x into the bins, z up), N bin (centre of the target bin's floor, x into the bin,
// z up), F flange, C camera optical frame (z forward, y down). Units: m, rad, N.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/config.h"
#include "pipeline/core/pose.h"
#include "pipeline/robot/camera_model.h"
#include "pipeline/robot/cell_collision.h"
#include "pipeline/robot/rg2_geometry.h"
#include "pipeline/robot/ur10_kinematics.h"

namespace pb {

// The shelf rack. Bins are open towards the robot (-x of the rack frame); every bin has the
// same interior.
struct RackConfig {
  PoseConfig pose{{0.80, 0.0, 0.0}, {0, 0, 0}};  // rack frame R in the world
  double bin_width = 0.40;    // m, interior along y
  // m, interior floor to ceiling (the bin above limits the lift). 0.40: in a 0.30 m bin the
  // UR10 wrist with the RG2 and the wrist camera reaches only part of the floor.
  double bin_height = 0.40;
  double bin_depth = 0.40;    // m, interior along x
  double wall = 0.018;        // m, thickness of shelves and side walls
  double lip = 0.03;          // m, height of the front lip on each shelf
  double bottom = 0.45;       // m, height of the lowest shelf's top surface above the floor
  int rows = 3;               // shelves stacked vertically
  int columns = 1;            // bins side by side
  int target_row = 1;         // 0-based row of the bin that is picked from
  int target_column = 0;      // 0-based column of that bin
  Eigen::Vector3d color{0.72, 0.66, 0.55};  // RGB 0-1 (plywood)
  double friction = 0.6;      // sliding friction of shelf surfaces

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("pose", pose);
    v("bin_width", bin_width, Between(0.05, 2.0));
    v("bin_height", bin_height, Between(0.05, 2.0));
    v("bin_depth", bin_depth, Between(0.05, 2.0));
    v("wall", wall, Between(0.002, 0.1));
    v("lip", lip, AtLeast(0.0));
    v("bottom", bottom, Between(0.0, 3.0));
    v("rows", rows, Between(1, 10));
    v("columns", columns, Between(1, 10));
    v("target_row", target_row, AtLeast(0));
    v("target_column", target_column, AtLeast(0));
    v("color", color, Between(0.0, 1.0));
    v("friction", friction, Between(0.0, 5.0));
  }
  void Validate(const ConfigCheck& c) const;
};

struct RobotConfig {
  PoseConfig base{{0.0, 0.0, 0.80}, {0, 0, 0}};  // robot base frame B in the world (on a pedestal)
  bool pedestal = true;                           // a pedestal cylinder under the base
  // Joint configuration (rad) at which the wrist camera observes the bin. When absent it is
  // computed by IK from `camera.observe`.
  std::optional<Ur10Joints> observe_q;
  // The arm's DH table: the nominal CB3 values, or the calibrated ones of a real arm (from the
  // controller's calibration; the kinematics and every check use them).
  Ur10Dh dh;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("base", base);
    v("pedestal", pedestal);
    v("observe_q", observe_q, Between(-kUr10JointPositionLimit, kUr10JointPositionLimit));
    v("dh", dh);
  }
};

// Where the wrist camera looks from before a pick: its optical centre on a sphere around
// `look_at` (in the bin frame), optical axis through `look_at`.
struct ObserveConfig {
  Eigen::Vector3d look_at{0.0, 0.0, 0.04};  // m, bin frame (origin: centre of the bin floor)
  double distance = 0.65;                    // m, optical centre to look_at
  double elevation = 0.55;                   // rad, above the bin floor plane, looking down
  double azimuth = 0.0;                      // rad, about bin z; 0 = straight into the bin

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("look_at", look_at);
    v("distance", distance, Between(0.1, 3.0));
    v("elevation", elevation, Between(-M_PI / 2, M_PI / 2));
    v("azimuth", azimuth, Between(-M_PI, M_PI));
  }
};

// The wrist camera: a model preset (pipeline/robot/camera_model.h) and any of its figures
// overridden; square pixels and a centred principal point (MuJoCo cameras have fovy only), so
// fx = fy and cx, cy follow from the size. The defaults are the kinect_v1 preset.
struct CameraConfig {
  std::string model = "kinect_v1";  // a preset: kinect_v1 | realsense_d435
  int width = 640;        // px
  int height = 480;       // px
  double fy = 525.0;      // px; vertical field of view = 2 atan(height / 2 / fy)
  std::string noise = "kinect_v1";  // depth noise profile: ideal | kinect_v1 | realsense_d435
  double noise_scale = 1.0;         // factor on the profile's axial noise (perturbations)
  double min_range = 0.5;           // m, nearer surfaces give no reading
  double max_range = 4.0;           // m, farther surfaces give no reading
  // The camera body, in the collision model and the simulated scene (default: the Kinect's bar).
  CameraHousing housing{{0.279, 0.038, 0.064}, {0.0, 0.0, -0.034}, 0.5};
  // Camera pose in the flange frame F (x, y, z in m; rpy of the optical frame: z forward, y
  // down). Default: beside the gripper, looking along the approach axis. The hand-eye
  // calibration of a real cell goes here.
  PoseConfig mount{{0.0, -0.11, 0.04}, {0.0, 0.0, 0.0}};
  ObserveConfig observe;
  // Optional fixed camera, pose of its optical frame in the world (simulation only).
  std::optional<PoseConfig> fixed;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("model", model, OneOf{CameraModelNames()});
    v("width", width, Between(16, 4096));
    v("height", height, Between(16, 4096));
    v("fy", fy, Between(10.0, 10000.0));
    v("noise", noise, OneOf{{"ideal", "kinect_v1", "realsense_d435"}});
    v("noise_scale", noise_scale, Between(0.0, 10.0));
    v("min_range", min_range, Between(0.01, 20.0));
    v("max_range", max_range, Between(0.01, 50.0));
    v("housing", housing);
    v("mount", mount);
    v("observe", observe);
    v("fixed", fixed);
  }
  // A model given in the file brings its preset; the other keys given beside it override it.
  void Finish(const ConfigCheck& c);
  void Validate(const ConfigCheck& c) const {
    c.Require(min_range < max_range, "min_range", "must be below max_range");
  }
};

// What the cell knows about its gripper (an OnRobot RG2 by default).
// A rigid tube between the UR10's tool flange and the RG2 (a tool extension), so that the
// wrist and its camera stay outside a bin while the fingers reach its floor. Length 0: none.
struct ToolExtensionConfig {
  double length = 0.0;     // m, flange to the RG2's mounting face
  double radius = 0.0315;  // m, the tube's (63 mm across, the UR10 flange's diameter *unverified*)
  double mass = 0.0;       // kg

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("length", length, Between(0.0, 0.3));
    v("radius", radius, Between(0.01, 0.06));
    v("mass", mass, Between(0.0, 2.0));
  }
};

struct GripperConfig {
  double max_opening = kRg2MaxOpening;  // m, between the pad faces
  double min_force = kRg2MinForce;      // N per pad
  double max_force = kRg2MaxForce;      // N per pad
  ToolExtensionConfig extension;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("max_opening", max_opening, Between(0.01, kRg2MaxOpening));
    v("min_force", min_force, Between(0.0, kRg2MaxForce));
    v("max_force", max_force, Between(0.0, kRg2MaxForce));
    v("extension", extension);
  }
  void Validate(const ConfigCheck& c) const {
    c.Require(min_force <= max_force, "min_force", "must not exceed max_force");
  }
  GripperSpec Spec() const {
    GripperSpec g;
    g.max_opening = max_opening;
    g.min_force = min_force;
    g.max_force = max_force;
    g.mount_offset = extension.length;
    return g;
  }
};

// Limits every planned motion is checked against before anything moves (and that the real
// backend enforces while it moves).
struct SafetyConfig {
  // Fraction of the UR10's joint speeds the real arm may use; the pick's joint_speed_scale is
  // capped by it. The simulator runs at the pick's own scale.
  double speed_fraction = 0.1;
  double max_speed_fraction = 0.5;  // a cell file may raise speed_fraction up to this, no further
  Ur10Joints joint_lower = Ur10Joints::Constant(-kUr10JointPositionLimit);  // rad
  Ur10Joints joint_upper = Ur10Joints::Constant(kUr10JointPositionLimit);   // rad
  // The box the flange must stay in, in the base frame B (m).
  Eigen::Vector3d workspace_min{-1.5, -1.5, -0.9};
  Eigen::Vector3d workspace_max{1.5, 1.5, 1.5};

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("speed_fraction", speed_fraction, Between(0.01, 1.0));
    v("max_speed_fraction", max_speed_fraction, Between(0.01, 1.0));
    v("joint_lower", joint_lower, Between(-kUr10JointPositionLimit, kUr10JointPositionLimit));
    v("joint_upper", joint_upper, Between(-kUr10JointPositionLimit, kUr10JointPositionLimit));
    v("workspace_min", workspace_min, Between(-5.0, 5.0));
    v("workspace_max", workspace_max, Between(-5.0, 5.0));
  }
  void Validate(const ConfigCheck& c) const;
};

// Geometry derived from the rack.
struct RackGeometry {
  Eigen::Isometry3d X_WR = Eigen::Isometry3d::Identity();   // rack frame R in the world
  std::vector<CellBox> boxes;  // shelves, lips, side walls, back; X_BO holds their pose in R
  Eigen::Isometry3d X_WN = Eigen::Isometry3d::Identity();   // target bin frame N
  Eigen::Vector3d p_RN = Eigen::Vector3d::Zero();            // its origin in the rack frame
  Eigen::Vector3d interior{0.4, 0.4, 0.4};                  // m: depth x, width y, height z
  double top = 0;                                           // m, height of the rack's roof
};
// The boards of the rack (names rack_shelf<r>, rack_lip<r>, rack_side<c>, rack_back), in the
// order the simulator adds them, and the target bin's frame.
RackGeometry MakeRackGeometry(const RackConfig& rack);

// The pedestal under the robot base (a cylinder of radius 0.11 m from the floor to 1 mm below
// the base), as its bounding box in W; nullopt when the cell has none or the base is too low.
struct PedestalGeometry {
  Eigen::Vector3d centre_W = Eigen::Vector3d::Zero();
  double radius = 0.11;
  double half_height = 0;
};
std::optional<PedestalGeometry> MakePedestal(const RobotConfig& robot);

// What the pick cycle knows about the cell: fixed, measured once per installation.
struct PickCell {
  CellGeometry geometry;                      // obstacles in the base frame
  RobotCollisionModel robot;                  // arm, gripper and camera housing
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();  // robot base in the world
  Eigen::Isometry3d X_BN = Eigen::Isometry3d::Identity();  // bin frame in the base frame
  Eigen::Vector3d bin_interior{0.4, 0.4, 0.3};             // m: depth x, width y, height z
  Ur10Joints observe_q = Ur10Joints::Zero();  // where the wrist camera sees the bin
  Eigen::Isometry3d X_FC = Eigen::Isometry3d::Identity();  // wrist camera in the flange frame
  GripperSpec gripper;
  SafetyConfig safety;
  // True when p_B lies inside the bin's interior, grown by `tol` (m) on every side.
  bool BinContains(const Eigen::Vector3d& p_B, double tol) const;
};

}  // namespace pb
