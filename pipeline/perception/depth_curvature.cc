#include "pipeline/perception/depth_curvature.h"

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

#include "pipeline/core/check.h"

namespace pb {

namespace {

struct Sample {
  Eigen::Vector3f p, n;
  bool ok = false;
};

Sample At(const OrganizedGeometry& g, int u, int v) {
  Sample s;
  if (!g.HasNormal(u, v)) return s;
  const auto i = static_cast<std::size_t>(g.Index(u, v));
  const pcl::PointXYZ& p = (*g.points)[i];
  const pcl::Normal& n = (*g.normals)[i];
  s.p = {p.x, p.y, p.z};
  s.n = {n.normal_x, n.normal_y, n.normal_z};
  s.ok = true;
  return s;
}

// Difference of point and normal from the pixel to a neighbour h pixels along one image
// direction, taking the side where the normal turns less per metre: at a crease (a box edge)
// only one side crosses it, on a smooth surface both agree. False when neither side is usable.
bool Difference(const OrganizedGeometry& g, const Sample& c, int u, int v, int du, int dv, int h,
                float max_jump, Eigen::Vector3f& dp, Eigen::Vector3f& dn) {
  const float lim = max_jump * static_cast<float>(h) * c.p.z();
  float best = std::numeric_limits<float>::infinity();
  for (int side : {1, -1}) {
    const Sample a = At(g, u + side * du * h, v + side * dv * h);
    if (!a.ok) continue;
    const Eigen::Vector3f p = a.p - c.p, n = a.n - c.n;
    const float len = p.norm();
    if (!(len < lim) || len < 1e-6f) continue;
    const float ratio = n.norm() / len;
    if (ratio < best) {
      best = ratio;
      dp = p;
      dn = n;
    }
  }
  return std::isfinite(best);
}

}  // namespace

cv::Mat DepthCurvatureImage(const OrganizedGeometry& g, int window_px, double max_jump_per_m) {
  PB_CHECK(window_px >= 3 && window_px <= 31, "window_px = " << window_px << " (allowed 3..31)");
  PB_CHECK(max_jump_per_m > 0.0, "max_jump_per_m = " << max_jump_per_m);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat out(g.frame_height, g.frame_width, CV_32FC1, cv::Scalar(nan));
  if (!g.ok()) return out;
  const int h = window_px / 2;
  const float jump = static_cast<float>(max_jump_per_m);
  for (int v = g.box.y; v < g.box.br().y; ++v) {
    float* row = out.ptr<float>(v);
    for (int u = g.box.x; u < g.box.br().x; ++u) {
      const Sample c = At(g, u, v);
      if (!c.ok) continue;
      Eigen::Vector3f dpu, dnu, dpv, dnv;
      const bool hu = Difference(g, c, u, v, 1, 0, h, jump, dpu, dnu);
      const bool hv = Difference(g, c, u, v, 0, 1, h, jump, dpv, dnv);
      if (!hu && !hv) continue;
      float k = 0.0f;
      if (hu && hv) {
        // Tangent basis and the 2 x 2 shape operator from dn = S dp.
        const Eigen::Vector3f e1 = (dpu - dpu.dot(c.n) * c.n).normalized();
        const Eigen::Vector3f e2 = c.n.cross(e1);
        Eigen::Matrix2f Dp, Dn;
        Dp << e1.dot(dpu), e1.dot(dpv), e2.dot(dpu), e2.dot(dpv);
        Dn << e1.dot(dnu), e1.dot(dnv), e2.dot(dnu), e2.dot(dnv);
        const float det = Dp.determinant();
        if (std::abs(det) > 1e-3f * dpu.norm() * dpv.norm()) {
          Eigen::Matrix2f S = Dn * Dp.inverse();
          S = 0.5f * (S + S.transpose()).eval();
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix2f> es(S, Eigen::EigenvaluesOnly);
          k = es.eigenvalues().cwiseAbs().maxCoeff();
        } else {
          k = std::max(dnu.norm() / dpu.norm(), dnv.norm() / dpv.norm());
        }
      } else if (hu) {
        k = dnu.norm() / dpu.norm();
      } else {
        k = dnv.norm() / dpv.norm();
      }
      row[u] = k;
    }
  }
  return out;
}

cv::Mat DepthCurvatureImage(const RgbdFrame& frame, const cv::Rect& box, int window_px) {
  PB_CHECK(window_px >= 3 && window_px <= 31, "window_px = " << window_px << " (allowed 3..31)");
  NormalParams np;
  np.window_px = 9;  // smoother normals than the segmentation's: curvature differentiates them
  np.margin_px = std::max(np.margin_px, window_px);
  return DepthCurvatureImage(ComputeOrganizedGeometry(frame, box, np), window_px);
}

}  // namespace pb
