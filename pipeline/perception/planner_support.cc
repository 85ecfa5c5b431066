#include "pipeline/perception/planner_support.h"

#include <limits>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/pick/pick_cycle.h"

namespace pb {

StageClock::StageClock(PlanResult* out) : out_(out), t0_(WallSeconds()) {}

void StageClock::Mark(const std::string& stage) {
  const double t1 = WallSeconds();
  out_->stage_seconds.emplace_back(stage, t1 - t0_);
  t0_ = t1;
}

std::string FrameProblem(const RgbdFrame& frame) {
  const std::string cam = "frame '" + frame.camera_name + "'";
  if (frame.depth.empty()) return cam + " has no depth image";
  if (frame.rgb.empty()) return cam + " has no colour image";
  if (frame.depth.type() != CV_32FC1)
    throw InputError(cam + ": depth must be CV_32FC1 (metres), got type " +
                     std::to_string(frame.depth.type()));
  if (frame.rgb.type() != CV_8UC3)
    throw InputError(cam + ": rgb must be CV_8UC3, got type " + std::to_string(frame.rgb.type()));
  const CameraIntrinsics& k = frame.intrinsics;
  std::ostringstream os;
  if (frame.depth.size() != frame.rgb.size()) {
    os << cam << ": depth " << frame.depth.cols << "x" << frame.depth.rows << " and rgb "
       << frame.rgb.cols << "x" << frame.rgb.rows << " differ in size";
    return os.str();
  }
  if (frame.depth.cols != k.width || frame.depth.rows != k.height) {
    os << cam << ": images are " << frame.depth.cols << "x" << frame.depth.rows
       << ", the intrinsics say " << k.width << "x" << k.height;
    return os.str();
  }
  if (!(k.fx > 0.0) || !(k.fy > 0.0)) {
    os << cam << ": focal lengths fx = " << k.fx << ", fy = " << k.fy << " must be > 0";
    return os.str();
  }
  return "";
}

std::optional<Detection> DetectOrSayWhy(const RgbdFrame& frame, const std::string& target, Detector& detector,
                                        std::mt19937_64& rng, StageClock& clock, PlanResult& out) {
  if (const std::string bad = FrameProblem(frame); !bad.empty()) {
    out.target_detected = false;
    out.reason = "bad frame: " + bad;
    return std::nullopt;
  }
  DetectResult det = detector.Detect(frame, target, rng);
  clock.Mark("detector");
  if (!det.detection) {
    out.target_detected = false;
    out.reason = "not detected: " + det.reason;
  }
  return std::move(det.detection);
}

SceneCloud LocalScene(const SceneCloud& scene, const Eigen::Vector3d& centre_B, double radius) {
  PB_CHECK(radius > 0.0, "LocalScene: radius = " << radius);
  SceneCloud out;
  out.camera_B = scene.camera_B;
  out.stride = scene.stride;
  const Eigen::Vector3f c = centre_B.cast<float>();
  const float r2 = static_cast<float>(radius * radius);
  for (const auto& p : scene.points_B)
    if ((p - c).squaredNorm() <= r2) out.points_B.push_back(p);
  return out;
}

Eigen::Vector3d PixelNormal(const RgbdFrame& frame, int u, int v, int step) {
  const CameraIntrinsics& k = frame.intrinsics;
  auto point = [&](int uu, int vv, Eigen::Vector3d* p) {
    if (uu < 0 || vv < 0 || uu >= frame.depth.cols || vv >= frame.depth.rows) return false;
    const float z = frame.depth.at<float>(vv, uu);
    if (!ValidDepth(z)) return false;
    *p = k.Backproject(uu, vv, z);
    return true;
  };
  Eigen::Vector3d c, a, b, d, e;
  if (!point(u, v, &c)) return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  // Central differences where both sides exist, else one-sided.
  Eigen::Vector3d du, dv;
  const bool ra = point(u + step, v, &a), la = point(u - step, v, &b);
  if (ra && la) du = a - b;
  else if (ra) du = a - c;
  else if (la) du = c - b;
  else return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  const bool dn = point(u, v + step, &d), up = point(u, v - step, &e);
  if (dn && up) dv = d - e;
  else if (dn) dv = d - c;
  else if (up) dv = c - e;
  else return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d n = du.cross(dv);
  if (!(n.norm() > 1e-12)) return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  n.normalize();
  if (n.dot(c) > 0) n = -n;
  return n;
}

cv::Rect GrowRect(const cv::Rect& rect, int margin, int width, int height) {
  const cv::Rect grown(rect.x - margin, rect.y - margin, rect.width + 2 * margin,
                       rect.height + 2 * margin);
  return grown & cv::Rect(0, 0, width, height);
}

RectPoints PointsInRect(const RgbdFrame& frame, const cv::Rect& rect, int stride) {
  PB_CHECK(stride >= 1, "stride = " << stride);
  RectPoints out;
  const cv::Rect r = rect & cv::Rect(0, 0, frame.depth.cols, frame.depth.rows);
  const CameraIntrinsics& k = frame.intrinsics;
  for (int v = r.y; v < r.y + r.height; v += stride) {
    const float* row = frame.depth.ptr<float>(v);
    for (int u = r.x; u < r.x + r.width; u += stride) {
      const float z = row[u];
      if (!ValidDepth(z)) continue;
      out.points.push_back(k.Backproject(u, v, z).cast<float>());
      out.pixels.push_back(v * frame.depth.cols + u);
    }
  }
  return out;
}

}  // namespace pb
