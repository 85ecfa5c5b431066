#include "pipeline/perception/quadric_shells.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/perception/planner_support.h"

namespace pb {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Points of the frame within `radius` of p_C (pixel window around its projection, stride).
void GatherBall(const RgbdFrame& frame, const Eigen::Vector3d& p_C, double radius, int stride,
                std::vector<Eigen::Vector3d>* out) {
  out->clear();
  const CameraIntrinsics& k = frame.intrinsics;
  const double z_near = std::max(p_C.z() - radius, 0.05);
  if (!(p_C.z() > 0.0)) return;
  const Eigen::Vector2d uv = k.Project(p_C);
  const int half_u = static_cast<int>(std::ceil(radius * k.fx / z_near));
  const int half_v = static_cast<int>(std::ceil(radius * k.fy / z_near));
  const int u0 = std::max(0, static_cast<int>(std::floor(uv.x())) - half_u);
  const int u1 = std::min(frame.depth.cols - 1, static_cast<int>(std::ceil(uv.x())) + half_u);
  const int v0 = std::max(0, static_cast<int>(std::floor(uv.y())) - half_v);
  const int v1 = std::min(frame.depth.rows - 1, static_cast<int>(std::ceil(uv.y())) + half_v);
  const double r2 = radius * radius;
  for (int v = v0; v <= v1; v += stride) {
    const float* row = frame.depth.ptr<float>(v);
    for (int u = u0; u <= u1; u += stride) {
      if (!ValidDepth(row[u])) continue;
      const Eigen::Vector3d q = k.Backproject(u, v, row[u]);
      if ((q - p_C).squaredNorm() <= r2) out->push_back(q);
    }
  }
}

}  // namespace

QuadricCurvatureFrame CurvatureFrame(const TaubinQuadric& Q, const Eigen::Vector3d& x) {
  QuadricCurvatureFrame f;
  const Eigen::Vector3d p = Q.Project(x);
  const Eigen::Vector3d y = (p - Q.centre) / Q.scale;
  const Eigen::Vector3d g = 2.0 * Q.A * y + Q.b;
  const double gn = g.norm();
  if (!(gn > 1e-12) || !p.allFinite()) return f;
  const Eigen::Vector3d n = g / gn;
  // The shape operator (I - N N^T) grad N with N = grad F / |grad F|: grad N = (I - N N^T)
  // H / |grad F| with H = 2 A, so the operator is P H P / |grad F| (symmetric, normalised
  // units). One eigenvector is N (eigenvalue 0); the other two are the principal directions.
  const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - n * n.transpose();
  const Eigen::Matrix3d S = P * (2.0 * Q.A) * P / gn;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
  if (es.info() != Eigen::Success) return f;
  // Drop the eigenvector closest to the normal.
  int in = 0;
  for (int i = 1; i < 3; ++i)
    if (std::abs(es.eigenvectors().col(i).dot(n)) > std::abs(es.eigenvectors().col(in).dot(n))) in = i;
  int a = (in + 1) % 3, b = (in + 2) % 3;
  if (std::abs(es.eigenvalues()(a)) < std::abs(es.eigenvalues()(b))) std::swap(a, b);
  f.point = p;
  f.normal = n;
  f.k_major = std::abs(es.eigenvalues()(a)) / Q.scale;
  f.k_minor = std::abs(es.eigenvalues()(b)) / Q.scale;
  f.dir_major = es.eigenvectors().col(a).normalized();
  f.dir_minor = es.eigenvectors().col(b).normalized();
  f.ok = std::isfinite(f.k_major) && std::isfinite(f.k_minor);
  return f;
}

CircleFit FitCircle(const std::vector<Eigen::Vector2d>& pts) {
  CircleFit c;
  if (pts.size() < 3) {
    c.reason = "circle fit: " + std::to_string(pts.size()) + " point(s), need >= 3";
    return c;
  }
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  // Kasa: x^2 + y^2 + D x + E y + F = 0 in least squares (centred coordinates).
  Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
  for (const auto& p0 : pts) {
    const Eigen::Vector2d p = p0 - mean;
    const Eigen::Vector3d row(p.x(), p.y(), 1.0);
    AtA += row * row.transpose();
    Atb += row * (-p.squaredNorm());
  }
  Eigen::FullPivLU<Eigen::Matrix3d> lu(AtA);
  if (lu.rank() < 3) {
    c.reason = "circle fit: points are collinear or coincide";
    return c;
  }
  const Eigen::Vector3d s = lu.solve(Atb);
  Eigen::Vector2d ctr(-s(0) / 2, -s(1) / 2);
  double r2 = ctr.squaredNorm() - s(2);
  if (!(r2 > 0.0)) {
    c.reason = "circle fit: no real circle";
    return c;
  }
  double r = std::sqrt(r2);
  // Gauss-Newton on the geometric residuals |p - c| - r.
  for (int it = 0; it < 10; ++it) {
    Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Jtr = Eigen::Vector3d::Zero();
    for (const auto& p0 : pts) {
      const Eigen::Vector2d d = p0 - mean - ctr;
      const double dn = d.norm();
      if (dn < 1e-12) continue;
      const Eigen::Vector3d J(-d.x() / dn, -d.y() / dn, -1.0);
      const double res = dn - r;
      JtJ += J * J.transpose();
      Jtr += J * res;
    }
    const Eigen::Vector3d step = JtJ.ldlt().solve(-Jtr);
    if (!step.allFinite()) break;
    ctr += step.head<2>();
    r += step(2);
    if (step.norm() < 1e-9) break;
  }
  if (!(r > 0.0) || !ctr.allFinite()) {
    c.reason = "circle fit: diverged";
    return c;
  }
  double ss = 0.0;
  for (const auto& p0 : pts) {
    const double e = (p0 - mean - ctr).norm() - r;
    ss += e * e;
  }
  c.centre = ctr + mean;
  c.radius = r;
  c.rms = std::sqrt(ss / static_cast<double>(pts.size()));
  return c;
}

void ValidateParams(const ShellParams& p) {
  PB_CHECK(p.samples >= 1 && p.samples <= 1000000, "ShellParams.samples = " << p.samples);
  PB_CHECK(p.neighbourhood_radius > 0.0 && p.neighbourhood_radius < 0.5,
           "ShellParams.neighbourhood_radius = " << p.neighbourhood_radius << " m");
  PB_CHECK(p.min_neighbourhood_points >= 9,
           "ShellParams.min_neighbourhood_points = " << p.min_neighbourhood_points << " (need >= 9)");
  PB_CHECK(p.max_fit_points >= 9, "ShellParams.max_fit_points = " << p.max_fit_points);
  PB_CHECK(p.pixel_stride >= 1, "ShellParams.pixel_stride = " << p.pixel_stride);
  PB_CHECK(p.min_major_curvature >= 0.0 && p.min_curvature_ratio >= 1.0,
           "ShellParams curvature rule: " << p.min_major_curvature << " 1/m, ratio "
                                          << p.min_curvature_ratio);
  PB_CHECK(p.max_circle_rms > 0.0, "ShellParams.max_circle_rms = " << p.max_circle_rms);
  PB_CHECK(p.min_radius > 0.0, "ShellParams.min_radius = " << p.min_radius);
  PB_CHECK(p.width_margin >= 0.0 && p.gap_clearance >= 0.0 && p.height_clearance >= 0.0,
           "ShellParams margins: " << p.width_margin << ", " << p.gap_clearance << ", "
                                   << p.height_clearance);
  PB_CHECK(p.gap_start_rms >= 0.0 && p.gap_search_step > 0.0,
           "ShellParams gap search: start " << p.gap_start_rms << " rms, step " << p.gap_search_step);
  PB_CHECK(p.finger_sector > 0.0 && p.finger_sector < kPi / 2,
           "ShellParams.finger_sector = " << p.finger_sector << " rad");
  PB_CHECK(p.max_approach_turn >= 0.0 && p.max_approach_turn <= kPi && p.approach_turn_step > 0.0,
           "ShellParams approach turns: " << p.max_approach_turn << ", " << p.approach_turn_step);
  PB_CHECK(p.max_upward_approach >= -1.0 && p.max_upward_approach <= 1.0,
           "ShellParams.max_upward_approach = " << p.max_upward_approach);
  PB_CHECK(p.occlusion_tolerance >= 0.0 && p.min_observed_fraction >= 0.0 &&
               p.min_observed_fraction <= 1.0,
           "ShellParams occlusion: " << p.occlusion_tolerance << " m, " << p.min_observed_fraction);
  PB_CHECK(p.align_angle >= 0.0 && p.align_distance >= 0.0 && p.align_radius >= 0.0,
           "ShellParams alignment: " << p.align_angle << ", " << p.align_distance << ", "
                                     << p.align_radius);
  PB_CHECK(p.min_shells >= 1, "ShellParams.min_shells = " << p.min_shells);
}

std::string ShellStats::Summary() const {
  std::ostringstream os;
  os << samples << " neighbourhoods: " << few_points << " too few points, " << no_quadric
     << " no quadric, " << not_cylindrical << " not cylindrical, " << bad_circle
     << " bad circle, " << too_wide << " wider than the aperture, " << no_gap << " no gap, "
     << occluded << " occluded; " << shells << " shell(s)";
  return os.str();
}

bool FitShellAt(const RgbdFrame& frame, int u, int v, const Eigen::Vector3d& up_C,
                double finger_thickness, double finger_width, double max_opening,
                const ShellParams& P, CylindricalShell* shell, ShellStats* stats) {
  ++stats->samples;
  const float z = frame.depth.at<float>(v, u);
  if (!ValidDepth(z)) {
    ++stats->few_points;
    return false;
  }
  const CameraIntrinsics& k = frame.intrinsics;
  const Eigen::Vector3d p = k.Backproject(u, v, z);
  std::vector<Eigen::Vector3d> nb;
  GatherBall(frame, p, P.neighbourhood_radius, P.pixel_stride, &nb);
  if (static_cast<int>(nb.size()) < P.min_neighbourhood_points) {
    ++stats->few_points;
    return false;
  }
  // Step 2: Taubin quadric of the neighbourhood.
  const TaubinFitResult fit = FitTaubinQuadric(nb, P.max_fit_points);
  if (!fit.ok()) {
    ++stats->no_quadric;
    return false;
  }
  // Step 3: the axis along the minor principal curvature.
  const QuadricCurvatureFrame cf = CurvatureFrame(fit.quadric, p);
  if (!cf.ok || cf.k_major < P.min_major_curvature ||
      cf.k_major < P.min_curvature_ratio * cf.k_minor) {
    ++stats->not_cylindrical;
    return false;
  }
  const Eigen::Vector3d a = cf.dir_minor;
  const Eigen::Vector3d e1 = a.unitOrthogonal();
  const Eigen::Vector3d e2 = a.cross(e1);
  // Step 4: circle in the plane orthogonal to the axis.
  std::vector<Eigen::Vector2d> pts2;
  pts2.reserve(nb.size());
  for (const auto& q : nb) pts2.emplace_back((q - p).dot(e1), (q - p).dot(e2));
  const CircleFit circle = FitCircle(pts2);
  if (!circle.ok() || circle.rms > P.max_circle_rms || circle.radius < P.min_radius) {
    ++stats->bad_circle;
    return false;
  }
  const Eigen::Vector3d c = p + circle.centre.x() * e1 + circle.centre.y() * e2;
  // The axis lies behind the surface as the camera (at the origin of C) sees it: a convex
  // object, not the inside of a corner.
  if ((c - p).dot(p) <= 0.0) {
    ++stats->bad_circle;
    return false;
  }
  const double r_max = (max_opening - 2 * P.width_margin) / 2;
  const double r_start = circle.radius + P.gap_start_rms * circle.rms;
  if (r_start > r_max) {
    ++stats->too_wide;
    return false;
  }
  // Step 5: the gap. Scene points around the shell, in the shell's height.
  const double gap = finger_thickness + 2 * P.gap_clearance;
  const double half_h = finger_width / 2 + P.height_clearance;
  std::vector<Eigen::Vector3d> around;
  GatherBall(frame, c, r_max + gap + half_h, P.pixel_stride, &around);
  struct Radial {
    Eigen::Vector3d w;
    double rho;
  };
  std::vector<Radial> rad;
  rad.reserve(around.size());
  for (const auto& q : around) {
    const double s = (q - c).dot(a);
    if (std::abs(s) > half_h) continue;
    const Eigen::Vector3d w = (q - c) - s * a;
    const double rho = w.norm();
    if (rho > r_start && rho <= r_max + gap) rad.push_back({w, rho});
  }
  Eigen::Vector3d d0 = c - c.dot(a) * a;  // from the camera towards the axis, orthogonal to it
  if (d0.norm() < 1e-9) {
    ++stats->no_gap;
    return false;
  }
  d0.normalize();
  const double cos_sector = std::cos(P.finger_sector);
  bool any_gap = false;
  std::vector<double> turns{0.0};
  for (double t = P.approach_turn_step; t <= P.max_approach_turn + 1e-9; t += P.approach_turn_step) {
    turns.push_back(t);
    turns.push_back(-t);
  }
  std::vector<double> in_sector;
  for (double turn : turns) {
    const Eigen::Vector3d d = Eigen::AngleAxisd(turn, a) * d0;
    if (d.dot(up_C) > P.max_upward_approach) continue;
    const Eigen::Vector3d cl = a.cross(d);
    in_sector.clear();
    for (const Radial& r : rad)
      if (std::abs(r.w.dot(cl)) >= cos_sector * r.rho) in_sector.push_back(r.rho);
    std::sort(in_sector.begin(), in_sector.end());
    // Linear search: the smallest inner radius whose gap (r_in, r_in + gap] is empty.
    double r_in = -1.0;
    std::size_t next = 0;
    for (double r = r_start; r <= r_max + 1e-12; r += P.gap_search_step) {
      while (next < in_sector.size() && in_sector[next] <= r) ++next;
      if (next == in_sector.size() || in_sector[next] > r + gap) {
        r_in = r;
        break;
      }
    }
    if (r_in < 0.0) continue;
    any_gap = true;
    // Occlusion: the finger gaps must have been seen through.
    int seen = 0, total = 0;
    const double rho_s = r_in + gap / 2;
    for (int side : {-1, 1})
      for (double phi : {-P.finger_sector, 0.0, P.finger_sector})
        for (double s : {-half_h, 0.0, half_h}) {
          const Eigen::Vector3d dir = Eigen::AngleAxisd(phi, a) * (side * cl);
          const Eigen::Vector3d x = c + s * a + rho_s * dir;
          ++total;
          if (!(x.z() > 0.05)) continue;
          const Eigen::Vector2d px = k.Project(x);
          const int pu = static_cast<int>(std::lround(px.x())), pv = static_cast<int>(std::lround(px.y()));
          if (pu < 0 || pv < 0 || pu >= frame.depth.cols || pv >= frame.depth.rows) continue;
          const float zm = frame.depth.at<float>(pv, pu);
          if (ValidDepth(zm) && zm >= x.z() - P.occlusion_tolerance) ++seen;
        }
    const double frac = static_cast<double>(seen) / total;
    if (frac < P.min_observed_fraction) continue;
    shell->sample = p;
    shell->centre = c;
    shell->axis = a;
    shell->radius = circle.radius;
    shell->inner_radius = r_in;
    shell->fit_rms = circle.rms;
    shell->approach = d;
    shell->observed_fraction = frac;
    shell->points = static_cast<int>(nb.size());
    ++stats->shells;
    return true;
  }
  if (any_gap)
    ++stats->occluded;
  else
    ++stats->no_gap;
  return false;
}

ShellSearchResult SearchShells(const RgbdFrame& frame, const cv::Rect& box, double finger_thickness,
                               double finger_width, double max_opening, const ShellParams& P,
                               std::mt19937_64& rng) {
  ValidateParams(P);
  PB_CHECK(finger_thickness > 0.0 && finger_width > 0.0 && max_opening > 0.0,
           "gripper: finger thickness " << finger_thickness << ", width " << finger_width
                                        << ", opening " << max_opening);
  ShellSearchResult out;
  const cv::Rect r = box & cv::Rect(0, 0, frame.depth.cols, frame.depth.rows);
  if (r.empty()) {
    out.reason = "the box lies outside the frame";
    return out;
  }
  std::vector<int> valid;
  for (int v = r.y; v < r.y + r.height; ++v) {
    const float* row = frame.depth.ptr<float>(v);
    for (int u = r.x; u < r.x + r.width; ++u)
      if (ValidDepth(row[u])) valid.push_back(v * frame.depth.cols + u);
  }
  if (static_cast<int>(valid.size()) < P.min_neighbourhood_points) {
    std::ostringstream os;
    os << "only " << valid.size() << " pixel(s) with depth in the " << r.width << "x" << r.height
       << " box (need >= " << P.min_neighbourhood_points << ")";
    out.reason = os.str();
    return out;
  }
  const Eigen::Vector3d up_C = frame.X_BC.linear().transpose() * Eigen::Vector3d::UnitZ();
  std::uniform_int_distribution<std::size_t> pick(0, valid.size() - 1);
  for (int i = 0; i < P.samples; ++i) {
    const int idx = valid[pick(rng)];
    CylindricalShell s;
    if (FitShellAt(frame, idx % frame.depth.cols, idx / frame.depth.cols, up_C, finger_thickness,
                   finger_width, max_opening, P, &s, &out.stats))
      out.shells.push_back(s);
  }
  if (out.shells.empty()) out.reason = "no cylindrical shell: " + out.stats.Summary();
  return out;
}

std::vector<ShellHandle> GroupShells(const std::vector<CylindricalShell>& shells,
                                     const ShellParams& P) {
  ValidateParams(P);
  const int n = static_cast<int>(shells.size());
  const double cos_align = std::cos(P.align_angle);
  auto aligned = [&](int i, int j) {
    const CylindricalShell& a = shells[static_cast<std::size_t>(i)];
    const CylindricalShell& b = shells[static_cast<std::size_t>(j)];
    if (std::abs(a.axis.dot(b.axis)) < cos_align) return false;
    if (std::abs(a.radius - b.radius) > P.align_radius) return false;
    const Eigen::Vector3d d = b.centre - a.centre;
    return (d - d.dot(a.axis) * a.axis).norm() <= P.align_distance;
  };
  std::vector<char> used(static_cast<std::size_t>(n), 0);
  std::vector<ShellHandle> handles;
  while (true) {
    int best = -1;
    std::vector<int> best_members;
    for (int i = 0; i < n; ++i) {
      if (used[static_cast<std::size_t>(i)]) continue;
      std::vector<int> m;
      for (int j = 0; j < n; ++j)
        if (!used[static_cast<std::size_t>(j)] && (j == i || aligned(i, j))) m.push_back(j);
      if (m.size() > best_members.size()) {
        best = i;
        best_members = std::move(m);
      }
    }
    if (best < 0 || static_cast<int>(best_members.size()) < P.min_shells) break;
    ShellHandle h;
    h.members = best_members;
    const Eigen::Vector3d a0 = shells[static_cast<std::size_t>(best)].axis;
    Eigen::Vector3d axis = Eigen::Vector3d::Zero(), centre = Eigen::Vector3d::Zero();
    std::vector<double> radii;
    for (int j : best_members) {
      const CylindricalShell& s = shells[static_cast<std::size_t>(j)];
      axis += s.axis.dot(a0) >= 0 ? s.axis : Eigen::Vector3d(-s.axis);
      centre += s.centre;
      radii.push_back(s.radius);
      used[static_cast<std::size_t>(j)] = 1;
    }
    h.axis = axis.normalized();
    h.centre = centre / static_cast<double>(best_members.size());
    std::nth_element(radii.begin(), radii.begin() + static_cast<std::ptrdiff_t>(radii.size() / 2), radii.end());
    h.radius = radii[radii.size() / 2];
    double lo = 0.0, hi = 0.0;
    for (int j : best_members) {
      const double s = (shells[static_cast<std::size_t>(j)].centre - h.centre).dot(h.axis);
      lo = std::min(lo, s);
      hi = std::max(hi, s);
    }
    h.length = hi - lo;
    handles.push_back(std::move(h));
  }
  return handles;
}

}  // namespace pb
