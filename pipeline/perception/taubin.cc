#include "pipeline/perception/taubin.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "pipeline/core/check.h"

namespace pb {

namespace {

using Vector9d = Eigen::Matrix<double, 9, 1>;
using Matrix9d = Eigen::Matrix<double, 9, 9>;

// Quadric monomials of y without the constant: y0^2, y1^2, y2^2, y0y1, y0y2, y1y2, y0, y1, y2.
Vector9d Monomials(const Eigen::Vector3d& y) {
  Vector9d q;
  q << y(0) * y(0), y(1) * y(1), y(2) * y(2), y(0) * y(1), y(0) * y(2), y(1) * y(2), y(0),
      y(1), y(2);
  return q;
}

// d(monomials)/dy, 3 x 9.
Eigen::Matrix<double, 3, 9> MonomialJacobian(const Eigen::Vector3d& y) {
  Eigen::Matrix<double, 3, 9> J;
  J << 2 * y(0), 0, 0, y(1), y(2), 0, 1, 0, 0,  //
      0, 2 * y(1), 0, y(0), 0, y(2), 0, 1, 0,   //
      0, 0, 2 * y(2), 0, y(0), y(1), 0, 0, 1;
  return J;
}

double Median(std::vector<double>& v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

template <typename Vec>
TaubinFitResult FitImpl(const std::vector<Vec>& input, int max_points) {
  PB_CHECK(max_points >= 9, "max_points = " << max_points << " (need >= 9)");
  TaubinFitResult result;
  const int n_in = static_cast<int>(input.size());
  // Only finite points count.
  std::vector<Eigen::Vector3d> pts;
  const int stride = std::max(1, (n_in + max_points - 1) / max_points);
  pts.reserve(static_cast<std::size_t>(n_in / stride + 1));
  for (int i = 0; i < n_in; i += stride) {
    const Eigen::Vector3d p = input[static_cast<std::size_t>(i)].template cast<double>();
    if (p.allFinite()) pts.push_back(p);
  }
  if (pts.size() < 9) {
    std::ostringstream os;
    os << "Taubin fit: too few points (" << pts.size() << " finite, need >= 9)";
    result.reason = os.str();
    return result;
  }
  // Centre and scale to unit RMS distance, for conditioning.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : pts) centre += p;
  centre /= static_cast<double>(pts.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) cov += (p - centre) * (p - centre).transpose();
  cov /= static_cast<double>(pts.size());
  const double rms = std::sqrt(cov.trace());
  if (!(rms > 1e-9)) {
    result.reason = "Taubin fit: points coincide";
    return result;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(cov);
  // Eigenvalues ascending: a collinear set has a vanishing middle one.
  if (pca.eigenvalues()(1) < 1e-8 * pca.eigenvalues()(2)) {
    result.reason = "Taubin fit: points are collinear";
    return result;
  }
  const double scale = rms;

  Matrix9d M = Matrix9d::Zero(), N = Matrix9d::Zero();
  Vector9d sum_q = Vector9d::Zero();
  for (const auto& p : pts) {
    const Eigen::Vector3d y = (p - centre) / scale;
    const Vector9d q = Monomials(y);
    M.selfadjointView<Eigen::Lower>().rankUpdate(q);
    sum_q += q;
    const Eigen::Matrix<double, 3, 9> J = MonomialJacobian(y);
    N.noalias() += J.transpose() * J;
  }
  M = M.selfadjointView<Eigen::Lower>();
  const double n = static_cast<double>(pts.size());
  // The constant coefficient has no gradient: minimise it out (c = -sum_q . a / n), which
  // leaves a 9 x 9 problem with a positive definite N.
  const Matrix9d M_red = M - sum_q * sum_q.transpose() / n;
  const Matrix9d N_reg = N + 1e-10 * N.trace() * Matrix9d::Identity();
  Eigen::GeneralizedSelfAdjointEigenSolver<Matrix9d> solver(M_red, N_reg);
  if (solver.info() != Eigen::Success) {
    result.reason = "Taubin fit: generalised eigenproblem failed";
    return result;
  }
  const Vector9d a = solver.eigenvectors().col(0);
  TaubinQuadric& Q = result.quadric;
  Q.A << a(0), a(3) / 2, a(4) / 2,  //
      a(3) / 2, a(1), a(5) / 2,       //
      a(4) / 2, a(5) / 2, a(2);
  Q.b = a.tail<3>();
  Q.c = -sum_q.dot(a) / n;
  Q.centre = centre;
  Q.scale = scale;
  Q.eigenvalue = solver.eigenvalues()(0);
  if (!Q.A.allFinite() || !Q.b.allFinite() || !std::isfinite(Q.c)) {
    result.reason = "Taubin fit: non-finite solution";
  }
  return result;
}

}  // namespace

double TaubinQuadric::Value(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d y = (x - centre) / scale;
  return y.dot(A * y) + b.dot(y) + c;
}

Eigen::Vector3d TaubinQuadric::Project(const Eigen::Vector3d& x) const {
  Eigen::Vector3d y = (x - centre) / scale;
  for (int it = 0; it < 3; ++it) {
    const Eigen::Vector3d g = 2.0 * A * y + b;
    const double g2 = g.squaredNorm();
    if (!(g2 > 1e-18)) break;
    y -= (y.dot(A * y) + b.dot(y) + c) / g2 * g;
  }
  return centre + scale * y;
}

Eigen::Vector2d TaubinQuadric::PrincipalCurvatures(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d y = (Project(x) - centre) / scale;
  const Eigen::Vector3d g = 2.0 * A * y + b;
  const double gn = g.norm();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!(gn > 1e-12)) return {nan, nan};
  const Eigen::Vector3d nrm = g / gn;
  const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - nrm * nrm.transpose();
  // Shape operator of the level set F = 0: P H P / |grad F|, H = 2 A; the normal direction is
  // an eigenvector with eigenvalue 0, the other two are the principal curvatures.
  const Eigen::Matrix3d S = P * (2.0 * A) * P / gn;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S, Eigen::EigenvaluesOnly);
  Eigen::Vector3d k = es.eigenvalues().cwiseAbs();
  std::sort(k.data(), k.data() + 3);
  // Normalised units -> 1/m.
  return {k(2) / scale, k(1) / scale};
}

TaubinFitResult FitTaubinQuadric(const std::vector<Eigen::Vector3f>& points, int max_points) {
  return FitImpl(points, max_points);
}

TaubinFitResult FitTaubinQuadric(const std::vector<Eigen::Vector3d>& points, int max_points) {
  return FitImpl(points, max_points);
}

SegmentCurvature EstimateSegmentCurvature(const std::vector<Eigen::Vector3f>& points,
                                          int max_fit_points, int samples) {
  PB_CHECK(samples >= 1, "samples = " << samples);
  SegmentCurvature out;
  const TaubinFitResult fit = FitTaubinQuadric(points, max_fit_points);
  if (!fit.ok()) {
    out.reason = fit.reason;
    return out;
  }
  std::vector<double> kmax, kmin;
  const int n = static_cast<int>(points.size());
  const int stride = std::max(1, n / samples);
  for (int i = stride / 2; i < n && static_cast<int>(kmax.size()) < samples; i += stride) {
    const Eigen::Vector3d p = points[static_cast<std::size_t>(i)].cast<double>();
    if (!p.allFinite()) continue;
    const Eigen::Vector2d k = fit.quadric.PrincipalCurvatures(p);
    if (!k.allFinite()) continue;
    kmax.push_back(k(0));
    kmin.push_back(k(1));
  }
  if (kmax.empty()) {
    out.reason = "Taubin curvature: the quadric has no gradient at any sample";
    return out;
  }
  out.samples = static_cast<int>(kmax.size());
  out.median_max_curvature = Median(kmax);
  out.median_min_curvature = Median(kmin);
  out.radius = out.median_max_curvature > 0.0 ? 1.0 / out.median_max_curvature
                                              : std::numeric_limits<double>::infinity();
  return out;
}

}  // namespace pb
