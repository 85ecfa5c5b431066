#include "pipeline/robot/grasp_handle.h"

#include "pipeline/core/check.h"

namespace pb {

Eigen::Isometry3d ToolFrame(const Eigen::Vector3d& p_B, const Eigen::Vector3d& approach,
                            const Eigen::Vector3d& closing) {
  PB_CHECK(p_B.allFinite() && approach.allFinite() && closing.allFinite(),
           "non-finite grasp frame input");
  PB_CHECK(approach.norm() > 1e-9, "zero approach direction");
  const Eigen::Vector3d z = approach.normalized();
  Eigen::Vector3d y = closing - closing.dot(z) * z;
  PB_CHECK(y.norm() > 1e-6 * std::max(1.0, closing.norm()),
           "closing direction is parallel to the approach");
  y.normalize();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = y.cross(z);
  X.linear().col(1) = y;
  X.linear().col(2) = z;
  X.translation() = p_B;
  return X;
}

}  // namespace pb
