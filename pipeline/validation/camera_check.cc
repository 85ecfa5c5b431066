#include "pipeline/validation/camera_check.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "pipeline/core/check.h"

namespace pb {
namespace {

struct Hit {
  double t = std::numeric_limits<double>::infinity();
  int board = -1, face = 255;
};

// Ray o + t d (B) against a box: the slab test in the box frame, the entry face.
void RayBox(const Eigen::Vector3d& o_B, const Eigen::Vector3d& d_B, const CellBox& b, int index, Hit& best) {
  const Eigen::Isometry3d X_OB = b.X_BO.inverse();
  const Eigen::Vector3d o = X_OB * o_B, d = X_OB.linear() * d_B;
  double t0 = 0, t1 = best.t;
  int face = 255;
  for (int a = 0; a < 3; ++a) {
    const double h = b.half_extents[a];
    if (std::abs(d[a]) < 1e-12) {
      if (std::abs(o[a]) > h) return;
      continue;
    }
    double ta = (-h - o[a]) / d[a], tb = (h - o[a]) / d[a];
    int fa = 2 * a + 0, fb = 2 * a + 1;
    if (ta > tb) std::swap(ta, tb), std::swap(fa, fb);
    if (ta > t0) t0 = ta, face = fa;
    t1 = std::min(t1, tb);
    if (t0 > t1) return;
  }
  if (face == 255 || t0 >= best.t) return;  // starts inside, or farther than the best
  best = {t0, index, face};
}

// The plane of a box face in B: n . p = c.
void FacePlane(const CellBox& b, int face, Eigen::Vector3d& n, double& c) {
  const int a = face / 2;
  const double s = face % 2 ? 1.0 : -1.0;
  n = s * b.X_BO.linear().col(a);
  c = n.dot(b.X_BO.translation()) + b.half_extents[a];
}

struct PlaneResidual {
  PlaneResidual(const Eigen::Vector3d& p_C, const Eigen::Vector3d& n_C, double c_C) : p(p_C), n(n_C), c(c_C) {}
  // params: angle-axis (3) and translation (3) of X_CC; the plane is given in the predicted
  // camera frame, so n . (R p + t) - c is the point's distance to it.
  template <class T>
  bool operator()(const T* const w, const T* const t, T* r) const {
    const T pt[3] = {T(p.x()), T(p.y()), T(p.z())};
    T q[3];
    ceres::AngleAxisRotatePoint(w, pt, q);
    r[0] = T(n.x()) * (q[0] + t[0]) + T(n.y()) * (q[1] + t[1]) + T(n.z()) * (q[2] + t[2]) - T(c);
    return true;
  }
  Eigen::Vector3d p, n;
  double c;
};

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

CellDepthRender RenderCellDepth(const CellGeometry& cell, const CameraIntrinsics& K, const Eigen::Isometry3d& X_BC,
                                double max_range, int stride) {
  PB_CHECK(stride >= 1 && max_range > 0, "stride " << stride << ", max_range " << max_range);
  CellDepthRender r;
  r.stride = stride;
  const int w = (K.width + stride - 1) / stride, h = (K.height + stride - 1) / stride;
  r.depth = cv::Mat(h, w, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  r.board = cv::Mat(h, w, CV_32SC1, cv::Scalar(-1));
  r.face = cv::Mat(h, w, CV_8UC1, cv::Scalar(255));
  const Eigen::Vector3d o = X_BC.translation();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector3d ray_C = K.Backproject(x * stride, y * stride, 1.0);  // z = 1
      const Eigen::Vector3d d = X_BC.linear() * ray_C;
      Hit best;
      best.t = max_range;
      for (std::size_t i = 0; i < cell.boxes.size(); ++i) RayBox(o, d, cell.boxes[i], static_cast<int>(i), best);
      if (best.board < 0) continue;
      r.depth.at<float>(y, x) = static_cast<float>(best.t);  // t along a ray with z_C = 1 is the depth
      r.board.at<int>(y, x) = best.board;
      r.face.at<unsigned char>(y, x) = static_cast<unsigned char>(best.face);
    }
  return r;
}

CameraCheck CheckCameraAgainstCell(const cv::Mat& recorded, const CameraIntrinsics& K, const Eigen::Isometry3d& X_BC,
                                   const CellGeometry& cell, const CameraCheckConfig& cfg) {
  PB_CHECK(recorded.type() == CV_32FC1 && recorded.rows == K.height && recorded.cols == K.width,
           "the recorded depth must be CV_32FC1 of " << K.width << "x" << K.height << ", got " << recorded.cols
                                                     << "x" << recorded.rows);
  CameraCheck out;
  auto residuals = [&](const Eigen::Isometry3d& X, std::vector<double>* abs_r) {
    const CellDepthRender r = RenderCellDepth(cell, K, X, cfg.max_range, cfg.stride);
    for (int y = 0; y < r.depth.rows; ++y)
      for (int x = 0; x < r.depth.cols; ++x) {
        const float zr = r.depth.at<float>(y, x), zm = recorded.at<float>(y * cfg.stride, x * cfg.stride);
        if (std::isnan(zr) || !std::isfinite(zm) || zm <= 0) continue;
        abs_r->push_back(std::abs(static_cast<double>(zm) - zr));
      }
    return r;
  };
  std::vector<double> before;
  residuals(X_BC, &before);
  out.pixels = static_cast<int>(before.size());
  if (before.empty()) throw InputError("the recorded frame shows none of the cell's boards where the cell file predicts them");
  out.median_abs = Median(before);
  out.within_1cm = static_cast<double>(std::count_if(before.begin(), before.end(), [](double a) { return a < 0.01; })) /
                   before.size();

  double w[3] = {0, 0, 0}, t[3] = {0, 0, 0};
  auto correction = [&] {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    const Eigen::Vector3d wv(w[0], w[1], w[2]);
    if (wv.norm() > 0) X.linear() = Eigen::AngleAxisd(wv.norm(), wv.normalized()).toRotationMatrix();
    X.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
    return X;
  };
  for (double gate : cfg.gates) {
    const Eigen::Isometry3d X_BCe = X_BC * correction();
    const CellDepthRender r = RenderCellDepth(cell, K, X_BCe, cfg.max_range, cfg.stride);
    ceres::Problem problem;
    int n = 0;
    const Eigen::Isometry3d X_CB = X_BC.inverse();
    for (int y = 0; y < r.depth.rows; ++y)
      for (int x = 0; x < r.depth.cols; ++x) {
        const float zr = r.depth.at<float>(y, x), zm = recorded.at<float>(y * cfg.stride, x * cfg.stride);
        if (std::isnan(zr) || !std::isfinite(zm) || zm <= 0 || std::abs(zm - zr) > gate) continue;
        Eigen::Vector3d n_B;
        double c_B;
        FacePlane(cell.boxes[r.board.at<int>(y, x)], r.face.at<unsigned char>(y, x), n_B, c_B);
        // The plane in the predicted camera frame C0: n_C . p_C0 = c_C.
        const Eigen::Vector3d n_C = X_CB.linear() * n_B;
        const double c_C = c_B - n_B.dot(X_BC.translation());
        const Eigen::Vector3d p_C = K.Backproject(x * cfg.stride, y * cfg.stride, zm);
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PlaneResidual, 1, 3, 3>(new PlaneResidual(p_C, n_C, c_C)),
                                 new ceres::HuberLoss(cfg.huber), w, t);
        ++n;
      }
    out.inliers = n;
    if (n < 12) break;
    ceres::Solver::Options opt;
    opt.linear_solver_type = ceres::DENSE_QR;
    opt.max_num_iterations = 30;
    opt.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(opt, &problem, &summary);
    out.solver = summary.BriefReport();
  }
  out.X_CC = correction();
  out.translation_error = out.X_CC.translation().norm();
  out.rotation_error = Eigen::AngleAxisd(out.X_CC.linear()).angle();
  std::vector<double> after;
  residuals(X_BC * out.X_CC, &after);
  out.median_abs_after = Median(after);
  return out;
}

}  // namespace pb
