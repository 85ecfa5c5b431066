#include "pipeline/perception/handle_overlay.h"

#include <opencv2/imgproc.hpp>

namespace pb {

cv::Mat DrawHandle(const RgbdFrame& f, const GraspHandle& h, const GripperSpec& g,
                   const std::string& label, const cv::Scalar& color) {
  cv::Mat img = f.rgb.clone();
  const Eigen::Isometry3d X_CB = f.X_BC.inverse();
  auto px = [&](const Eigen::Vector3d& p_B, cv::Point* out) {
    const Eigen::Vector3d p_C = X_CB * p_B;
    if (p_C.z() <= 0.01) return false;
    const Eigen::Vector2d uv = f.intrinsics.Project(p_C);
    *out = cv::Point(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y())));
    return true;
  };
  const Eigen::Vector3d c = h.position(), a = h.approach(), y = h.closing(), x = h.X_BT.linear().col(0);
  cv::Point p0, p1;
  if (px(c - 0.10 * a, &p0) && px(c, &p1)) cv::arrowedLine(img, p0, p1, color, 2, cv::LINE_AA, 0, 0.15);
  // Each pad as a rectangle in the plane of the approach and the finger width.
  for (double side : {-1.0, 1.0}) {
    const Eigen::Vector3d pad = c + side * (h.width / 2) * y;
    const double hw = g.finger_width / 2, hd = g.finger_depth / 2;
    const Eigen::Vector3d corners[4] = {pad - hw * x - hd * a, pad + hw * x - hd * a,
                                        pad + hw * x + hd * a, pad - hw * x + hd * a};
    std::vector<cv::Point> poly;
    for (const auto& k : corners) {
      cv::Point q;
      if (px(k, &q)) poly.push_back(q);
    }
    if (poly.size() == 4) cv::polylines(img, poly, true, color, 2, cv::LINE_AA);
  }
  cv::Point l, r;
  if (px(c - (h.width / 2) * y, &l) && px(c + (h.width / 2) * y, &r)) cv::line(img, l, r, color, 1, cv::LINE_AA);
  if (px(c, &p1)) {
    cv::circle(img, p1, 3, color, -1, cv::LINE_AA);
    cv::putText(img, label, p1 + cv::Point(8, -8), cv::FONT_HERSHEY_SIMPLEX, 0.5, color, 1, cv::LINE_AA);
  }
  return img;
}

}  // namespace pb
