// The simulated cell: one MJCF assembled from models/ (UR10, RG2), the generated rack and
// the scenario's objects, compiled once into an immutable model (SimScene) that any number
// of trials share; per-trial state lives in SimState (mjData plus what goes with it).
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Geometry>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "pipeline/core/check.h"
#include "pipeline/campaign/scenario.h"
#include "pipeline/robot/cell.h"

namespace pb {

// Geometry of the bin that is picked from, in the world frame W.
struct BinGeometry {
  Eigen::Isometry3d X_WN = Eigen::Isometry3d::Identity();  // bin frame N: centre of the floor, x into the bin, z up
  Eigen::Vector3d interior{0.4, 0.4, 0.3};                  // m: depth (x), width (y), height (z)
  // True when p_W lies inside the interior, grown by `tol` (m) on every side.
  bool Contains(const Eigen::Vector3d& p_W, double tol) const;
};

struct SceneObject {
  std::string name;
  Shape shape = Shape::kBox;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // box extents; cylinder (2r, 2r, h); sphere (2r...); mesh AABB
  double radius = 0;                               // cylinder, sphere (m)
  double height = 0;                               // cylinder (m)
  double bounding_radius = 0;                      // m, about the body origin
  double mass = 0;                                 // kg
  int body_id = -1;   // the same in model() and visual_model()
  int geom_id = -1;   // the geom named obj_<name> in visual_model() (for a mesh its visual geom)
  int qpos_adr = -1;  // free joint: 7 qpos (x y z qw qx qy qz)
  int dof_adr = -1;   // free joint: 6 dofs
  std::vector<Eigen::Vector3d> hull_points;  // points on the surface in the body frame (for image boxes)
  std::shared_ptr<const std::vector<Eigen::Vector3d>> hull_points_shared;  // the same, for the truth
  std::vector<Eigen::Vector3d> hull_points_override;  // mesh: its convex hull's vertices (set while building)
};

// Names of the arm joints, in DH order.
inline constexpr const char* kUr10JointNames[6] = {
    "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
    "wrist_1_joint",      "wrist_2_joint",       "wrist_3_joint"};

inline constexpr const char* kWristCameraName = "wrist_camera";
inline constexpr const char* kFixedCameraName = "fixed_camera";
inline constexpr const char* kRecordCameraName = "record_camera";

// Which geoms the physics model keeps (SimScene::model()).
enum class SceneGeoms {
  // Not the geoms that are only seen (no contact type or affinity, in no contact pair): the
  // default. MuJoCo 2.2.2's collision pass visits every geom pair of two bodies whose bounds
  // overlap, seen-only geoms included, and the UR10's and the RG2's 42 visual geoms made it
  // about twice as dear (sim/README.md, "Two models").
  kPhysicsWithoutDisplayOnly,
  // Every geom, as the scene's XML: the physics model is the visual model (for the tests that
  // compare the two).
  kAll,
};

class SimScene {
 public:
  // Assembles and compiles the scene. Throws InputError (bad scenario, missing mesh, a model
  // file that does not compile) naming what and where.
  static std::shared_ptr<const SimScene> Build(const Scenario& scenario,
                                               SceneGeoms geoms = SceneGeoms::kPhysicsWithoutDisplayOnly);
  ~SimScene();
  SimScene(const SimScene&) = delete;
  SimScene& operator=(const SimScene&) = delete;

  // The physics model: what SimState steps. Its bodies, joints, actuators, cameras, lights,
  // sites and contact pairs are the visual model's, in the same order; it lacks the geoms that
  // are only seen, and so its geom ids are its own.
  const mjModel* model() const { return model_; }
  // The whole scene as xml() says, seen-only geoms included: what the renderer and the 3D view
  // draw, with the body poses of a state of model() (sim/renderer.h). The same pointer as
  // model() when nothing was left out.
  const mjModel* visual_model() const { return visual_model_; }
  const Scenario& scenario() const { return scenario_; }
  // The assembled MJCF text and the generated files (meshes, textures) it refers to by
  // relative path; written out together it loads in any MuJoCo 2.2.2 tool.
  const std::string& xml() const { return xml_; }
  const std::map<std::string, std::vector<unsigned char>>& files() const { return files_; }

  const std::vector<SceneObject>& objects() const { return objects_; }
  int ObjectIndex(const std::string& name) const;  // -1 when absent
  // Instance id per geom of model() (object index + 1, 0 for everything else), for contacts.
  const std::vector<int>& geom_instance() const { return geom_instance_; }
  // The same per geom of visual_model(), for the mask and the 3D view.
  const std::vector<int>& visual_geom_instance() const { return visual_geom_instance_; }

  const BinGeometry& bin() const { return bin_; }
  const Eigen::Isometry3d& X_WB() const { return X_WB_; }  // robot base in the world
  const std::array<int, 6>& arm_qpos_adr() const { return arm_qpos_adr_; }
  const std::array<int, 6>& arm_dof_adr() const { return arm_dof_adr_; }
  const std::array<int, 6>& arm_actuator() const { return arm_actuator_; }
  int wrist_camera_id() const { return wrist_camera_id_; }
  int fixed_camera_id() const { return fixed_camera_id_; }  // -1 without a fixed camera
  // The camera of the trials' grasp strips: the scenario's fixed camera when it has one, else
  // one in front of the target bin, to one side.
  int record_camera_id() const { return fixed_camera_id_ >= 0 ? fixed_camera_id_ : record_camera_id_; }
  int flange_body_id() const { return flange_body_id_; }
  // Joint configuration at which the wrist camera observes the bin (the cell's or IK).
  const Ur10Joints& observe_q() const { return cell_.observe_q; }
  // Pose of the wrist camera's optical frame in the flange frame.
  const Eigen::Isometry3d& X_FC() const { return X_FC_; }
  // The cell as the pick cycle sees it (from the scenario's cell, the same numbers as the scene).
  const PickCell& cell() const { return cell_; }

 private:
  SimScene() = default;
  Scenario scenario_;
  mjModel* model_ = nullptr;
  mjModel* visual_model_ = nullptr;
  std::string xml_;
  std::map<std::string, std::vector<unsigned char>> files_;
  std::vector<SceneObject> objects_;
  std::vector<int> geom_instance_, visual_geom_instance_;
  BinGeometry bin_;
  Eigen::Isometry3d X_WB_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d X_FC_ = Eigen::Isometry3d::Identity();
  std::array<int, 6> arm_qpos_adr_{}, arm_dof_adr_{}, arm_actuator_{};
  int wrist_camera_id_ = -1, fixed_camera_id_ = -1, flange_body_id_ = -1, record_camera_id_ = -1;
  PickCell cell_;
};

// Routes MuJoCo's warnings and errors into the project's error path (installed once; safe
// to call many times). Errors throw pb::CheckError; warnings are logged and counted.
void InstallMujocoHandlers();
// Number of MuJoCo warnings seen by this process since start (tests fail on any).
int MujocoWarningCount();
// Sets the count back (only the test of the handler itself needs this).
void ResetMujocoWarningCountForTest(int count);

}  // namespace pb
