// The scene as the pick cycle knows it beyond the cell: an occupancy map (OctoMap) of what the
// camera observed in the bin, and the shapes of objects a planner knows (the truth planner
// knows every object; a perception planner at most its fitted target). Every planned motion of
// the arm, the RG2 and the camera housing is checked against both with FCL, as MoveIt checks
// a planning scene against its octomap; the cell's own boards are checked separately
// (pipeline/robot/cell_collision.h), so points on them are left out of the map.
//
// The target is not an obstacle where the fingers take it: a check names the target's region
// (the volume between the pads at the grasp, grown a little) and the voxels inside it are left
// out, as is the target's known shape once it is held. Unknown space (behind what the camera
// saw) counts as free, MoveIt's default: the map only holds surfaces that were observed.
//
// Frames: B robot base. Units: m.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/rgbd_frame.h"
#include "pipeline/core/truth.h"
#include "pipeline/robot/cell.h"
#include "pipeline/robot/cell_collision.h"

namespace pb {

// An oriented box: centre frame X_BO, half extents (m).
struct OrientedBox {
  Eigen::Isometry3d X_BO = Eigen::Isometry3d::Identity();
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
  bool Contains(const Eigen::Vector3d& p_B, double tol = 0) const;
};

struct SceneMapConfig {
  double resolution = 0.005;       // m, voxel edge
  // m: points closer than this to the bin's floor, walls or ceiling are the boards themselves
  // (the cell check covers them), beyond the Kinect's noise at the observe distance.
  double board_clearance = 0.010;
  int stride = 1;                  // pixels between the depth samples put into the map
};

// One robot part (or the held object) placed in B, for a check.
struct PlacedPart {
  std::string name;
  CollisionPrimitive geometry;  // in B
};

struct SceneHit {
  bool collides = false;
  std::string part;      // the robot part (or "held object")
  std::string obstacle;  // "observed scene" (the map) or a known object's name
};

class SceneObstacles {
 public:
  SceneObstacles();  // an empty scene: nothing beyond the cell
  ~SceneObstacles();
  SceneObstacles(SceneObstacles&&) noexcept;
  SceneObstacles& operator=(SceneObstacles&&) noexcept;

  // The occupancy map of the frame's valid depth inside the cell's target bin (interior,
  // points within config.board_clearance of its boards left out). Throws InputError on a
  // malformed depth image.
  static SceneObstacles FromFrame(const RgbdFrame& frame, const PickCell& cell,
                                  const SceneMapConfig& config = {});

  // Objects whose true shapes are known (replaces any earlier ones).
  void SetKnownObjects(std::vector<TrueObject> objects);
  const std::vector<TrueObject>& known_objects() const;

  int occupied_voxels() const;
  double resolution() const;
  // Centres of the occupied voxels (for tests and images).
  std::vector<Eigen::Vector3d> OccupiedCentres() const;

  // Leaves the target out while it lives: the voxels whose centres lie in any of `regions`
  // and, with `drop_known_target`, the known object named `target`. Restores them when
  // destroyed. Scopes must not overlap.
  class TargetExclusion {
   public:
    TargetExclusion(SceneObstacles& scene, const std::vector<OrientedBox>& regions, std::string target,
                    bool drop_known_target);
    ~TargetExclusion();
    TargetExclusion(const TargetExclusion&) = delete;
    TargetExclusion& operator=(const TargetExclusion&) = delete;
    int excluded_voxels() const { return static_cast<int>(saved_.size()); }

   private:
    SceneObstacles& scene_;
    std::vector<std::pair<unsigned long long, float>> saved_;  // voxel key, log-odds
  };

  // The first part that comes within `margin` of an obstacle (margin < 0: may sink that deep
  // into it, a push the scene allows). `skip_known` names known objects left out of this call
  // (the target once it is held).
  SceneHit Check(const std::vector<PlacedPart>& parts, double margin,
                 const std::vector<std::string>& skip_known = {}) const;
  // Smallest distance from the parts to the obstacles (m), capped at `cap` (0 when touching).
  double Clearance(const std::vector<PlacedPart>& parts, double cap,
                   const std::vector<std::string>& skip_known = {}) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  // Known objects excluded by the live TargetExclusion.
  std::vector<std::string> excluded_known_;
  bool exclusion_live_ = false;
};

// The robot's parts at (q, opening), in B, with their names (every part of robot.parts).
std::vector<PlacedPart> PlaceRobot(const RobotCollisionModel& robot, const Ur10Joints& q, double opening);

}  // namespace pb
