#include "pipeline/perception/oracle_planner.h"

#include <algorithm>
#include <cmath>

#include "pipeline/core/check.h"
#include "pipeline/robot/grasp_handle.h"

namespace pb {

PlanResult OraclePlanner::Plan(const RgbdFrame& /*frame*/, const std::string& target,
                               const GripperSpec& gripper, std::mt19937_64& /*rng*/) {
  PlanResult res;
  const std::optional<TrueObject> found = truth_.Find(target);
  if (!found) {
    res.target_detected = false;
    res.reason = "no object named '" + target + "' in the scene";
    return res;
  }
  const TrueObject& o = *found;
  // The oracle knows the shape (a mesh has no primitive).
  res.detected_shape = o.shape == Shape::kMesh ? Shape::kUnknown : o.shape;
  const Eigen::Isometry3d& X_BO = o.X_BO;
  const Eigen::Matrix3d R_BN = cell_.X_BN.linear();
  const Eigen::Vector3d into_B = R_BN.col(0), up_B = R_BN.col(2);
  const Eigen::Vector3d preferred =
      (std::cos(preferred_tilt) * into_B - std::sin(preferred_tilt) * up_B).normalized();
  const double max_width = gripper.max_opening - width_clearance;

  // Base candidates: closing axis c across the object, approach d perpendicular to it, m the
  // third axis; each is then tilted about c and slid along m (pads stay on the two faces
  // or across the diameter, so the width does not change).
  struct Base {
    Eigen::Vector3d d, c;
    double width;
    double depth;     // m, extent of the object along d beyond its centre
    double slide;     // m, how far the grasp may slide along m from the centre
  };
  std::vector<Base> bases;
  const Eigen::Matrix3d R = X_BO.linear();
  constexpr double kPadHalf = 0.0125;  // m, half the pad width: keep the pads on the object
  constexpr double kFloorClearance = 0.004;  // m, lowest point of a finger above the bin floor
  const Eigen::Isometry3d X_NB = cell_.X_BN.inverse();
  const Eigen::Matrix3d R_NB = X_NB.linear();
  // The pads hold little torque about the closing axis (two small friction patches): a grasp
  // whose closing axis passes beside the centre of mass lets the object pivot between the
  // pads as it rises (lying cans taken 4.2 cm from their centre in 3 of 3 such trials: slipped
  // or lift_short). kMaxPivotTorque bounds the weight's torque about the closing axis: 0.05 N m
  // is 2 cm for a 0.25 kg bottle, 1 cm for a 0.5 kg box, about 0.34 cm at 1.5 kg.
  constexpr double kMaxPivotTorque = 0.05;  // N m
  constexpr double kAlwaysHeldArm = 0.01;   // m: no lighter rule than this for heavy objects
  const double max_arm = std::max(kAlwaysHeldArm, kMaxPivotTorque / (std::max(o.mass, 1e-3) * 9.81));
  int too_wide = 0, too_thin = 0, too_low = 0, off_centre = 0, generated = 0;
  auto add_base = [&](const Eigen::Vector3d& d, const Eigen::Vector3d& c, double width, double depth,
                      double extent_m) {
    if (width > max_width) {
      ++too_wide;
      return;
    }
    if (width <= 0.005) {
      ++too_thin;
      return;
    }
    bases.push_back({d.normalized(), c.normalized(), width, depth, std::max(0.0, extent_m / 2 - kPadHalf - 0.005)});
  };
  switch (o.shape) {
    case Shape::kBox:
    case Shape::kMesh:
      for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 3; ++j) {
          if (j == k) continue;
          const int m = 3 - j - k;
          for (double sgn : {1.0, -1.0}) add_base(sgn * R.col(j), R.col(k), o.size[k], o.size[j] / 2, o.size[m]);
        }
      break;
    case Shape::kCylinder: {
      const Eigen::Vector3d axis = R.col(2);
      for (int k = 0; k < 16; ++k) {
        const double t = k * M_PI / 8;
        const Eigen::Vector3d d = std::cos(t) * R.col(0) + std::sin(t) * R.col(1);
        add_base(d, axis.cross(d), 2 * o.radius, o.radius, o.height);  // across the diameter
        add_base(d, axis, o.height, o.radius, 0.0);                     // end to end
      }
      break;
    }
    case Shape::kSphere:
      for (int k = 0; k < 16; ++k) {
        const double t = k * M_PI / 8;
        const Eigen::Vector3d d = std::cos(t) * into_B + std::sin(t) * R_BN.col(1);
        add_base(d, d.cross(up_B), 2 * o.radius, o.radius, 0.0);
        add_base(d, up_B, 2 * o.radius, o.radius, 0.0);
      }
      break;
    case Shape::kUnknown:
      res.reason = "the truth of '" + target + "' has no shape";
      return res;
  }
  // Straight into the bin, closing across it: the pads take the object at its widest points
  // across the bin (for a turned box, its vertical edges), and the box turns into the pads.
  if (o.shape == Shape::kBox || o.shape == Shape::kMesh) {
    const Eigen::Vector3d c = R_BN.col(1);
    double lo = 1e9, hi = -1e9, depth = 0, lo_z = 1e9, hi_z = -1e9;
    PB_CHECK(o.surface_points, "the truth of '" << target << "' has no surface points");
    for (const auto& p : *o.surface_points) {
      const Eigen::Vector3d q = R * p;
      lo = std::min(lo, q.dot(c)), hi = std::max(hi, q.dot(c));
      depth = std::max(depth, q.dot(into_B));
      lo_z = std::min(lo_z, q.dot(up_B)), hi_z = std::max(hi_z, q.dot(up_B));
    }
    // Centre of the object's extent across the bin may differ from its origin: ignore (the
    // box's hull is symmetric about its origin).
    Base b{into_B, c, hi - lo, depth, std::max(0.0, (hi_z - lo_z) / 2 - kPadHalf - 0.005)};
    if (b.width <= max_width) bases.push_back(b);
    else ++too_wide;
  }
  // The gripper is symmetric: closing along -c is the same grasp rolled by pi, which moves
  // the wrist camera to the other side of the approach axis.
  const std::size_t n_bases = bases.size();
  for (std::size_t i = 0; i < n_bases; ++i) {
    Base flipped = bases[i];
    flipped.c = -flipped.c;
    bases.push_back(flipped);
  }
  for (const Base& b : bases) {
    const Eigen::Vector3d m = b.d.cross(b.c).normalized();
    // Tilted about the closing axis up to a vertical approach: objects against a wall or in
    // a corner are taken from above, through the opening.
    for (double tilt : {0.0, 0.3, -0.3, 0.6, -0.6, 0.9, -0.9, 1.2, -1.2, M_PI / 2, -M_PI / 2}) {
      const Eigen::Vector3d a = (std::cos(tilt) * b.d + std::sin(tilt) * m).normalized();
      if (a.dot(preferred) < 0.2) continue;  // from behind or below: never feasible in a bin
      for (double slide : {b.slide, 0.0, -b.slide}) {
        // Slide towards the top of the object first: the gripper then clears the lip.
        const double up = m.dot(up_B) >= 0 ? slide : -slide;
        GraspHandle h;
        // Pads centred on the object, but no deeper than 4 cm behind the face they approach,
        // so the palm stays off large objects.
        const double back = std::max(0.0, b.depth - 0.04);
        h.X_BT = ToolFrame(X_BO.translation() - back * a + up * m, a, b.c);
        // Both pads (and their fingertips) must stay above the bin floor.
        const Eigen::Vector3d p_N = X_NB * h.X_BT.translation();
        const Eigen::Vector3d c_N = R_NB * b.c, a_N = R_NB * a;
        const double reach = std::abs(c_N.z()) * (b.width / 2 + gripper.finger_thickness) +
                             std::abs(a_N.z()) * gripper.finger_depth / 2 +
                             std::sqrt(std::max(0.0, 1 - c_N.z() * c_N.z() - a_N.z() * a_N.z())) *
                                 gripper.finger_width / 2;
        ++generated;
        if (p_N.z() - reach < kFloorClearance) {
          ++too_low;
          continue;
        }
        // The weight's lever about the closing axis: the centre of mass beside the axis,
        // measured across it in the horizontal plane.
        const Eigen::Vector3d r = X_BO.translation() - h.X_BT.translation();
        if (std::abs(b.c.dot(r.cross(up_B))) > max_arm) {
          ++off_centre;
          continue;
        }
        h.width = b.width;
        h.score = a.dot(preferred) - 0.2 * std::abs(b.c.dot(up_B)) + 2.0 * (up * m).dot(up_B);
        h.shape = res.detected_shape;
        h.planner = name();
        h.target = target;
        res.handles.push_back(h);
        if (b.slide == 0) break;
      }
    }
  }
  if (res.handles.empty()) {
    if (bases.empty() && too_wide > 0 && too_thin == 0) {
      res.failure_class = "too_large";
      res.reason = "target '" + target + "' is wider than the gripper opens (" + std::to_string(max_width * 1000) +
                   " mm with the clearance) in every direction";
    } else if (generated > 0 && too_low == generated) {
      res.failure_class = "too_small";
      res.reason = "target '" + target + "' is too low to grasp: in every direction a pad would reach the bin floor";
    } else if (off_centre > 0 && too_low + off_centre == generated) {
      res.reason = "every grasp of target '" + target + "' that clears the bin floor passes more than " +
                   std::to_string(max_arm * 1000) + " mm beside its centre of mass: it would pivot between the pads";
    } else if (bases.empty() && too_thin > 0) {
      res.failure_class = "too_small";
      res.reason = "target '" + target + "' is thinner than the pads can hold in every direction";
    } else {
      res.reason = "no approach to target '" + target + "' through the bin's opening";
    }
    return res;
  }
  // Every object in the bin, with its true shape: the pick cycle checks the motions against them.
  for (TrueObject& t : truth_.Objects())
    if (t.in_bin) res.known_objects.push_back(std::move(t));
  std::stable_sort(res.handles.begin(), res.handles.end(),
                   [](const GraspHandle& a, const GraspHandle& b) { return a.score > b.score; });
  return res;
}

}  // namespace pb
