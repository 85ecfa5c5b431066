#include "pipeline/robot/cell_collision.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "pipeline/core/check.h"
#include "pipeline/robot/rg2_geometry.h"

namespace pb {
namespace {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kInf = std::numeric_limits<double>::infinity();
// GJK stops when the distance is known to this (m): the gap between |v| and the lower bound
// v.w / |v|. Polytopes converge exactly; the cylinder's round side needs the tolerance.
constexpr double kGjkTolerance = 1e-9;
constexpr int kGjkMaxIterations = 64;

// --- GJK on support functions: distance from the origin to a convex set ---

struct Simplex {
  std::array<Vector3d, 4> w = {Vector3d::Zero(), Vector3d::Zero(), Vector3d::Zero(),
                               Vector3d::Zero()};
  int n = 0;
};

// Closest point to the origin on triangle abc (Ericson, Real-Time Collision Detection 5.1.5);
// `out` becomes the smallest sub-simplex that holds it.
Vector3d ClosestOnTriangle(const Vector3d& a, const Vector3d& b, const Vector3d& c,
                           Simplex& out) {
  const Vector3d ab = b - a, ac = c - a;
  const double d1 = -ab.dot(a), d2 = -ac.dot(a);
  if (d1 <= 0 && d2 <= 0) {
    out.w[0] = a, out.n = 1;
    return a;
  }
  const double d3 = -ab.dot(b), d4 = -ac.dot(b);
  if (d3 >= 0 && d4 <= d3) {
    out.w[0] = b, out.n = 1;
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    out.w[0] = a, out.w[1] = b, out.n = 2;
    return a + d1 / (d1 - d3) * ab;
  }
  const double d5 = -ab.dot(c), d6 = -ac.dot(c);
  if (d6 >= 0 && d5 <= d6) {
    out.w[0] = c, out.n = 1;
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    out.w[0] = a, out.w[1] = c, out.n = 2;
    return a + d2 / (d2 - d6) * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {
    out.w[0] = b, out.w[1] = c, out.n = 2;
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  }
  const double sum = va + vb + vc;
  if (!(sum > 0)) {
    // Degenerate (collinear) triangle: the best of its edges.
    Vector3d best = a;
    double best_n = kInf;
    const Vector3d* v[3] = {&a, &b, &c};
    for (int i = 0; i < 3; ++i) {
      const Vector3d& p = *v[i];
      const Vector3d& q = *v[(i + 1) % 3];
      const Vector3d pq = q - p;
      const double len2 = pq.squaredNorm();
      const double t = len2 > 0 ? std::clamp(-p.dot(pq) / len2, 0.0, 1.0) : 0.0;
      const Vector3d x = p + t * pq;
      if (x.squaredNorm() < best_n) {
        best_n = x.squaredNorm(), best = x;
        out.w[0] = p, out.w[1] = q, out.n = 2;
      }
    }
    return best;
  }
  out.w[0] = a, out.w[1] = b, out.w[2] = c, out.n = 3;
  return a + (vb / sum) * ab + (vc / sum) * ac;
}

// Closest point to the origin on the simplex, reducing it; n == 4 afterwards means the
// origin lies inside the tetrahedron.
Vector3d ClosestOnSimplex(Simplex& s) {
  switch (s.n) {
    case 1:
      return s.w[0];
    case 2: {
      const Vector3d a = s.w[0], ab = s.w[1] - s.w[0];
      const double len2 = ab.squaredNorm();
      const double t = len2 > 0 ? -a.dot(ab) / len2 : 0.0;
      if (t <= 0) {
        s.n = 1;
        return a;
      }
      if (t >= 1) {
        s.w[0] = s.w[1], s.n = 1;
        return s.w[0];
      }
      return a + t * ab;
    }
    case 3: {
      const Simplex in = s;
      return ClosestOnTriangle(in.w[0], in.w[1], in.w[2], s);
    }
    default: {
      const Simplex in = s;
      static constexpr int kFaces[4][4] = {{0, 1, 2, 3}, {0, 1, 3, 2}, {0, 2, 3, 1}, {1, 2, 3, 0}};
      double best_n = kInf;
      Vector3d best = Vector3d::Zero();
      bool outside_any = false;
      for (const auto& f : kFaces) {
        const Vector3d& a = in.w[f[0]];
        const Vector3d& b = in.w[f[1]];
        const Vector3d& c = in.w[f[2]];
        const Vector3d n = (b - a).cross(c - a);
        const double side_origin = -n.dot(a);
        const double side_opposite = n.dot(in.w[f[3]] - a);
        // Origin beyond this face (or a flat tetrahedron, where the test means nothing).
        if (side_origin * side_opposite < 0 || std::abs(side_opposite) < 1e-30) {
          outside_any = true;
          Simplex sub;
          const Vector3d x = ClosestOnTriangle(a, b, c, sub);
          if (x.squaredNorm() < best_n) best_n = x.squaredNorm(), best = x, s = sub;
        }
      }
      if (!outside_any) {
        s.n = 4;
        return Vector3d::Zero();
      }
      return best;
    }
  }
}

// Distance from the origin to the convex set with support function `support` (d -> the
// point of the set furthest along d); 0 when the set holds the origin.
template <class Support>
double GjkDistance(const Support& support, const Vector3d& initial_dir) {
  Simplex s;
  Vector3d v = support(initial_dir);
  s.w[0] = v, s.n = 1;
  double lower = 0;  // best lower bound so far
  for (int it = 0; it < kGjkMaxIterations; ++it) {
    const double vv = v.squaredNorm();
    if (vv < 1e-24) return 0.0;
    const Vector3d w = support(-v);
    const double norm_v = std::sqrt(vv);
    // The set lies in the half space x.v >= w.v, so the distance is >= w.v / |v|.
    lower = std::max(lower, v.dot(w) / norm_v);
    if (norm_v - lower <= kGjkTolerance) return norm_v;
    s.w[s.n++] = w;
    const Vector3d v_new = ClosestOnSimplex(s);
    if (s.n == 4) return 0.0;
    if (v_new.squaredNorm() >= vv) break;  // no progress: round-off
    v = v_new;
  }
  // Not converged to the tolerance: the lower bound keeps the answer conservative.
  return lower;
}

// --- supports, in the frame of the obstacle box O (its centre at the origin, axes aligned) ---

Vector3d BoxSupport(const Vector3d& half, const Vector3d& d) {
  return {d.x() >= 0 ? half.x() : -half.x(), d.y() >= 0 ? half.y() : -half.y(),
          d.z() >= 0 ? half.z() : -half.z()};
}

struct Cylinder {
  Vector3d centre, axis;  // axis: unit
  double half_length, radius;
  Vector3d Support(const Vector3d& d) const {
    const double du = d.dot(axis);
    Vector3d p = centre + (du >= 0 ? half_length : -half_length) * axis;
    const Vector3d perp = d - du * axis;
    const double pn = perp.norm();
    if (pn > 1e-12 * d.norm()) p += (radius / pn) * perp;
    return p;
  }
  // Half width of the projection onto unit direction n.
  double HalfWidth(const Vector3d& n) const {
    const double c = std::abs(n.dot(axis));
    return half_length * c + radius * std::sqrt(std::max(0.0, 1 - c * c));
  }
};

Cylinder MakeCylinder(const Vector3d& p0, const Vector3d& p1, double r) {
  Cylinder c;
  c.centre = 0.5 * (p0 + p1);
  const Vector3d d = p1 - p0;
  const double len = d.norm();
  c.axis = len > 0 ? Vector3d(d / len) : Vector3d::UnitZ();
  c.half_length = 0.5 * len;
  c.radius = r;
  return c;
}

double BoxHalfWidth(const Vector3d& half, const Vector3d& n) {
  return half.x() * std::abs(n.x()) + half.y() * std::abs(n.y()) + half.z() * std::abs(n.z());
}

// Squared distance from p to the axis-aligned box [-half, half].
double PointBoxSquared(const Vector3d& p, const Vector3d& half) {
  double s = 0;
  for (int i = 0; i < 3; ++i) {
    const double e = std::abs(p[i]) - half[i];
    if (e > 0) s += e * e;
  }
  return s;
}

// Segment a-b against the axis-aligned box [-half, half] (see SegmentBoxSignedDistance).
double SegmentBoxLocal(const Vector3d& a, const Vector3d& b, const Vector3d& half) {
  const Vector3d d = b - a;
  // Clip the segment to the box slabs (Liang-Barsky): [t0, t1] is the part inside.
  double t0 = 0, t1 = 1;
  for (int i = 0; i < 3 && t0 <= t1; ++i) {
    if (d[i] == 0) {
      if (std::abs(a[i]) > half[i]) t0 = 2;  // outside this slab all along
      continue;
    }
    double ta = (-half[i] - a[i]) / d[i], tb = (half[i] - a[i]) / d[i];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta), t1 = std::min(t1, tb);
  }
  if (t0 <= t1) {
    // The segment meets the box: the depth of its deepest point, the maximum over [t0, t1]
    // of the concave piecewise-linear g(t) = min_i (half_i - |a_i + t d_i|). It lies at an
    // end, at the peak of one axis' tent or where two axes' pieces cross.
    auto g = [&](double t) {
      double m = kInf;
      for (int i = 0; i < 3; ++i) m = std::min(m, half[i] - std::abs(a[i] + t * d[i]));
      return m;
    };
    double deepest = std::max(g(t0), g(t1));
    auto consider = [&](double t) {
      if (t > t0 && t < t1) deepest = std::max(deepest, g(t));
    };
    for (int i = 0; i < 3; ++i) {
      if (d[i] != 0) consider(-a[i] / d[i]);
      for (int j = i + 1; j < 3; ++j)
        for (double si : {-1.0, 1.0})
          for (double sj : {-1.0, 1.0}) {
            const double den = si * d[i] - sj * d[j];
            if (den != 0) consider((half[i] - half[j] - si * a[i] + sj * a[j]) / den);
          }
    }
    return -std::max(deepest, 0.0);
  }

  // Apart: the squared distance f(t) from a + t d to the box is a convex piecewise quadratic
  // whose pieces change where a coordinate crosses a face plane: minimise each piece in
  // closed form.
  std::array<double, 8> ts;
  int n = 0;
  ts[n++] = 0, ts[n++] = 1;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0) continue;
    for (double s : {-1.0, 1.0}) {
      const double t = (s * half[i] - a[i]) / d[i];
      if (t > 0 && t < 1) ts[n++] = t;
    }
  }
  for (int i = 1; i < n; ++i)  // insertion sort of at most 8
    for (int j = i; j > 0 && ts[j - 1] > ts[j]; --j) std::swap(ts[j - 1], ts[j]);
  double best = std::min(PointBoxSquared(a, half), PointBoxSquared(b, half));
  for (int k = 0; k + 1 < n; ++k) {
    const double ta = ts[k], tb = ts[k + 1];
    if (!(tb > ta)) continue;
    const Vector3d pm = a + 0.5 * (ta + tb) * d;
    double num = 0, den = 0;
    for (int i = 0; i < 3; ++i) {
      double bound;
      if (pm[i] > half[i]) bound = half[i];
      else if (pm[i] < -half[i]) bound = -half[i];
      else continue;
      num += d[i] * (a[i] - bound);
      den += d[i] * d[i];
    }
    const double t = den > 0 ? std::clamp(-num / den, ta, tb) : ta;
    best = std::min(best, PointBoxSquared(a + t * d, half));
  }
  return std::sqrt(best);
}

// Box P (pose X_OP in O, half extents hp) against box O (half ho), in O.
double BoxBoxLocal(const Isometry3d& X_OP, const Vector3d& hp, const Vector3d& ho) {
  const Matrix3d& R = X_OP.linear();
  const Vector3d t = X_OP.translation();
  double min_overlap = kInf;
  bool separated = false;
  auto axis = [&](const Vector3d& n) {  // n: unit
    const double overlap = BoxHalfWidth(hp, R.transpose() * n) + BoxHalfWidth(ho, n) -
                           std::abs(n.dot(t));
    if (overlap < 0) separated = true;
    min_overlap = std::min(min_overlap, overlap);
  };
  for (int i = 0; i < 3 && !separated; ++i) axis(Vector3d::Unit(i));
  for (int j = 0; j < 3 && !separated; ++j) axis(R.col(j));
  for (int i = 0; i < 3 && !separated; ++i)
    for (int j = 0; j < 3 && !separated; ++j) {
      const Vector3d n = Vector3d::Unit(i).cross(R.col(j));
      const double len = n.norm();
      if (len > 1e-9) axis(n / len);
    }
  if (!separated) return -min_overlap;
  const auto support = [&](const Vector3d& d) -> Vector3d {
    return X_OP * BoxSupport(hp, R.transpose() * d) - BoxSupport(ho, -d);
  };
  return GjkDistance(support, t);
}

// Cylinder against box O (half ho), in O.
double CylinderBoxLocal(const Cylinder& c, const Vector3d& ho) {
  const auto support = [&](const Vector3d& d) -> Vector3d {
    return c.Support(d) - BoxSupport(ho, -d);
  };
  const Vector3d dir0 = c.centre.squaredNorm() > 0 ? c.centre : Vector3d::UnitZ();
  const double dist = GjkDistance(support, dir0);
  if (dist > 0) return dist;
  // Overlapping: the smallest overlap over candidate axes (box normals, cylinder axis, their
  // cross products, the radial direction to the box centre) bounds the depth from above.
  double min_overlap = kInf;
  auto axis = [&](Vector3d n) {
    const double len = n.norm();
    if (len < 1e-9) return;
    n /= len;
    min_overlap = std::min(min_overlap, c.HalfWidth(n) + BoxHalfWidth(ho, n) -
                                            std::abs(n.dot(c.centre)));
  };
  for (int i = 0; i < 3; ++i) axis(Vector3d::Unit(i));
  axis(c.axis);
  for (int i = 0; i < 3; ++i) axis(Vector3d::Unit(i).cross(c.axis));
  axis(c.centre - c.centre.dot(c.axis) * c.axis);
  return -std::max(min_overlap, 0.0);
}

bool IsRigid(const Isometry3d& X) {
  return X.matrix().allFinite() &&
         (X.linear().transpose() * X.linear() - Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6 &&
         X.linear().determinant() > 0;
}

// Pose of DH frame i in MuJoCo body i (i = 1..6): body i is DH frame i - 1 turned by q_i, and
// DH frame i follows it by Tz(d_i) Tx(a_i) Rx(alpha_i).
Isometry3d BodyToDh(int i, const Ur10Dh& dh) { return Ur10LinkTransform(i - 1, 0.0, dh).inverse(); }

// Rg2MountPose at hinge angle theta (rad).
Isometry3d MountPoseFromAngle(RobotPartMount mount, double theta);

}  // namespace

// --- primitives ---

CollisionPrimitive CollisionPrimitive::Transformed(const Isometry3d& X_CA) const {
  CollisionPrimitive out = *this;
  out.p0 = X_CA * p0;
  out.p1 = X_CA * p1;
  out.X_AP = X_CA * X_AP;
  return out;
}

Vector3d CollisionPrimitive::BoundingCentre() const {
  return shape == CollisionShape::kBox ? Vector3d(X_AP.translation()) : Vector3d(0.5 * (p0 + p1));
}

double CollisionPrimitive::BoundingRadius() const {
  switch (shape) {
    case CollisionShape::kCapsule:
      return 0.5 * (p1 - p0).norm() + radius;
    case CollisionShape::kCylinder:
      return std::sqrt(0.25 * (p1 - p0).squaredNorm() + radius * radius);
    case CollisionShape::kBox:
      break;
  }
  return half_extents.norm();
}

double PointBoxSignedDistance(const Vector3d& p, const Isometry3d& X_AO, const Vector3d& half) {
  const Vector3d p_O = X_AO.linear().transpose() * (p - X_AO.translation());
  const Vector3d q = p_O.cwiseAbs() - half;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

double SegmentBoxSignedDistance(const Vector3d& p0, const Vector3d& p1, const Isometry3d& X_AO,
                                const Vector3d& half) {
  const Matrix3d Rt = X_AO.linear().transpose();
  return SegmentBoxLocal(Rt * (p0 - X_AO.translation()), Rt * (p1 - X_AO.translation()), half);
}

double BoxBoxSignedDistance(const Isometry3d& X_AP, const Vector3d& half_p,
                            const Isometry3d& X_AO, const Vector3d& half_o) {
  return BoxBoxLocal(X_AO.inverse(Eigen::Isometry) * X_AP, half_p, half_o);
}

double CylinderBoxSignedDistance(const Vector3d& p0, const Vector3d& p1, double r,
                                 const Isometry3d& X_AO, const Vector3d& half) {
  const Matrix3d Rt = X_AO.linear().transpose();
  return CylinderBoxLocal(
      MakeCylinder(Rt * (p0 - X_AO.translation()), Rt * (p1 - X_AO.translation()), r), half);
}

double SignedDistance(const CollisionPrimitive& part, const Isometry3d& X_AO,
                      const Vector3d& half) {
  switch (part.shape) {
    case CollisionShape::kCapsule:
      return SegmentBoxSignedDistance(part.p0, part.p1, X_AO, half) - part.radius;
    case CollisionShape::kCylinder:
      return CylinderBoxSignedDistance(part.p0, part.p1, part.radius, X_AO, half);
    case CollisionShape::kBox:
      break;
  }
  return BoxBoxSignedDistance(part.X_AP, part.half_extents, X_AO, half);
}

double FloorDistance(const CollisionPrimitive& part, double floor_z) {
  switch (part.shape) {
    case CollisionShape::kCapsule:
      return std::min(part.p0.z(), part.p1.z()) - part.radius - floor_z;
    case CollisionShape::kCylinder: {
      const Vector3d d = part.p1 - part.p0;
      const double len = d.norm();
      const double uz = len > 0 ? d.z() / len : 1.0;
      return std::min(part.p0.z(), part.p1.z()) -
             part.radius * std::sqrt(std::max(0.0, 1 - uz * uz)) - floor_z;
    }
    case CollisionShape::kBox:
      break;
  }
  const Matrix3d& R = part.X_AP.linear();
  return part.X_AP.translation().z() - BoxHalfWidth(part.half_extents, R.row(2).transpose()) -
         floor_z;
}

// --- the robot ---

Isometry3d Rg2MountPose(RobotPartMount mount, double opening_m) {
  return MountPoseFromAngle(mount, Rg2AngleFromOpening(opening_m));
}

namespace {
Isometry3d MountPoseFromAngle(RobotPartMount mount, double theta) {
  const double s = kRg2LinkLength * std::sin(theta), c = kRg2LinkLength * std::cos(theta);
  Isometry3d X = Isometry3d::Identity();
  switch (mount) {
    case RobotPartMount::kLeftFinger:  // hinge about -x: a positive angle opens (+y)
      X.translation() = Vector3d(0, kRg2PivotY, kRg2PivotDepth);
      X.linear() = Eigen::AngleAxisd(theta, -Vector3d::UnitX()).toRotationMatrix();
      return X;
    case RobotPartMount::kRightFinger:  // hinge about +x: a positive angle opens (-y)
      X.translation() = Vector3d(0, -kRg2PivotY, kRg2PivotDepth);
      X.linear() = Eigen::AngleAxisd(theta, Vector3d::UnitX()).toRotationMatrix();
      return X;
    case RobotPartMount::kLeftFingertip:
      X.translation() = Vector3d(0, kRg2PivotY + s, kRg2PivotDepth + c);
      return X;
    case RobotPartMount::kRightFingertip:
      X.translation() = Vector3d(0, -kRg2PivotY - s, kRg2PivotDepth + c);
      return X;
    case RobotPartMount::kDhFrame:
      break;
  }
  PB_CHECK(false, "not a gripper mount: " << static_cast<int>(mount));
  return X;
}
}  // namespace

RobotCollisionModel RobotCollisionModel::Ur10Rg2(const Isometry3d& X_FC, const Eigen::Vector3d& housing_half,
                                                 const Eigen::Vector3d& housing_centre, double extension_length,
                                                 double extension_radius) {
  PB_CHECK(IsRigid(X_FC), "X_FC is not a finite rigid transform:\n" << X_FC.matrix());
  PB_CHECK(std::isfinite(extension_length) && extension_length >= 0 && std::isfinite(extension_radius) &&
               extension_radius > 0,
           "tool extension of length " << extension_length << " m, radius " << extension_radius << " m");
  RobotCollisionModel m;
  m.gripper_offset = extension_length;
  // Arm geoms as written in models/ur10.xml (fromto in MuJoCo body i), moved to DH frame i.
  auto axial = [&](CollisionShape shape, const char* name, int body, const Vector3d& from,
                   const Vector3d& to, double r) {
    RobotPart p;
    p.name = name;
    p.mount = RobotPartMount::kDhFrame;
    p.dh_frame = body;
    p.geometry.shape = shape;
    p.geometry.p0 = from, p.geometry.p1 = to, p.geometry.radius = r;
    p.geometry = p.geometry.Transformed(BodyToDh(body, m.dh));
    m.parts.push_back(p);
  };
  auto cyl = [&](const char* name, int body, const Vector3d& from, const Vector3d& to, double r) {
    axial(CollisionShape::kCylinder, name, body, from, to, r);
  };
  auto cap = [&](const char* name, int body, const Vector3d& from, const Vector3d& to, double r) {
    axial(CollisionShape::kCapsule, name, body, from, to, r);
  };
  auto box = [&](const char* name, RobotPartMount mount, const Isometry3d& X, const Vector3d& half) {
    RobotPart p;
    p.name = name;
    p.mount = mount;
    p.dh_frame = 6;
    p.geometry.shape = CollisionShape::kBox;
    p.geometry.X_AP = X;
    p.geometry.half_extents = half;
    m.parts.push_back(p);
  };
  auto at = [](double x, double y, double z) {
    return Isometry3d(Eigen::Translation3d(x, y, z));
  };
  // ur10_base_col (body ur10_base = B) is left out: see the header.
  cyl("shoulder_col_column", 1, {0, 0, 0.064}, {0, 0, 0.13}, 0.075);
  cyl("shoulder_col_j2", 1, {0, 0.085, 0.1273}, {0, -0.168, 0.1273}, 0.075);
  cap("upper_arm_col_tube", 2, {-0.04, 0, 0.220941}, {-0.57, 0, 0.220941}, 0.058);
  cyl("upper_arm_col_j2", 2, {0, 0, 0.165}, {0, 0, 0.29}, 0.075);
  cyl("upper_arm_col_j3", 2, {-0.612, 0, 0.104}, {-0.612, 0, 0.29}, 0.062);
  cap("forearm_col_tube", 3, {-0.05, 0, 0.049041}, {-0.53, 0, 0.049041}, 0.047);
  cyl("forearm_col_j3", 3, {0, 0, -0.015}, {0, 0, 0.104}, 0.062);
  cyl("forearm_col_j4", 3, {-0.5723, 0, -0.013}, {-0.5723, 0, 0.095}, 0.047);
  cyl("wrist_1_col_rotor", 4, {0, 0, 0.095}, {0, 0, 0.13}, 0.047);
  cyl("wrist_1_col_j5", 4, {0, 0.055, 0.163941}, {0, -0.055, 0.163941}, 0.047);
  cyl("wrist_2_col_rotor", 5, {0, 0, 0.055}, {0, 0, 0.08}, 0.047);
  cyl("wrist_2_col_j6", 5, {0, -0.055, 0.1157}, {0, 0.055, 0.1157}, 0.047);
  cyl("wrist_3_col", 6, {0, 0, 0.055}, {0, 0, 0.0922}, 0.047);

  // The tool extension (sim/scene.cc): a cylinder from the flange along its z.
  const double e = extension_length;
  if (e > 0) {
    RobotPart p;
    p.name = "tool_extension";
    p.mount = RobotPartMount::kDhFrame;
    p.dh_frame = 6;
    p.geometry.shape = CollisionShape::kCylinder;
    p.geometry.p0 = Vector3d::Zero(), p.geometry.p1 = Vector3d(0, 0, e), p.geometry.radius = extension_radius;
    m.parts.push_back(p);
  }
  // RG2 (models/rg2.xml): rg2_base is the flange frame F = DH frame 6, moved e along its z.
  using M = RobotPartMount;
  box("rg2_housing_col", M::kDhFrame, at(0, 0, e + 0.07), {0.025, 0.04, 0.058});
  box("rg2_fork_col", M::kDhFrame, at(0, 0, e + 0.133), {0.018, 0.044, 0.007});
  // Finger links (half thickness 0.004 along y, half width 0.011 along x) centred on the link.
  const Vector3d link_half(0.011, 0.004, kRg2LinkLength / 2);
  box("rg2_left_link_col", M::kLeftFinger, at(0, 0, kRg2LinkLength / 2), link_half);
  box("rg2_right_link_col", M::kRightFinger, at(0, 0, kRg2LinkLength / 2), link_half);
  // Pads: 0.009 thick, the contact face kRg2PadInset inward of the link end.
  constexpr double kPadHalfThickness = 0.0045;
  const Vector3d pad_half(kRg2FingerWidth / 2, kPadHalfThickness, kRg2PadHeight / 2);
  const double pad_y = kRg2PadInset - kPadHalfThickness;
  box("rg2_left_pad_col", M::kLeftFingertip, at(0, -pad_y, kRg2PadBelowLinkEnd), pad_half);
  box("rg2_right_pad_col", M::kRightFingertip, at(0, pad_y, kRg2PadBelowLinkEnd), pad_half);

  // Wrist camera housing (sim/scene.cc), in the camera frame C at X_FC.
  PB_CHECK((housing_half.array() > 0).all() && housing_half.allFinite() && housing_centre.allFinite(),
           "camera housing half extents " << housing_half.transpose() << ", centre " << housing_centre.transpose());
  box("wrist_camera_housing", M::kDhFrame, X_FC * Eigen::Translation3d(housing_centre), housing_half);
  return m;
}

int RobotCollisionModel::PartIndex(const std::string& name) const {
  for (std::size_t i = 0; i < parts.size(); ++i)
    if (parts[i].name == name) return static_cast<int>(i);
  return -1;
}

std::vector<CollisionPrimitive> RobotCollisionModel::PlaceParts(const Ur10Joints& q,
                                                                double opening_m) const {
  PB_CHECK(q.allFinite(), "q = " << q.transpose());
  PB_CHECK(std::isfinite(opening_m), "opening_m = " << opening_m);
  const auto frames = Ur10FrameChain(q, dh);
  const Isometry3d& X_BF = frames[6];
  const double theta = Rg2AngleFromOpening(opening_m);  // checks the range
  std::array<Isometry3d, 5> X_BM;  // indexed by RobotPartMount
  for (RobotPartMount mt : {RobotPartMount::kLeftFinger, RobotPartMount::kRightFinger,
                            RobotPartMount::kLeftFingertip, RobotPartMount::kRightFingertip})
    X_BM[static_cast<int>(mt)] = X_BF * Eigen::Translation3d(0, 0, gripper_offset) * MountPoseFromAngle(mt, theta);
  std::vector<CollisionPrimitive> out;
  out.reserve(parts.size());
  for (const RobotPart& p : parts) {
    if (p.mount == RobotPartMount::kDhFrame) {
      PB_CHECK(p.dh_frame >= 0 && p.dh_frame <= 6, p.name << ": dh_frame = " << p.dh_frame);
      out.push_back(p.geometry.Transformed(frames[p.dh_frame]));
    } else {
      out.push_back(p.geometry.Transformed(X_BM[static_cast<int>(p.mount)]));
    }
  }
  return out;
}

// --- the check ---

CollisionReport CheckConfiguration(const RobotCollisionModel& robot, const CellGeometry& cell,
                                   const Ur10Joints& q, double opening_m, double margin,
                                   const std::vector<std::string>& ignore_parts) {
  PB_CHECK(std::isfinite(margin) && margin >= 0, "margin = " << margin);
  PB_CHECK(!std::isnan(cell.floor_z) && cell.floor_z < kInf, "floor_z = " << cell.floor_z);
  for (const CellBox& b : cell.boxes)
    PB_CHECK(IsRigid(b.X_BO) && b.half_extents.allFinite() && b.half_extents.minCoeff() >= 0,
             "cell box '" << b.name << "': half extents " << b.half_extents.transpose()
                          << ", pose\n" << b.X_BO.matrix());
  const std::size_t np = robot.parts.size(), nb = cell.boxes.size();
  std::vector<char> skip(np, 0);
  for (const std::string& name : ignore_parts) {
    const int i = robot.PartIndex(name);
    PB_CHECK(i >= 0, "ignore_parts: no robot part named '" << name << "'");
    skip[i] = 1;
  }
  const std::vector<CollisionPrimitive> placed = robot.PlaceParts(q, opening_m);

  double best = kInf;
  int best_part = -1, best_box = -1;  // best_box -1 with a part: the floor
  if (cell.floor_z > -kInf) {
    for (std::size_t i = 0; i < np; ++i) {
      if (skip[i]) continue;
      const double d = FloorDistance(placed[i], cell.floor_z);
      if (d < best) best = d, best_part = static_cast<int>(i), best_box = -1;
    }
  }

  // Broad phase: the signed distance from a part's bounding sphere to a box (centre to box
  // minus radius) is a lower bound of every distance and penetration measure of the pair
  // (they are all 1-Lipschitz under translation). Kept without square roots: per pair the
  // squared outside distance o2 of the centre and its largest axis excess mx (the signed
  // distance when inside). The pair with the smallest excess goes first, so that its exact
  // distance rules out most of the others.
  struct Bound {
    double o2, mx;
  };
  std::vector<Bound> bounds(np * nb, Bound{kInf, kInf});
  std::vector<double> part_radius(np, 0);
  std::vector<char> axis_aligned(nb);
  for (std::size_t k = 0; k < nb; ++k) axis_aligned[k] = cell.boxes[k].X_BO.linear().isIdentity(0);
  std::size_t first = np * nb;
  double first_key = kInf;
  for (std::size_t i = 0; i < np; ++i) {
    if (skip[i]) continue;
    const Vector3d c = placed[i].BoundingCentre();
    const double r = part_radius[i] = placed[i].BoundingRadius();
    for (std::size_t k = 0; k < nb; ++k) {
      const CellBox& b = cell.boxes[k];
      const Vector3d d = c - b.X_BO.translation();
      const Vector3d c_O = axis_aligned[k] ? d : Vector3d(b.X_BO.linear().transpose() * d);
      const Vector3d e = c_O.cwiseAbs() - b.half_extents;
      Bound& bd = bounds[i * nb + k];
      bd.o2 = e.cwiseMax(0.0).squaredNorm();
      bd.mx = e.maxCoeff();
      if (bd.mx - r < first_key) first_key = bd.mx - r, first = i * nb + k;
    }
  }
  auto exact = [&](std::size_t idx) {
    const std::size_t i = idx / nb, k = idx % nb;
    const double d = SignedDistance(placed[i], cell.boxes[k].X_BO, cell.boxes[k].half_extents);
    if (d < best) best = d, best_part = static_cast<int>(i), best_box = static_cast<int>(k);
  };
  auto may_be_nearer = [&](std::size_t idx) {
    const Bound& bd = bounds[idx];
    const double reach = best + part_radius[idx / nb];  // centre distance that could beat best
    if (bd.o2 > 0) return reach > 0 && bd.o2 < reach * reach;
    return bd.mx < reach;
  };
  if (first < np * nb && may_be_nearer(first)) exact(first);
  for (std::size_t idx = 0; idx < np * nb; ++idx)
    if (idx != first && may_be_nearer(idx)) exact(idx);

  CollisionReport report;
  report.clearance = best;
  report.collides = best < margin;
  if (best_part >= 0) {
    report.robot_part = robot.parts[best_part].name;
    report.obstacle = best_box >= 0 ? cell.boxes[best_box].name : "floor";
  }
  return report;
}

}  // namespace pb
