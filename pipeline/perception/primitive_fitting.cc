#include "pipeline/perception/primitive_fitting.h"

#include <Eigen/Dense>
#include <algorithm>
#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <ceres/sphere_manifold.h>
#include <cmath>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/perception/quadric_shells.h"

namespace pb {

namespace {

// Residual of eq. 5: ||x - C|| - r.
struct SphereResidual {
  explicit SphereResidual(const Eigen::Vector3d& p) : p_(p) {}
  template <typename T>
  bool operator()(const T* c, const T* r, T* res) const {
    const T dx = T(p_.x()) - c[0], dy = T(p_.y()) - c[1], dz = T(p_.z()) - c[2];
    res[0] = ceres::sqrt(dx * dx + dy * dy + dz * dz + T(1e-18)) - r[0];
    return true;
  }
  Eigen::Vector3d p_;
};

// Residual of eq. 6 on a cylinder with end caps: the signed distance to the surface of the
// finite cylinder with centre P0, unit axis a, radius r and half length hl (the caps that a
// camera sees on upright cylinders are part of the object, as a box's faces are).
struct CylinderResidual {
  explicit CylinderResidual(const Eigen::Vector3d& p) : p_(p) {}
  template <typename T>
  bool operator()(const T* p0, const T* a, const T* r, const T* hl, T* res) const {
    const T d[3] = {T(p_.x()) - p0[0], T(p_.y()) - p0[1], T(p_.z()) - p0[2]};
    const T s = d[0] * a[0] + d[1] * a[1] + d[2] * a[2];
    const T w[3] = {d[0] - s * a[0], d[1] - s * a[1], d[2] - s * a[2]};
    const T dr = ceres::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + T(1e-18)) - r[0];
    const T dz = ceres::abs(s) - hl[0];
    if (dr > T(0) || dz > T(0)) {
      const T er = dr > T(0) ? dr : T(0), ez = dz > T(0) ? dz : T(0);
      res[0] = ceres::sqrt(er * er + ez * ez + T(1e-18));
    } else {
      res[0] = dr > dz ? dr : dz;
    }
    return true;
  }
  Eigen::Vector3d p_;
};

struct LengthPrior {
  explicit LengthPrior(double weight) : w_(weight) {}
  template <typename T>
  bool operator()(const T* hl, T* res) const {
    res[0] = T(w_) * hl[0];
    return true;
  }
  double w_;
};

// Signed distance to the surface of a box with centre c, rotation R0 * R(w) and half
// extents h (w angle-axis, relative to the initial axes R0).
struct BoxResidual {
  BoxResidual(const Eigen::Vector3d& p, const Eigen::Matrix3d& R0) : p_(p), R0_(R0) {}
  template <typename T>
  bool operator()(const T* c, const T* w, const T* h, T* res) const {
    const T d[3] = {T(p_.x()) - c[0], T(p_.y()) - c[1], T(p_.z()) - c[2]};
    T v[3];
    for (int i = 0; i < 3; ++i) v[i] = T(R0_(0, i)) * d[0] + T(R0_(1, i)) * d[1] + T(R0_(2, i)) * d[2];
    const T minus_w[3] = {-w[0], -w[1], -w[2]};
    T q[3];
    ceres::AngleAxisRotatePoint(minus_w, v, q);
    T e[3], outside = T(0);
    bool out = false;
    for (int i = 0; i < 3; ++i) {
      e[i] = ceres::abs(q[i]) - h[i];
      if (e[i] > T(0)) {
        outside += e[i] * e[i];
        out = true;
      }
    }
    if (out) {
      res[0] = ceres::sqrt(outside);
    } else {
      T m = e[0];
      if (e[1] > m) m = e[1];
      if (e[2] > m) m = e[2];
      res[0] = m;
    }
    return true;
  }
  Eigen::Vector3d p_;
  Eigen::Matrix3d R0_;
};

struct BoxPrior {
  explicit BoxPrior(double weight) : w_(weight) {}
  template <typename T>
  bool operator()(const T* h, T* res) const {
    for (int i = 0; i < 3; ++i) res[i] = T(w_) * h[i];
    return true;
  }
  double w_;
};

ceres::Solver::Options SolverOptions(const PrimitiveFitParams& p) {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = p.max_iterations;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  o.num_threads = 1;
  return o;
}

std::vector<Eigen::Vector3d> Stride(const std::vector<Eigen::Vector3d>& v, int max_points) {
  if (static_cast<int>(v.size()) <= max_points) return v;
  std::vector<Eigen::Vector3d> out;
  const double step = static_cast<double>(v.size()) / max_points;
  for (int i = 0; i < max_points; ++i) out.push_back(v[static_cast<std::size_t>(i * step)]);
  return out;
}

double MeanRho(const std::vector<double>& residuals, double delta) {
  double s = 0.0;
  for (double e : residuals) s += HuberRho(e, delta);
  return residuals.empty() ? 0.0 : s / static_cast<double>(residuals.size());
}

// The direction with the most normals within `angle` of it, averaged over those (skipping
// normals for which `skip` is true).
bool DominantNormal(const std::vector<Eigen::Vector3d>& n, const std::vector<char>& skip, double angle,
                    Eigen::Vector3d* out) {
  const double c = std::cos(angle);
  int best = -1, best_count = 0;
  const std::size_t step = std::max<std::size_t>(1, n.size() / 60);
  for (std::size_t i = 0; i < n.size(); i += step) {
    if (skip[i]) continue;
    int count = 0;
    for (std::size_t j = 0; j < n.size(); ++j) count += !skip[j] && n[j].dot(n[i]) >= c;
    if (count > best_count) {
      best_count = count;
      best = static_cast<int>(i);
    }
  }
  if (best < 0 || best_count < 5) return false;
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (std::size_t j = 0; j < n.size(); ++j)
    if (!skip[j] && n[j].dot(n[static_cast<std::size_t>(best)]) >= c) m += n[j];
  *out = m.normalized();
  return true;
}

}  // namespace

double HuberRho(double e, double delta) {
  const double a = std::abs(e);
  return a <= delta ? 0.5 * e * e : delta * (a - 0.5 * delta);
}

void ValidateParams(const PrimitiveFitParams& p) {
  PB_CHECK(p.huber_delta > 0.0, "PrimitiveFitParams.huber_delta = " << p.huber_delta);
  PB_CHECK(p.min_radius > 0.0 && p.max_radius > p.min_radius,
           "PrimitiveFitParams radii: " << p.min_radius << " .. " << p.max_radius);
  PB_CHECK(p.max_half_extent > 0.005, "PrimitiveFitParams.max_half_extent = " << p.max_half_extent);
  PB_CHECK(p.box_size_prior >= 0.0, "PrimitiveFitParams.box_size_prior = " << p.box_size_prior);
  PB_CHECK(p.plane_ratio > 0.0 && p.max_robust_error > 0.0,
           "PrimitiveFitParams: plane_ratio " << p.plane_ratio << ", max_robust_error " << p.max_robust_error);
  PB_CHECK(p.max_points >= 20 && p.max_iterations >= 1,
           "PrimitiveFitParams: max_points " << p.max_points << ", max_iterations " << p.max_iterations);
}

double FittedPrimitive::SpanAlong(const Eigen::Vector3d& d0) const {
  const Eigen::Vector3d d = d0.normalized();
  switch (shape) {
    case Shape::kBox:
      return 2.0 * (half_extents.array() * (axes.transpose() * d).array().abs()).sum();
    case Shape::kCylinder: {
      const double c = std::abs(d.dot(axis));
      const double across = c < 1.0 - 1e-9 ? 2.0 * radius / std::sqrt(1.0 - c * c) : 1e9;
      const double along = c > 1e-9 ? length / c : 1e9;
      return std::min(across, along);
    }
    case Shape::kSphere: return 2.0 * radius;
    case Shape::kUnknown:
    case Shape::kMesh: break;
  }
  return 0.0;
}

double FittedPrimitive::Size() const {
  switch (shape) {
    case Shape::kBox: return half_extents.maxCoeff();
    case Shape::kCylinder: return std::max(radius, length / 2);
    case Shape::kSphere: return radius;
    case Shape::kUnknown:
    case Shape::kMesh: break;
  }
  return 0.0;
}

FittedPrimitive FitSphere(const std::vector<Eigen::Vector3d>& pts_in, const PrimitiveFitParams& p) {
  ValidateParams(p);
  FittedPrimitive f;
  f.shape = Shape::kSphere;
  const auto pts = Stride(pts_in, p.max_points);
  if (pts.size() < 10) {
    f.reason = "sphere fit: " + std::to_string(pts.size()) + " point(s), need >= 10";
    return f;
  }
  // Initial guess: the algebraic fit |x|^2 + D.x + E = 0.
  Eigen::MatrixXd A(pts.size(), 4);
  Eigen::VectorXd b(pts.size());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& q : pts) mean += q;
  mean /= static_cast<double>(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d q = pts[i] - mean;
    A.row(static_cast<Eigen::Index>(i)) << q.x(), q.y(), q.z(), 1.0;
    b(static_cast<Eigen::Index>(i)) = -q.squaredNorm();
  }
  const Eigen::Vector4d s = A.colPivHouseholderQr().solve(b);
  double c[3] = {mean.x() - s(0) / 2, mean.y() - s(1) / 2, mean.z() - s(2) / 2};
  const double r2 = s.head<3>().squaredNorm() / 4 - s(3);
  double r = std::clamp(r2 > 0 ? std::sqrt(r2) : p.min_radius, p.min_radius, p.max_radius);
  if (!std::isfinite(c[0] + c[1] + c[2])) {
    c[0] = mean.x(); c[1] = mean.y(); c[2] = mean.z();
  }
  ceres::Problem problem;
  for (const auto& q : pts)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SphereResidual, 1, 3, 1>(new SphereResidual(q)),
                             new ceres::HuberLoss(p.huber_delta), c, &r);
  problem.SetParameterLowerBound(&r, 0, p.min_radius);
  problem.SetParameterUpperBound(&r, 0, p.max_radius);
  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(p), &problem, &summary);
  f.converged = summary.IsSolutionUsable();
  f.centroid = Eigen::Vector3d(c[0], c[1], c[2]);
  f.radius = r;
  std::vector<double> e;
  for (const auto& q : pts) e.push_back((q - f.centroid).norm() - r);
  f.robust_error = MeanRho(e, p.huber_delta);
  if (!f.converged || !f.centroid.allFinite()) f.reason = "sphere fit: Ceres found no usable solution";
  return f;
}

FittedPrimitive FitCylinder(const std::vector<Eigen::Vector3d>& pts_in, const std::vector<Eigen::Vector3d>& nrm_in,
                            const PrimitiveFitParams& p) {
  ValidateParams(p);
  PB_CHECK(pts_in.size() == nrm_in.size(), "FitCylinder: " << pts_in.size() << " points, " << nrm_in.size() << " normals");
  FittedPrimitive f;
  f.shape = Shape::kCylinder;
  const auto pts = Stride(pts_in, p.max_points);
  const auto nrm = Stride(nrm_in, p.max_points);
  if (pts.size() < 10) {
    f.reason = "cylinder fit: " + std::to_string(pts.size()) + " point(s), need >= 10";
    return f;
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), mean_n = Eigen::Vector3d::Zero();
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < pts.size(); ++i) {
    mean += pts[i];
    mean_n += nrm[i];
    S += nrm[i] * nrm[i].transpose();
  }
  mean /= static_cast<double>(pts.size());
  // Initial axis: the direction every normal is orthogonal to; circle fit across it.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
  Eigen::Vector3d a0 = es.eigenvectors().col(0).normalized();
  const Eigen::Vector3d e1 = a0.unitOrthogonal(), e2 = a0.cross(e1);
  std::vector<Eigen::Vector2d> p2;
  for (const auto& q : pts) p2.emplace_back((q - mean).dot(e1), (q - mean).dot(e2));
  const CircleFit circle = FitCircle(p2);
  double r = 0.03;
  Eigen::Vector3d p0 = mean - (mean_n.norm() > 1e-9 ? Eigen::Vector3d(mean_n.normalized()) : a0.unitOrthogonal()) * r;
  if (circle.ok() && circle.radius >= p.min_radius && circle.radius <= p.max_radius) {
    r = circle.radius;
    p0 = mean + circle.centre.x() * e1 + circle.centre.y() * e2;
  }
  r = std::clamp(r, p.min_radius, p.max_radius);
  // Centre and half length from the points' span along the axis.
  double lo0 = 1e9, hi0 = -1e9;
  for (const auto& q : pts) {
    lo0 = std::min(lo0, (q - p0).dot(a0));
    hi0 = std::max(hi0, (q - p0).dot(a0));
  }
  p0 += 0.5 * (lo0 + hi0) * a0;
  double hl = std::clamp(0.5 * (hi0 - lo0), 0.003, p.max_half_extent);
  double P0[3] = {p0.x(), p0.y(), p0.z()}, a[3] = {a0.x(), a0.y(), a0.z()};
  ceres::Problem problem;
  for (const auto& q : pts)
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<CylinderResidual, 1, 3, 3, 1, 1>(new CylinderResidual(q)),
        new ceres::HuberLoss(p.huber_delta), P0, a, &r, &hl);
  if (p.box_size_prior > 0.0)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<LengthPrior, 1, 1>(new LengthPrior(p.box_size_prior)),
                             nullptr, &hl);
  problem.SetManifold(a, new ceres::SphereManifold<3>());
  problem.SetParameterLowerBound(&r, 0, p.min_radius);
  problem.SetParameterUpperBound(&r, 0, p.max_radius);
  problem.SetParameterLowerBound(&hl, 0, 0.002);
  problem.SetParameterUpperBound(&hl, 0, p.max_half_extent);
  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(p), &problem, &summary);
  f.converged = summary.IsSolutionUsable();
  f.axis = Eigen::Vector3d(a[0], a[1], a[2]).normalized();
  f.radius = r;
  f.length = 2 * hl;
  f.centroid = Eigen::Vector3d(P0[0], P0[1], P0[2]);
  std::vector<double> e;
  const double an[3] = {f.axis.x(), f.axis.y(), f.axis.z()};
  for (const auto& q : pts) {
    double res = 0;
    const CylinderResidual cost(q);
    cost(P0, an, &r, &hl, &res);
    e.push_back(res);
  }
  f.robust_error = MeanRho(e, p.huber_delta);
  if (!f.converged || !f.centroid.allFinite() || !f.axis.allFinite())
    f.reason = "cylinder fit: Ceres found no usable solution";
  return f;
}

FittedPrimitive FitBox(const std::vector<Eigen::Vector3d>& pts_in, const std::vector<Eigen::Vector3d>& nrm_in,
                       const Eigen::Vector3d& view_dir, const PrimitiveFitParams& p) {
  ValidateParams(p);
  PB_CHECK(pts_in.size() == nrm_in.size(), "FitBox: " << pts_in.size() << " points, " << nrm_in.size() << " normals");
  FittedPrimitive f;
  f.shape = Shape::kBox;
  const auto pts = Stride(pts_in, p.max_points);
  const auto nrm = Stride(nrm_in, p.max_points);
  if (pts.size() < 10) {
    f.reason = "box fit: " + std::to_string(pts.size()) + " point(s), need >= 10";
    return f;
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& q : pts) mean += q;
  mean /= static_cast<double>(pts.size());
  // Initial axes: the dominant face normal, the dominant normal across it, their cross
  // product; with one face seen, the major direction of the points in it.
  std::vector<char> skip(nrm.size(), 0);
  for (std::size_t i = 0; i < nrm.size(); ++i) skip[i] = !nrm[i].allFinite();
  Eigen::Vector3d n1;
  if (!DominantNormal(nrm, skip, 0.35, &n1)) {
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (const auto& q : pts) C += (q - mean) * (q - mean).transpose();
    n1 = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C).eigenvectors().col(0);
  }
  for (std::size_t i = 0; i < nrm.size(); ++i) skip[i] = skip[i] || std::abs(nrm[i].dot(n1)) > 0.5;
  Eigen::Vector3d n2;
  if (DominantNormal(nrm, skip, 0.35, &n2)) {
    n2 = (n2 - n2.dot(n1) * n1).normalized();
  } else {
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (const auto& q : pts) {
      const Eigen::Vector3d d = (q - mean) - (q - mean).dot(n1) * n1;
      C += d * d.transpose();
    }
    n2 = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C).eigenvectors().col(2);
    n2 = (n2 - n2.dot(n1) * n1).normalized();
  }
  Eigen::Matrix3d R0;
  R0.col(0) = n1;
  R0.col(1) = n2;
  R0.col(2) = n1.cross(n2);
  // Extents along the axes; a flat (unseen) extent starts at 2 cm behind the face.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = Eigen::Vector3d::Constant(-1e9);
  for (const auto& q : pts) {
    const Eigen::Vector3d l = R0.transpose() * (q - mean);
    lo = lo.cwiseMin(l);
    hi = hi.cwiseMax(l);
  }
  Eigen::Vector3d centre_l = (lo + hi) / 2, half = (hi - lo) / 2;
  const Eigen::Vector3d view_l = R0.transpose() * view_dir.normalized();
  for (int k = 0; k < 3; ++k) {
    if (half(k) < 0.01) {
      const double away = view_l(k) >= 0 ? 1.0 : -1.0;
      centre_l(k) += away * 0.02;
      half(k) = 0.02 + half(k);
    }
    half(k) = std::clamp(half(k), 0.003, p.max_half_extent);
  }
  const Eigen::Vector3d c0 = mean + R0 * centre_l;
  double c[3] = {c0.x(), c0.y(), c0.z()}, w[3] = {0, 0, 0}, h[3] = {half.x(), half.y(), half.z()};
  ceres::Problem problem;
  for (const auto& q : pts)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<BoxResidual, 1, 3, 3, 3>(new BoxResidual(q, R0)),
                             new ceres::HuberLoss(p.huber_delta), c, w, h);
  if (p.box_size_prior > 0.0)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<BoxPrior, 3, 3>(new BoxPrior(p.box_size_prior)),
                             nullptr, h);
  for (int k = 0; k < 3; ++k) {
    problem.SetParameterLowerBound(h, k, 0.002);
    problem.SetParameterUpperBound(h, k, p.max_half_extent);
  }
  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(p), &problem, &summary);
  f.converged = summary.IsSolutionUsable();
  double Rw[9];
  ceres::AngleAxisToRotationMatrix(w, Rw);  // column-major
  const Eigen::Matrix3d Rrel = Eigen::Map<const Eigen::Matrix3d>(Rw);
  f.axes = R0 * Rrel;
  f.half_extents = Eigen::Vector3d(h[0], h[1], h[2]);
  f.centroid = Eigen::Vector3d(c[0], c[1], c[2]);
  std::vector<double> e;
  for (const auto& q : pts) {
    double r = 0;
    const BoxResidual cost(q, R0);
    cost(c, w, h, &r);
    e.push_back(r);
  }
  f.robust_error = MeanRho(e, p.huber_delta);
  if (!f.converged || !f.centroid.allFinite() || !f.axes.allFinite())
    f.reason = "box fit: Ceres found no usable solution";
  return f;
}

ShapeMatch MatchPrimitive(const std::vector<Eigen::Vector3d>& points, const std::vector<Eigen::Vector3d>& normals,
                          const Eigen::Vector3d& view_dir, const PrimitiveFitParams& p) {
  ValidateParams(p);
  PB_CHECK(points.size() == normals.size(),
           "MatchPrimitive: " << points.size() << " points, " << normals.size() << " normals");
  ShapeMatch m;
  std::vector<Eigen::Vector3d> pts, nrm;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (points[i].allFinite() && normals[i].allFinite()) {
      pts.push_back(points[i]);
      nrm.push_back(normals[i]);
    }
  if (pts.size() < 20) {
    m.reason = "shape matching: " + std::to_string(pts.size()) + " finite point(s), need >= 20";
    return m;
  }
  // Eq. 1-2: the covariance descriptor.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& q : pts) mean += q;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& q : pts) C += (q - mean) * (q - mean).transpose();
  C /= static_cast<double>(pts.size());
  const Eigen::Vector3d w = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C).eigenvalues();  // ascending
  if (!(w(2) > 1e-12)) {
    m.reason = "shape matching: the points coincide";
    return m;
  }
  m.planarity = (w(1) - w(0)) / w(2);
  m.sphericity = w(0) / w.sum();
  m.planar = m.planarity > p.plane_ratio * m.sphericity;
  m.fits.push_back(FitBox(pts, nrm, view_dir, p));
  if (!m.planar) {
    m.fits.push_back(FitCylinder(pts, nrm, p));
    m.fits.push_back(FitSphere(pts, p));
  }
  const FittedPrimitive* best = nullptr;
  for (const auto& f : m.fits)
    if (f.reason.empty() && (!best || f.robust_error < best->robust_error)) best = &f;
  if (!best) {
    m.reason = "shape matching: every fit failed (" + m.fits.front().reason + ")";
    return m;
  }
  if (best->robust_error > p.max_robust_error) {
    std::ostringstream os;
    os << "non-primitive: the best fit (" << ToString(best->shape) << ") has mean robust error "
       << best->robust_error << " m^2 > tau_robust " << p.max_robust_error;
    m.reason = os.str();
    return m;
  }
  m.best = *best;
  return m;
}

}  // namespace pb
