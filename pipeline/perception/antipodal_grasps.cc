#include "pipeline/perception/antipodal_grasps.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/perception/planner_support.h"

namespace pb {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Exit parameter s >= 0 of the ray o + s d from the box (o inside or on it); -1 if it misses.
double RayExit(const Eigen::AlignedBox3d& box, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double s_exit = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d(i)) < 1e-12) continue;
    const double bound = d(i) > 0 ? box.max()(i) : box.min()(i);
    s_exit = std::min(s_exit, (bound - o(i)) / d(i));
  }
  return std::isfinite(s_exit) && s_exit >= 0 ? s_exit : -1.0;
}

}  // namespace

void ValidateParams(const AntipodalParams& p) {
  PB_CHECK(p.samples >= 1 && p.wanted >= 1, "AntipodalParams: samples " << p.samples << ", wanted " << p.wanted);
  PB_CHECK(p.max_segment_points >= 10, "AntipodalParams.max_segment_points = " << p.max_segment_points);
  PB_CHECK(p.normal_window_px >= 1 && p.normal_radius > 0.0,
           "AntipodalParams normal window: " << p.normal_window_px << " px, " << p.normal_radius << " m");
  PB_CHECK(p.line_radius > 0.0, "AntipodalParams.line_radius = " << p.line_radius);
  PB_CHECK(p.min_axis_crossing >= 0.0 && p.min_axis_crossing <= 0.5,
           "AntipodalParams.min_axis_crossing = " << p.min_axis_crossing);
  PB_CHECK(p.min_width >= 0.0 && p.width_margin >= 0.0,
           "AntipodalParams widths: min " << p.min_width << ", margin " << p.width_margin);
  PB_CHECK(p.approach_angles >= 1 && p.approach_angles <= 360,
           "AntipodalParams.approach_angles = " << p.approach_angles);
  PB_CHECK(p.max_upward_approach >= -1.0 && p.max_upward_approach <= 1.0,
           "AntipodalParams.max_upward_approach = " << p.max_upward_approach);
  PB_CHECK(p.max_approach_from_view > 0.0 && p.max_approach_from_view <= kPi,
           "AntipodalParams.max_approach_from_view = " << p.max_approach_from_view);
  ValidateParams(p.clearance);
}

AntipodalResult AntipodalGrasps(const RgbdFrame& frame, const std::vector<int>& pixels,
                                const SceneCloud& scene, const GripperSpec& g,
                                const AntipodalParams& P, std::mt19937_64& rng) {
  ValidateParams(P);
  AntipodalResult out;
  const CameraIntrinsics& k = frame.intrinsics;
  const int W = frame.depth.cols;
  std::vector<Eigen::Vector3d> pts_B;
  std::vector<int> pix;
  for (int idx : pixels) {
    if (idx < 0 || idx >= W * frame.depth.rows) continue;
    const float z = frame.depth.at<float>(idx / W, idx % W);
    if (!ValidDepth(z)) continue;
    pts_B.push_back(frame.X_BC * k.Backproject(idx % W, idx / W, z));
    pix.push_back(idx);
  }
  if (pts_B.size() < 20) {
    out.reason = "the segment has " + std::to_string(pts_B.size()) + " point(s) with depth (need >= 20)";
    return out;
  }
  // VI.A: the gravity-aligned frame G: z up, x the camera's view made horizontal, y = z x x.
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d view = frame.X_BC.linear().col(2);
  Eigen::Vector3d gx = view - view.dot(up) * up;
  gx = gx.norm() > 1e-3 ? Eigen::Vector3d(gx.normalized()) : Eigen::Vector3d(frame.X_BC.linear().col(0));
  out.R_BG.col(0) = gx;
  out.R_BG.col(1) = up.cross(gx);
  out.R_BG.col(2) = up;
  const Eigen::Matrix3d R_GB = out.R_BG.transpose();
  for (const auto& p : pts_B) out.box_G.extend(R_GB * p);
  // VI.B-C: the object completed by symmetry about a vertical axis. A surface of revolution
  // about a vertical axis has every normal line meet that axis: the axis is the vertical line
  // nearest the horizontal projections of the normal lines (least squares, each weighted by
  // its normal's horizontal part; two faces of a box give its centre). Where the lines do
  // not cross (one flat face), the box centre as in the paper.
  Eigen::Vector3d c_G = out.box_G.center();
  {
    Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    double mean_x = 0.0;
    int used = 0;
    const std::size_t step = std::max<std::size_t>(1, pts_B.size() / 800);
    for (std::size_t i = 0; i < pts_B.size(); i += step) {
      const Eigen::Vector3d n_C = PixelNormal(frame, pix[i] % W, pix[i] / W, 3);
      if (!n_C.allFinite()) continue;
      const Eigen::Vector3d n_G = R_GB * (frame.X_BC.linear() * n_C);
      const Eigen::Vector3d q = R_GB * pts_B[i];
      const Eigen::Vector2d nh = n_G.head<2>();
      const double w = nh.squaredNorm();
      if (w < 1e-6) continue;
      const Eigen::Vector2d u = nh / std::sqrt(w);
      const Eigen::Matrix2d Pm = Eigen::Matrix2d::Identity() - u * u.transpose();
      A += w * Pm;
      b += w * Pm * q.head<2>();
      mean_x += q.x();
      ++used;
    }
    // The normal lines must cross (a curved surface, or two faces at an angle): with one
    // flat face they are parallel up to noise and fix only the coordinate along the face.
    const Eigen::Vector2d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(A).eigenvalues();
    if (used >= 10 && ev(0) >= P.min_axis_crossing * ev.sum()) {
      mean_x /= used;
      const double lambda = 1e-3 * std::max(A.trace(), 1e-9);
      const Eigen::Vector2d c = (A + lambda * Eigen::Matrix2d::Identity()).ldlt().solve(b + lambda * c_G.head<2>());
      // The axis lies behind the seen surface (farther along the view, +x of G) and within
      // the gripper's reach of the box.
      if (c.allFinite() && c.x() > mean_x - 1e-3 &&
          (c - c_G.head<2>()).norm() <= g.max_opening) {
        c_G.x() = c.x();
        c_G.y() = c.y();
        out.axis_from_normals = true;
      }
    }
  }
  out.axis_G = c_G.head<2>();
  const std::size_t stride = std::max<std::size_t>(1, 2 * pts_B.size() / static_cast<std::size_t>(P.max_segment_points));
  std::vector<Eigen::Vector3d> completed;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < pts_B.size(); i += stride) {
    const Eigen::Vector3d q = R_GB * pts_B[i];
    const Eigen::Vector3d m(2 * c_G.x() - q.x(), 2 * c_G.y() - q.y(), q.z());
    completed.push_back(pts_B[i]);
    completed.push_back(out.R_BG * m);
    out.box_G.extend(m);
    sum += q + m;
  }
  out.centroid_B = out.R_BG * (sum / static_cast<double>(completed.size()));
  // Obstacles near the object.
  double reach = 0.0;
  for (const auto& q : completed) reach = std::max(reach, (q - out.centroid_B).norm());
  const SceneCloud local = LocalScene(scene, out.centroid_B, reach + P.clearance.scene_radius);
  const Eigen::Vector3d cam = frame.X_BC.translation();
  const double max_span = g.max_opening - 2 * P.width_margin;
  std::uniform_int_distribution<std::size_t> pick(0, pts_B.size() - 1);
  for (int s = 0; s < P.samples && static_cast<int>(out.handles.size()) < P.wanted; ++s) {
    ++out.sampled;
    const std::size_t i = pick(rng);
    const Eigen::Vector3d& p = pts_B[i];
    const int u0 = pix[i] % W, v0 = pix[i] / W;
    // Normal by PCA of the depth around P, pointing towards the camera.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> nb;
    for (int dv = -P.normal_window_px; dv <= P.normal_window_px; ++dv)
      for (int du = -P.normal_window_px; du <= P.normal_window_px; ++du) {
        const int u = u0 + du, v = v0 + dv;
        if (u < 0 || v < 0 || u >= W || v >= frame.depth.rows) continue;
        const float z = frame.depth.at<float>(v, u);
        if (!ValidDepth(z)) continue;
        const Eigen::Vector3d q = frame.X_BC * k.Backproject(u, v, z);
        if ((q - p).norm() > P.normal_radius) continue;
        nb.push_back(q);
        mean += q;
      }
    if (nb.size() < 6) {
      ++out.no_normal;
      continue;
    }
    mean /= static_cast<double>(nb.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& q : nb) cov += (q - mean) * (q - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    Eigen::Vector3d n = es.eigenvectors().col(0);
    if (n.dot(cam - p) < 0) n = -n;
    // The opposite contact: where the line P - t n leaves the completed object.
    double width = -1.0;
    for (const auto& q : completed) {
      const double t = (p - q).dot(n);
      if (t <= P.min_width / 2) continue;
      if (((q - p) + t * n).norm() <= P.line_radius) width = std::max(width, t);
    }
    if (width < 0.0) width = RayExit(out.box_G, R_GB * p, R_GB * (-n));
    if (width < 0.0) {
      ++out.no_opposite;
      continue;
    }
    if (width < P.min_width) {
      ++out.too_thin;
      continue;
    }
    if (width > max_span) {
      ++out.too_wide;
      continue;
    }
    const Eigen::Vector3d mid = p - 0.5 * width * n;
    // The approach DOF about n, from the horizontal view direction (into the bin's opening)
    // outward; directions more than max_approach_from_view away from it are not tried (the
    // arm comes in through the opening the camera looks through).
    Eigen::Vector3d e1 = gx - gx.dot(n) * n;
    e1 = e1.norm() > 1e-6 ? Eigen::Vector3d(e1.normalized()) : n.unitOrthogonal();
    const Eigen::Vector3d e2 = n.cross(e1);
    const double cos_view = std::cos(P.max_approach_from_view);
    const double opening = std::min(g.max_opening, width + 2 * P.clearance.opening_margin);
    bool placed = false;
    for (int j = 0; j < P.approach_angles && !placed; ++j) {
      const int step = (j + 1) / 2 * (j % 2 ? 1 : -1);
      const double th = 2 * kPi * step / P.approach_angles;
      const Eigen::Vector3d a = std::cos(th) * e1 + std::sin(th) * e2;
      if (a.z() > P.max_upward_approach || a.dot(gx) < cos_view) continue;
      const Eigen::Isometry3d X = ToolFrame(mid, a, n);
      if (!HandleIsClear(X, opening, local, g, P.clearance)) continue;
      GraspHandle h;
      h.X_BT = X;
      h.width = width;
      h.score = -(mid - out.centroid_B).norm();
      out.handles.push_back(h);
      placed = true;
    }
    if (!placed) ++out.blocked;
  }
  std::stable_sort(out.handles.begin(), out.handles.end(),
                   [](const GraspHandle& x, const GraspHandle& y) { return x.score > y.score; });
  if (out.handles.empty()) {
    std::ostringstream os;
    os << "no antipodal grasp: " << out.sampled << " point(s) sampled, " << out.no_normal
       << " without a normal, " << out.no_opposite << " without an opposite side, " << out.too_thin
       << " thinner than " << P.min_width * 1000 << " mm, " << out.too_wide << " wider than "
       << max_span * 1000 << " mm, " << out.blocked << " with every approach blocked";
    out.reason = os.str();
  }
  return out;
}

}  // namespace pb
