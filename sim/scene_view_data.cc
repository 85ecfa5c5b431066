#include "sim/scene_view_data.h"

#include <cmath>

#include "pipeline/core/check.h"

namespace pb {

namespace {

double R4(double v) { return std::round(v * 1e4) / 1e4; }
nlohmann::json Arr(const mjtNum* p, int n) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < n; ++i) a.push_back(R4(p[i]));
  return a;
}
nlohmann::json Arr(const float* p, int n) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < n; ++i) a.push_back(R4(p[i]));
  return a;
}

}  // namespace

ViewRecorder::ViewRecorder(const SimState& state, double rate_hz) : period_(1.0 / rate_hz) {
  const SimScene& scene = state.scene();
  const mjModel* m = state.model();
  const mjData* d = state.data();
  X_WB_ = scene.X_WB();
  for (const SceneObject& o : scene.objects()) object_body_[o.name] = o.body_id;
  const int robot_root = mj_name2id(m, mjOBJ_BODY, "robot_mount");
  std::vector<bool> moving(m->nbody, false), used(m->nbody, false);
  for (int b = 1; b < m->nbody; ++b)
    moving[b] = m->body_rootid[b] == robot_root || (m->body_jntnum[b] > 0 && m->jnt_type[m->body_jntadr[b]] == mjJNT_FREE);
  nlohmann::json geoms = nlohmann::json::array();
  static const char* kTypes[] = {"plane", "hfield", "sphere", "capsule", "ellipsoid", "cylinder", "box", "mesh"};
  // The geoms as drawn: the visual model's (the physics model leaves out the seen-only ones);
  // its bodies are the physics model's.
  const mjModel* vm = scene.visual_model();
  for (int g = 0; g < vm->ngeom; ++g) {
    if (vm->geom_group[g] > 2) continue;  // collision parts and hidden planes
    const int type = vm->geom_type[g];
    if (type == mjGEOM_HFIELD || type < 0 || type > mjGEOM_MESH) continue;
    const float* rgba = vm->geom_matid[g] >= 0 ? vm->mat_rgba + 4 * vm->geom_matid[g] : vm->geom_rgba + 4 * g;
    // A textured object is drawn in its scenario colour (the page has no textures).
    float object_rgba[4];
    if (const int inst = scene.visual_geom_instance()[g]; inst > 0 && vm->geom_matid[g] >= 0 && vm->mat_texid[vm->geom_matid[g]] >= 0) {
      const Eigen::Vector3d& c = scene.scenario().objects.at(inst - 1).color;
      object_rgba[0] = static_cast<float>(c.x()), object_rgba[1] = static_cast<float>(c.y());
      object_rgba[2] = static_cast<float>(c.z()), object_rgba[3] = 1.0f;
      rgba = object_rgba;
    }
    if (rgba[3] <= 0.01f) continue;
    const int body = vm->geom_bodyid[g];
    used[body] = true;
    const char* name = mj_id2name(vm, mjOBJ_GEOM, g);
    nlohmann::json j = {{"type", kTypes[type]}, {"body", body}, {"size", Arr(vm->geom_size + 3 * g, 3)},
                        {"pos", Arr(vm->geom_pos + 3 * g, 3)}, {"quat", Arr(vm->geom_quat + 4 * g, 4)},
                        {"rgba", Arr(rgba, 4)}, {"name", name ? name : ""},
                        {"instance", scene.visual_geom_instance()[g]}};
    if (type == mjGEOM_MESH) {
      const int mesh = vm->geom_dataid[g];
      j["v"] = Arr(vm->mesh_vert + 3 * vm->mesh_vertadr[mesh], 3 * vm->mesh_vertnum[mesh]);
      nlohmann::json f = nlohmann::json::array();
      const int* face = vm->mesh_face + 3 * vm->mesh_faceadr[mesh];
      for (int k = 0; k < 3 * vm->mesh_facenum[mesh]; ++k) f.push_back(face[k]);
      j["f"] = f;
    }
    geoms.push_back(std::move(j));
  }
  nlohmann::json bodies = nlohmann::json::array();
  for (int b = 0; b < m->nbody; ++b) {
    bodies.push_back({{"pos", Arr(d->xpos + 3 * b, 3)}, {"quat", Arr(d->xquat + 4 * b, 4)}, {"moving", moving[b] && used[b]}});
    if (moving[b] && used[b]) moving_.push_back(b);
  }
  const BinGeometry& bin = scene.bin();
  const Eigen::Vector3d c = bin.X_WN * Eigen::Vector3d(0, 0, 0.05);
  // In front of the opening (N: x into the bin), a little to the side, below the shelf above.
  const Eigen::Vector3d eye = bin.X_WN * Eigen::Vector3d(-0.8, -0.2, 0.5);
  geometry_ = {{"geoms", geoms}, {"bodies", bodies}, {"moving", moving_},
               {"look_at", {R4(c.x()), R4(c.y()), R4(c.z())}}, {"eye", {R4(eye.x()), R4(eye.y()), R4(eye.z())}}};
  Sample(state, true);
}

void ViewRecorder::Sample(const SimState& state, bool force) {
  const double t = state.time();
  if (!force && t - last_ < period_ - 1e-9) return;
  last_ = t;
  const mjData* d = state.data();
  nlohmann::json p = nlohmann::json::array();
  for (int b : moving_) {
    for (int k = 0; k < 3; ++k) p.push_back(R4(d->xpos[3 * b + k]));
    for (int k = 0; k < 4; ++k) p.push_back(R4(d->xquat[4 * b + k]));
  }
  frames_.push_back({{"t", R4(t)}, {"p", p}});
}

void ViewRecorder::SetCloud(const RgbdFrame& f, int stride) {
  nlohmann::json p = nlohmann::json::array(), c = nlohmann::json::array();
  const Eigen::Isometry3d X_WC = X_WB_ * f.X_BC;
  for (int v = 0; v < f.depth.rows; v += stride)
    for (int u = 0; u < f.depth.cols; u += stride) {
      const float z = f.depth.at<float>(v, u);
      if (!std::isfinite(z) || z <= 0) continue;
      const Eigen::Vector3d p_C((u - f.intrinsics.cx) * z / f.intrinsics.fx, (v - f.intrinsics.cy) * z / f.intrinsics.fy, z);
      const Eigen::Vector3d p_W = X_WC * p_C;
      for (int k = 0; k < 3; ++k) p.push_back(R4(p_W[k]));
      const cv::Vec3b rgb = f.rgb.at<cv::Vec3b>(v, u);
      for (int k = 0; k < 3; ++k) c.push_back(rgb[k]);
    }
  cloud_ = {{"p", p}, {"c", c}};
}

void ViewRecorder::SetHandles(const std::vector<GraspHandle>& handles, int chosen, int max_handles) {
  handles_ = nlohmann::json::array();
  for (int i = 0; i < static_cast<int>(handles.size()); ++i) {
    if (i >= max_handles && i != chosen) continue;
    const Eigen::Isometry3d X_WT = X_WB_ * handles[i].X_BT;
    const Eigen::Quaterniond q(X_WT.linear());
    handles_.push_back({{"pos", {R4(X_WT.translation().x()), R4(X_WT.translation().y()), R4(X_WT.translation().z())}},
                        {"quat", {R4(q.w()), R4(q.x()), R4(q.y()), R4(q.z())}},
                        {"width", R4(handles[i].width)}, {"rank", i}, {"chosen", i == chosen}});
  }
}

void ViewRecorder::SetInfo(const std::string& title, const std::string& target, const std::string& outcome) {
  info_ = {{"title", title}, {"target", target}, {"outcome", outcome}};
  if (auto it = object_body_.find(target); it != object_body_.end()) info_["target_body"] = it->second;
}

nlohmann::json ViewRecorder::ToJson() const {
  nlohmann::json j = {{"format", "pickbench-view"}, {"version", 1}, {"info", info_}, {"geometry", geometry_},
                      {"handles", handles_}, {"frames", frames_}};
  if (!cloud_.is_null()) j["cloud"] = cloud_;
  return j;
}

}  // namespace pb
