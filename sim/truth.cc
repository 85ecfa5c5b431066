#include "sim/truth.h"

#include <cmath>

#include "pipeline/core/pose.h"

namespace pb {

std::vector<ObjectTruth> ComputeTruth(const SimState& state, const RgbdFrame& frame) {
  const SimScene& scene = state.scene();
  const CameraIntrinsics& K = frame.intrinsics;
  const Eigen::Isometry3d X_CB = frame.X_BC.inverse();
  std::vector<ObjectTruth> out;
  for (std::size_t i = 0; i < scene.objects().size(); ++i) {
    const SceneObject& o = scene.objects()[i];
    ObjectTruth t;
    t.name = o.name;
    t.shape = o.shape;
    t.size = o.size;
    t.X_BO = scene.X_WB().inverse() * state.ObjectPose(static_cast<int>(i));
    // The projection of a convex body is the convex hull of its projected surface points,
    // so the box of the projected points is the box of the silhouette.
    double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
    for (const auto& p_O : o.hull_points) {
      const Eigen::Vector3d p_C = X_CB * (t.X_BO * p_O);
      if (p_C.z() <= 1e-6) {
        t.in_front = false;
        continue;
      }
      const Eigen::Vector2d uv = K.Project(p_C);
      u0 = std::min(u0, uv.x()), v0 = std::min(v0, uv.y());
      u1 = std::max(u1, uv.x()), v1 = std::max(v1, uv.y());
    }
    // Pixel k covers [k - 0.5, k + 0.5]; it is inside when its centre is.
    t.projected_box.u_min = std::max(0, static_cast<int>(std::ceil(u0)));
    t.projected_box.v_min = std::max(0, static_cast<int>(std::ceil(v0)));
    t.projected_box.u_max = std::min(K.width - 1, static_cast<int>(std::floor(u1)));
    t.projected_box.v_max = std::min(K.height - 1, static_cast<int>(std::floor(v1)));
    out.push_back(t);
  }
  if (!frame.instance_mask.empty()) {
    for (int r = 0; r < frame.instance_mask.rows; ++r) {
      const auto* row = frame.instance_mask.ptr<std::uint16_t>(r);
      for (int c = 0; c < frame.instance_mask.cols; ++c) {
        const int k = row[c];
        if (k == 0 || k > static_cast<int>(out.size())) continue;
        ObjectTruth& t = out[k - 1];
        PixelBox& b = t.mask_box;
        if (t.visible_pixels++ == 0) b = {c, r, c, r};
        b.u_min = std::min(b.u_min, c), b.u_max = std::max(b.u_max, c);
        b.v_min = std::min(b.v_min, r), b.v_max = std::max(b.v_max, r);
      }
    }
  }
  return out;
}

namespace {
nlohmann::json BoxJson(const PixelBox& b) {
  if (b.empty()) return nullptr;
  return {b.u_min, b.v_min, b.u_max, b.v_max};
}
}  // namespace

nlohmann::json TruthToJson(const std::vector<ObjectTruth>& truth, const std::string& target,
                           const Scenario& sc, std::uint64_t seed) {
  nlohmann::json j;
  j["scenario"] = sc.name;
  j["seed"] = seed;
  j["target"] = target;
  j["frame"] = "robot base (x, y, z in m; quaternion w, x, y, z; rpy in rad)";
  j["box_format"] = "[u_min, v_min, u_max, v_max] inclusive pixel indices";
  j["objects"] = nlohmann::json::array();
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const ObjectTruth& t = truth[i];
    const ObjectConfig& oc = sc.objects[i];
    nlohmann::json o;
    o["name"] = t.name;
    o["instance_id"] = i + 1;
    o["shape"] = ToString(t.shape);
    o["size"] = {t.size.x(), t.size.y(), t.size.z()};
    if (t.shape == Shape::kCylinder || t.shape == Shape::kSphere) o["radius"] = oc.radius;
    if (t.shape == Shape::kCylinder) o["height"] = oc.height;
    if (t.shape == Shape::kMesh) o["mesh"] = oc.mesh_file.filename().string();
    o["mass"] = oc.mass;
    o["color"] = {oc.color.x(), oc.color.y(), oc.color.z()};
    const Eigen::Vector3d p = t.X_BO.translation();
    const Eigen::Quaterniond q(t.X_BO.linear());
    const Eigen::Vector3d rpy = RpyFromRotation(t.X_BO.linear());
    o["position"] = {p.x(), p.y(), p.z()};
    o["quaternion"] = {q.w(), q.x(), q.y(), q.z()};
    o["rpy"] = {rpy.x(), rpy.y(), rpy.z()};
    o["bbox"] = BoxJson(t.projected_box);
    o["mask_bbox"] = BoxJson(t.mask_box);
    o["visible_pixels"] = t.visible_pixels;
    j["objects"].push_back(o);
  }
  return j;
}

}  // namespace pb
