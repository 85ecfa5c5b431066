#include "sim/target_choice.h"

#include <opencv2/imgproc.hpp>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/core/random.h"

namespace pb {

std::vector<ObjectVisibility> MeasureVisibility(const SimState& state, Renderer& renderer) {
  const SimScene& scene = state.scene();
  const Renderer::MaskView frame = renderer.RenderInstanceMask(state, scene.wrist_camera_id());
  const CameraIntrinsics& K = frame.intrinsics;
  const Eigen::Isometry3d X_CW = (scene.X_WB() * frame.X_BC).inverse();
  const int n = static_cast<int>(scene.objects().size());
  std::vector<ObjectVisibility> out(n);
  for (int i = 0; i < n; ++i) {
    const SceneObject& o = scene.objects()[i];
    out[i].name = o.name;
    const Eigen::Isometry3d X_CO = X_CW * state.ObjectPose(i);
    std::vector<cv::Point> uv;
    bool behind = false;
    for (const auto& p_O : o.hull_points) {
      const Eigen::Vector3d p_C = X_CO * p_O;
      if (p_C.z() <= 1e-3) {
        behind = true;
        break;
      }
      const Eigen::Vector2d q = K.Project(p_C);
      // Far outside the image only clips; keep the polygon within int range.
      uv.emplace_back(static_cast<int>(std::lround(std::clamp(q.x(), -1e5, 1e5))),
                      static_cast<int>(std::lround(std::clamp(q.y(), -1e5, 1e5))));
    }
    if (behind || uv.size() < 3) continue;
    std::vector<cv::Point> hull;
    cv::convexHull(uv, hull);
    cv::Mat sil = cv::Mat::zeros(K.height, K.width, CV_8UC1);
    cv::fillConvexPoly(sil, hull, cv::Scalar(255));
    out[i].silhouette_pixels = cv::countNonZero(sil);
  }
  for (int r = 0; r < frame.instance_mask.rows; ++r) {
    const auto* row = frame.instance_mask.ptr<std::uint16_t>(r);
    for (int c = 0; c < frame.instance_mask.cols; ++c)
      if (row[c] > 0 && row[c] <= n) ++out[row[c] - 1].visible_pixels;
  }
  for (auto& v : out)
    v.fraction = v.silhouette_pixels > 0 ? std::min(1.0, static_cast<double>(v.visible_pixels) / v.silhouette_pixels) : 0.0;
  return out;
}

std::string ChooseTarget(const SimState& state, Renderer& renderer, std::uint64_t seed,
                         const std::vector<int>& candidates) {
  const Scenario& sc = state.scene().scenario();
  const double need = sc.target.min_visible;
  const std::vector<ObjectVisibility> vis = MeasureVisibility(state, renderer);
  auto percent = [](double f) {
    std::ostringstream os;
    os.precision(3);
    os << 100 * f << " %";
    return os.str();
  };
  if (!sc.target.random()) {
    for (const auto& v : vis) {
      if (v.name != sc.target.name) continue;
      if (v.fraction + 1e-12 < need)
        throw TargetHiddenError(sc.Where("target") + ": target '" + v.name + "' shows " + percent(v.fraction) +
                                " of its surface to the wrist camera (" + std::to_string(v.visible_pixels) + " of " +
                                std::to_string(v.silhouette_pixels) + " px), less than target.min_visible " +
                                percent(need));
      return v.name;
    }
    throw InputError(sc.Where("target") + ": no object named '" + sc.target.name + "'");
  }
  std::vector<int> seen;
  for (int i : candidates)
    if (vis.at(i).fraction + 1e-12 >= need) seen.push_back(i);
  if (seen.empty()) {
    std::ostringstream os;
    os << sc.Where("target") << ": no object shows target.min_visible " << percent(need)
       << " of its surface to the wrist camera:";
    for (int i : candidates) os << " " << vis[i].name << " " << percent(vis[i].fraction);
    throw TargetHiddenError(os.str());
  }
  std::mt19937_64 trng = DeriveRng(seed, RngStream::kTarget);
  return vis[seen[std::uniform_int_distribution<std::size_t>(0, seen.size() - 1)(trng)]].name;
}

}  // namespace pb
