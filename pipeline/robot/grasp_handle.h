// A two-finger grasp as planners return it and the pick cycle executes it.
#pragma once

#include <Eigen/Geometry>
#include <string>

#include "pipeline/core/shape.h"

namespace pb {


// Tool pose in the robot base frame B. The tool frame T has its origin at the TCP (the
// midpoint between the pad centres when closed on the object), z = approach axis (pointing
// from the gripper into the object), y = closing axis (the fingers move along +-y), x =
// y cross z. The flange pose that realises it follows from the gripper's TCP depth.
struct GraspHandle {
  Eigen::Isometry3d X_BT = Eigen::Isometry3d::Identity();
  double width = 0.0;   // m, object span between the pads along the closing axis
  double score = 0.0;   // planner-specific, higher is better
  Shape shape = Shape::kUnknown;
  std::string planner;  // name of the planner that produced it
  std::string target;   // the object it is meant for

  Eigen::Vector3d position() const { return X_BT.translation(); }
  Eigen::Vector3d approach() const { return X_BT.linear().col(2); }
  Eigen::Vector3d closing() const { return X_BT.linear().col(1); }
};

// A right-handed tool frame from an approach and a closing direction (closing is made
// orthogonal to approach). Throws CheckError when they are (nearly) parallel or not finite.
Eigen::Isometry3d ToolFrame(const Eigen::Vector3d& p_B, const Eigen::Vector3d& approach,
                            const Eigen::Vector3d& closing);

}  // namespace pb
