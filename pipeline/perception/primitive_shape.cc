#include "pipeline/perception/primitive_shape.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "pipeline/core/check.h"

namespace pb {

namespace {

struct Lines {
  std::vector<Eigen::Vector3d> p, n;  // camera frame
};

Lines CollectLines(const std::vector<SurfaceSegment>& segs, const std::vector<int>& which,
                   int max_points) {
  std::size_t total = 0;
  for (int i : which) total += segs[static_cast<std::size_t>(i)].points.size();
  const std::size_t stride = std::max<std::size_t>(1, total / static_cast<std::size_t>(max_points));
  Lines l;
  std::size_t k = 0;
  for (int i : which) {
    const SurfaceSegment& s = segs[static_cast<std::size_t>(i)];
    for (std::size_t j = 0; j < s.points.size(); ++j, ++k) {
      if (k % stride) continue;
      l.p.push_back(s.points[j].cast<double>());
      l.n.push_back(s.normals[j].cast<double>());
    }
  }
  return l;
}

// Least-squares point closest to the lines p + t n (hand-written normal equations).
Eigen::Vector3d PointNearestLines(const Lines& l, double* rms) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < l.p.size(); ++i) {
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - l.n[i] * l.n[i].transpose();
    A += P;
    b += P * l.p[i];
  }
  const Eigen::Vector3d c = A.ldlt().solve(b);
  double ss = 0.0;
  for (std::size_t i = 0; i < l.p.size(); ++i)
    ss += ((Eigen::Matrix3d::Identity() - l.n[i] * l.n[i].transpose()) * (c - l.p[i])).squaredNorm();
  *rms = std::sqrt(ss / static_cast<double>(l.p.size()));
  return c;
}

// Least-squares line that the normal lines meet: its direction is the one all normals are
// orthogonal to (smallest eigenvector of sum n n^T); its point is the 2D point nearest the
// lines projected along it.
void LineNearestLines(const Lines& l, Eigen::Vector3d* point, Eigen::Vector3d* dir, double* rms) {
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (const auto& n : l.n) S += n * n.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
  const Eigen::Vector3d a = es.eigenvectors().col(0);
  const Eigen::Matrix3d Pa = Eigen::Matrix3d::Identity() - a * a.transpose();
  Eigen::Matrix3d A = a * a.transpose() * static_cast<double>(l.p.size());
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> np(l.n.size());
  for (std::size_t i = 0; i < l.p.size(); ++i) {
    Eigen::Vector3d n = Pa * l.n[i];
    n = n.norm() > 1e-6 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero();
    np[i] = n;
    const Eigen::Matrix3d P = Pa - n * n.transpose();
    A += P;
    b += P * l.p[i];
  }
  const Eigen::Vector3d c = A.ldlt().solve(b);
  double ss = 0.0;
  for (std::size_t i = 0; i < l.p.size(); ++i)
    ss += ((Pa - np[i] * np[i].transpose()) * (c - l.p[i])).squaredNorm();
  *point = c;
  *dir = a;
  *rms = std::sqrt(ss / static_cast<double>(l.p.size()));
}

// Algebraic least-squares sphere (|p|^2 = 2 c.p + k, hand-written): centre and radius.
bool FitSphere(const std::vector<Eigen::Vector3d>& pts, Eigen::Vector3d* c, double* r) {
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  Eigen::Vector4d b = Eigen::Vector4d::Zero();
  const Eigen::Vector3d o = pts.front();  // shift for conditioning
  for (const auto& q0 : pts) {
    const Eigen::Vector3d q = q0 - o;
    const Eigen::Vector4d row(2 * q.x(), 2 * q.y(), 2 * q.z(), 1.0);
    A += row * row.transpose();
    b += row * q.squaredNorm();
  }
  const Eigen::Vector4d x = A.ldlt().solve(b);
  const double r2 = x(3) + x.head<3>().squaredNorm();
  if (!x.allFinite() || !(r2 > 0)) return false;
  *c = o + x.head<3>();
  *r = std::sqrt(r2);
  return true;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Smallest distance between the (subsampled) points of two segments.
double SegmentGap(const SurfaceSegment& a, const SurfaceSegment& b) {
  const std::size_t sa = std::max<std::size_t>(1, a.points.size() / 300);
  const std::size_t sb = std::max<std::size_t>(1, b.points.size() / 300);
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < a.points.size(); i += sa)
    for (std::size_t j = 0; j < b.points.size(); j += sb)
      best = std::min(best, static_cast<double>((a.points[i] - b.points[j]).squaredNorm()));
  return std::sqrt(best);
}

// Quantile span of the projections of the points of some segments on an axis (C frame).
void Span(const std::vector<SurfaceSegment>& segs, const std::vector<int>& which,
          const Eigen::Vector3d& axis, double* lo, double* hi) {
  std::vector<double> t;
  for (int i : which)
    for (const auto& p : segs[static_cast<std::size_t>(i)].points) t.push_back(axis.dot(p.cast<double>()));
  std::sort(t.begin(), t.end());
  const std::size_t n = t.size();
  *lo = t[static_cast<std::size_t>(0.005 * static_cast<double>(n - 1))];
  *hi = t[static_cast<std::size_t>(0.995 * static_cast<double>(n - 1))];
}

// Deterministic direction of an axis in B: up, else +y, else +x.
Eigen::Vector3d Canonical(Eigen::Vector3d a) {
  if (std::abs(a.z()) > 0.3) return a.z() < 0 ? Eigen::Vector3d(-a) : a;
  if (std::abs(a.y()) > 0.3) return a.y() < 0 ? Eigen::Vector3d(-a) : a;
  return a.x() < 0 ? Eigen::Vector3d(-a) : a;
}

std::string Mm(double m) {
  std::ostringstream os;
  os.precision(3);
  os << m * 1000.0 << " mm";
  return os.str();
}

}  // namespace

std::string ToString(SegmentRole role) {
  switch (role) {
    case SegmentRole::kFlat: return "flat";
    case SegmentRole::kCurved: return "curved";
    case SegmentRole::kNoise: return "noise";
  }
  return "noise";
}

void ValidateParams(const PrimitiveParams& p) {
  PB_CHECK(p.flat_min_radius > 0.0, "PrimitiveParams.flat_min_radius = " << p.flat_min_radius);
  PB_CHECK(p.flat_max_variance > 0.0 && p.flat_max_variance < 1.0,
           "PrimitiveParams.flat_max_variance = " << p.flat_max_variance);
  PB_CHECK(p.sphere_max_point_rms > 0.0,
           "PrimitiveParams.sphere_max_point_rms = " << p.sphere_max_point_rms);
  PB_CHECK(p.box_max_face_dot > 0.0 && p.box_max_face_dot < 1.0,
           "PrimitiveParams.box_max_face_dot = " << p.box_max_face_dot);
  PB_CHECK(p.box_adjacent_gap > 0.0, "PrimitiveParams.box_adjacent_gap = " << p.box_adjacent_gap);
  PB_CHECK(p.box_max_face_extent > 0.0,
           "PrimitiveParams.box_max_face_extent = " << p.box_max_face_extent);
  PB_CHECK(p.min_radius > 0.0 && p.max_radius > p.min_radius,
           "PrimitiveParams radii: min " << p.min_radius << ", max " << p.max_radius);
  PB_CHECK(p.edge_compensation_px >= 0.0,
           "PrimitiveParams.edge_compensation_px = " << p.edge_compensation_px);
  PB_CHECK(p.max_fit_points >= 10, "PrimitiveParams.max_fit_points = " << p.max_fit_points);
}

SegmentRole ClassifySegment(const SurfaceSegment& s, const PrimitiveParams& p) {
  const bool low_var = s.normal_variance < p.flat_max_variance;
  if (std::isnan(s.radius_of_curvature)) return low_var ? SegmentRole::kFlat : SegmentRole::kCurved;
  if (s.radius_of_curvature > p.flat_min_radius) return low_var ? SegmentRole::kFlat : SegmentRole::kNoise;
  return SegmentRole::kCurved;
}

bool SphereFromOutline(const cv::Mat& mask, const RgbdFrame& frame, const PrimitiveParams& p, PrimitiveFit& fit) {
  if (fit.shape != Shape::kSphere || mask.empty() || mask.type() != CV_8UC1 || mask.size() != frame.depth.size())
    return false;
  const CameraIntrinsics& K = frame.intrinsics;
  const Eigen::Vector3d c0 = frame.X_BC.inverse() * fit.pose.translation();
  const double near = 2.0 * fit.radius;
  std::vector<Eigen::Vector3d> pts;
  int u0 = K.width, v0 = K.height, u1 = -1, v1 = -1;
  for (int v = 0; v < mask.rows; ++v) {
    const uchar* m = mask.ptr<uchar>(v);
    const float* z = frame.depth.ptr<float>(v);
    for (int u = 0; u < mask.cols; ++u) {
      if (!m[u] || !std::isfinite(z[u]) || !(z[u] > 0)) continue;
      const Eigen::Vector3d q = K.Backproject(u, v, z[u]);
      if ((q - c0).norm() > near) continue;
      pts.push_back(q);
      u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
    }
  }
  if (pts.size() < 20) return false;
  const int w = u1 - u0 + 1, h = v1 - v0 + 1;
  if (w < 4 || h < 4 || u0 <= 0 || v0 <= 0 || u1 >= K.width - 1 || v1 >= K.height - 1) return false;
  if (std::abs(w - h) > 0.12 * std::max(w, h)) return false;
  auto ray = [&](double u, double v) { return Eigen::Vector3d((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0).normalized(); };
  auto angle = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); };
  // The outline lies between the outermost pixels' centres and half a pixel beyond them.
  const double uc = 0.5 * (u0 + u1), vc = 0.5 * (v0 + v1);
  const Eigen::Vector3d rho = ray(uc, vc);
  const double alpha = 0.25 * (angle(rho, ray(u0 - 0.5, vc)) + angle(rho, ray(u1 + 0.5, vc)) +
                               angle(rho, ray(uc, v0 - 0.5)) + angle(rho, ray(uc, v1 + 0.5)));
  const double s2 = std::sin(alpha) * std::sin(alpha);
  std::vector<double> d;
  for (const Eigen::Vector3d& q : pts) {
    const double n = q.norm();
    const double beta = angle(rho, q / n);
    if (beta >= 0.8 * alpha) continue;
    const double sb = std::sin(beta);
    d.push_back(n / (std::cos(beta) - std::sqrt(s2 - sb * sb)));
  }
  if (d.size() < 20) return false;
  const double dist = Median(d), r = dist * std::sin(alpha);
  if (!std::isfinite(r) || r < p.min_radius || r > p.max_radius) return false;
  fit.radius = r;
  fit.extent = Eigen::Vector3d::Constant(2 * r);
  fit.pose.translation() = frame.X_BC * (dist * rho);
  fit.reason += "; radius " + Mm(r) + " from the outline's angle (" + std::to_string(w) + " x " + std::to_string(h) + " px)";
  return true;
}

PrimitiveFit FitPrimitive(const std::vector<SurfaceSegment>& segs, const RgbdFrame& frame,
                          const PrimitiveParams& p) {
  ValidateParams(p);
  PrimitiveFit fit;
  if (segs.empty()) {
    fit.reason = "no surface segments to fit a shape to";
    return fit;
  }
  std::vector<int> flat, curved;
  std::size_t flat_pts = 0, curved_pts = 0;
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const SegmentRole r = ClassifySegment(segs[i], p);
    fit.roles.push_back(r);
    if (r == SegmentRole::kFlat) {
      flat.push_back(static_cast<int>(i));
      flat_pts += segs[i].points.size();
    } else if (r == SegmentRole::kCurved) {
      curved.push_back(static_cast<int>(i));
      curved_pts += segs[i].points.size();
    }
  }
  const Eigen::Isometry3d& X_BC = frame.X_BC;
  const double fx = frame.intrinsics.fx;
  std::ostringstream why;

  if (curved_pts > 0 && curved_pts >= flat_pts) {
    const Lines l = CollectLines(segs, curved, p.max_fit_points);
    if (l.p.size() < 10) {
      fit.reason = "curved segments have too few points for the normal-line fits";
      return fit;
    }
    double point_rms = 0.0, line_rms = 0.0;
    const Eigen::Vector3d c = PointNearestLines(l, &point_rms);
    Eigen::Vector3d axis_pt, axis;
    LineNearestLines(l, &axis_pt, &axis, &line_rms);
    fit.point_rms = point_rms;
    fit.line_rms = line_rms;
    std::vector<double> dist_c, dist_axis;
    for (const auto& q : l.p) {
      dist_c.push_back((q - c).norm());
      const Eigen::Vector3d d = q - axis_pt;
      dist_axis.push_back((d - d.dot(axis) * axis).norm());
    }
    const double r_sphere = Median(dist_c);
    const double r_cyl = Median(dist_axis);
    fit.segments = curved;
    if (point_rms < p.sphere_max_point_rms * r_sphere) {
      // Normal lines classify; the points themselves give the centre and radius.
      Eigen::Vector3d c_pts;
      double r_pts = 0.0;
      const bool refit = FitSphere(l.p, &c_pts, &r_pts) && std::abs(r_pts - r_sphere) < 0.5 * r_sphere;
      if (r_sphere < p.min_radius || r_sphere > p.max_radius) {
        fit.reason = "curved surface with normals meeting in a point, but its radius " +
                     Mm(r_sphere) + " is implausible";
        return fit;
      }
      fit.shape = Shape::kSphere;
      fit.radius = refit ? r_pts : r_sphere;
      fit.extent = Eigen::Vector3d::Constant(2 * fit.radius);
      fit.pose = Eigen::Isometry3d::Identity();
      fit.pose.translation() = X_BC * (refit ? c_pts : c);
      why << "sphere: normals of " << curved.size() << " curved segment(s) meet in a point (rms "
          << Mm(point_rms) << " < " << p.sphere_max_point_rms << " x radius " << Mm(r_sphere)
          << ")";
      fit.reason = why.str();
      return fit;
    }
    if (r_cyl < p.min_radius || r_cyl > p.max_radius) {
      fit.reason = "curved surface with normals meeting a line, but its radius " + Mm(r_cyl) +
                   " is implausible";
      return fit;
    }
    // Seen length along the axis, extended by a flat cap whose normal is along the axis.
    double lo = 0.0, hi = 0.0;
    Span(segs, curved, axis, &lo, &hi);
    for (int i : flat) {
      const SurfaceSegment& s = segs[static_cast<std::size_t>(i)];
      if (std::abs(s.normal.dot(axis)) < 0.9 || SegmentGap(s, segs[static_cast<std::size_t>(curved[0])]) > p.box_adjacent_gap)
        continue;
      fit.cap_segment = i;
      fit.segments.push_back(i);
      const double t = axis.dot(s.centroid);
      lo = std::min(lo, t);
      hi = std::max(hi, t);
      break;
    }
    const double pitch = segs[static_cast<std::size_t>(curved[0])].centroid.z() / fx;
    const double comp = fit.cap_segment >= 0 ? 0.5 : 1.0;  // a cap fixes one end exactly
    hi += comp * p.edge_compensation_px * pitch;
    lo -= (fit.cap_segment >= 0 ? 0.5 : 1.0) * p.edge_compensation_px * pitch;
    const Eigen::Vector3d centre_C = axis_pt + axis * (0.5 * (lo + hi) - axis.dot(axis_pt));
    fit.shape = Shape::kCylinder;
    fit.radius = r_cyl;
    fit.length = hi - lo;
    fit.extent = {2 * r_cyl, 2 * r_cyl, fit.length};
    const Eigen::Vector3d z = Canonical(X_BC.linear() * axis);
    const Eigen::Vector3d x = z.unitOrthogonal();
    fit.pose = Eigen::Isometry3d::Identity();
    fit.pose.linear().col(0) = x;
    fit.pose.linear().col(1) = z.cross(x);
    fit.pose.linear().col(2) = z;
    fit.pose.translation() = X_BC * centre_C;
    why << "cylinder: normals of " << curved.size() << " curved segment(s) meet a line (rms "
        << Mm(line_rms) << "), not a point (rms " << Mm(point_rms) << " >= "
        << p.sphere_max_point_rms << " x " << Mm(r_sphere) << "); radius " << Mm(r_cyl)
        << ", seen length " << Mm(fit.length) << (fit.cap_segment >= 0 ? ", cap seen" : "");
    fit.reason = why.str();
    return fit;
  }

  if (flat.empty()) {
    why << "no flat or curved segment: all " << segs.size()
        << " segment(s) scatter their normals without curving (noise)";
    fit.reason = why.str();
    return fit;
  }
  // Box: the largest flat face, plus adjacent faces orthogonal to it and to each other.
  std::vector<int> faces{flat[0]};
  for (std::size_t k = 1; k < flat.size() && faces.size() < 3; ++k) {
    const SurfaceSegment& s = segs[static_cast<std::size_t>(flat[k])];
    bool ok = true, adjacent = false;
    for (int f : faces) {
      const SurfaceSegment& t = segs[static_cast<std::size_t>(f)];
      if (std::abs(s.normal.dot(t.normal)) > p.box_max_face_dot) ok = false;
      if (SegmentGap(s, t) < p.box_adjacent_gap) adjacent = true;
    }
    if (ok && adjacent) faces.push_back(flat[k]);
  }
  const SurfaceSegment& f0 = segs[static_cast<std::size_t>(faces[0])];
  if (faces.size() == 1 && f0.major_extent > p.box_max_face_extent) {
    why << "flat surface " << Mm(f0.major_extent) << " long, larger than an object ("
        << Mm(p.box_max_face_extent) << "): a wall or floor, not a box";
    fit.reason = why.str();
    return fit;
  }
  Eigen::Matrix3d R;  // columns: box axes in C
  R.col(0) = f0.normal;
  if (faces.size() >= 2) {
    const Eigen::Vector3d n1 = segs[static_cast<std::size_t>(faces[1])].normal;
    R.col(1) = (n1 - n1.dot(R.col(0)) * R.col(0)).normalized();
  } else {
    R.col(1) = f0.major_axis;
  }
  R.col(2) = R.col(0).cross(R.col(1));
  const double pitch = f0.centroid.z() / fx;
  Eigen::Vector3d centre_C = Eigen::Vector3d::Zero(), extent = Eigen::Vector3d::Zero();
  for (int a = 0; a < 3; ++a) {
    double lo = 0.0, hi = 0.0;
    Span(segs, faces, R.col(a), &lo, &hi);
    // Only faces whose normal is not this axis span it; a face along it marks one end.
    bool spanned = false;
    for (int f : faces)
      if (std::abs(segs[static_cast<std::size_t>(f)].normal.dot(R.col(a))) < 0.5) spanned = true;
    if (spanned) {
      double comp = p.edge_compensation_px * pitch;
      extent(a) = hi - lo + 2 * comp;
      // The camera-side end is exact when a face along this axis is seen.
      bool face_along = false;
      for (int f : faces)
        if (std::abs(segs[static_cast<std::size_t>(f)].normal.dot(R.col(a))) > 0.9) face_along = true;
      if (face_along) extent(a) -= comp;
      centre_C(a) = face_along ? hi - 0.5 * extent(a) : 0.5 * (lo + hi);
    } else {
      centre_C(a) = 0.5 * (lo + hi);
    }
  }
  fit.shape = Shape::kBox;
  fit.extent = extent;
  fit.box_faces = faces;
  fit.segments = faces;
  fit.pose = Eigen::Isometry3d::Identity();
  fit.pose.linear() = X_BC.linear() * R;
  fit.pose.translation() = X_BC * (R * centre_C);
  why << "box: " << faces.size() << " flat face(s) (radius > " << Mm(p.flat_min_radius)
      << ", normal variance < " << p.flat_max_variance << ")"
      << (faces.size() >= 2 ? ", adjacent and orthogonal" : ", one face of object size")
      << "; extent " << Mm(extent(0)) << " x " << Mm(extent(1)) << " x " << Mm(extent(2));
  fit.reason = why.str();
  return fit;
}

}  // namespace pb
