#include "sim/renderer.h"

#include <GL/osmesa.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "pipeline/core/check.h"
#include "pipeline/core/pose.h"

namespace pb {

std::vector<RenderLight> VaryLights(const Scenario& sc, std::mt19937_64& rng) {
  std::vector<RenderLight> out;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const LightConfig& l : sc.lights) {
    RenderLight r;
    // Draw all four numbers even when a variation is zero, so streams stay aligned.
    const double k = u(rng), dx = u(rng), dy = u(rng), dz = u(rng);
    r.diffuse = std::clamp(l.diffuse * (1 + sc.light_variation.intensity * k), 0.0, 1.0);
    r.pos = l.pos + sc.light_variation.position * Eigen::Vector3d(dx, dy, dz);
    out.push_back(r);
  }
  return out;
}

struct Renderer::Impl {
  OSMesaContext osmesa = nullptr;
  std::vector<unsigned char> buffer;  // the OSMesa default framebuffer (unused: we render off-screen)
  int width = 0, height = 0;
  mjvScene scn;
  mjvCamera cam;
  mjvOption opt;
  mjrContext con;
  std::vector<unsigned char> rgb_raw, seg_raw;
  std::vector<float> depth_raw;
  // The scene's visual model and, when it is not the physics model, its data: the physics
  // state's body, camera, light and site poses, and every geom placed on its body from them.
  const mjModel* vm = nullptr;
  mjData* vd = nullptr;

  // The data to draw the state from: the state's own when the models are one, else vd.
  mjData* Pose(const SimState& state) {
    const mjModel* m = state.model();
    // mjv_updateScene only reads the data; MuJoCo's API takes it non-const.
    mjData* d = const_cast<mjData*>(state.data());
    if (!vd) return d;
    PB_CHECK(state.scene().visual_model() == vm, "renderer was made for another scene");
    auto copy = [](mjtNum* to, const mjtNum* from, int n) { std::memcpy(to, from, sizeof(mjtNum) * n); };
    vd->time = d->time;
    copy(vd->qpos, d->qpos, m->nq);
    copy(vd->xpos, d->xpos, 3 * m->nbody);
    copy(vd->xquat, d->xquat, 4 * m->nbody);
    copy(vd->xmat, d->xmat, 9 * m->nbody);
    copy(vd->xipos, d->xipos, 3 * m->nbody);
    copy(vd->ximat, d->ximat, 9 * m->nbody);
    copy(vd->cam_xpos, d->cam_xpos, 3 * m->ncam);
    copy(vd->cam_xmat, d->cam_xmat, 9 * m->ncam);
    copy(vd->light_xpos, d->light_xpos, 3 * m->nlight);
    copy(vd->light_xdir, d->light_xdir, 3 * m->nlight);
    copy(vd->site_xpos, d->site_xpos, 3 * m->nsite);
    copy(vd->site_xmat, d->site_xmat, 9 * m->nsite);
    // Each geom on its body, as mj_kinematics places the physics model's geoms.
    for (int g = 0; g < vm->ngeom; ++g)
      mj_local2Global(vd, vd->geom_xpos + 3 * g, vd->geom_xmat + 9 * g, vm->geom_pos + 3 * g, vm->geom_quat + 4 * g,
                      vm->geom_bodyid[g], vm->geom_sameframe[g]);
    return vd;
  }

  void MakeCurrent() {
    PB_CHECK(OSMesaMakeCurrent(osmesa, buffer.data(), GL_UNSIGNED_BYTE, width, height),
             "OSMesaMakeCurrent failed");
  }
  // Makes the context current and the scene of camera `camera_id` at the state's pose.
  void UpdateScene(const SimState& state, int camera_id) {
    PB_CHECK(camera_id >= 0 && camera_id < vm->ncam, "no camera with id " << camera_id);
    PB_CHECK(vm->vis.global.offwidth == width && vm->vis.global.offheight == height,
             "renderer was made for another image size");
    mjData* d = Pose(state);
    MakeCurrent();
    cam.type = mjCAMERA_FIXED;
    cam.fixedcamid = camera_id;
    mjv_updateScene(vm, d, &opt, nullptr, &cam, mjCAT_ALL, &scn);
  }
  // Segmentation pass into seg_raw: each visual geom drawn in the colour of its index in
  // scn.geoms + 1.
  void SegmentationPass() {
    const mjrRect vp{0, 0, width, height};
    scn.flags[mjRND_SEGMENT] = 1;
    scn.flags[mjRND_IDCOLOR] = 1;
    mjr_render(vp, &scn, &con);
    mjr_readPixels(seg_raw.data(), nullptr, vp, &con);
    scn.flags[mjRND_SEGMENT] = 0;
    scn.flags[mjRND_IDCOLOR] = 0;
  }
  // The instance (scene object index + 1, 0 for the rest) of the segmentation pass's pixel i.
  std::uint16_t Instance(const SimState& state, std::size_t i) const {
    const int id = seg_raw[3 * i] + 256 * seg_raw[3 * i + 1] + 65536 * seg_raw[3 * i + 2];
    if (id <= 0 || id - 1 >= scn.ngeom) return 0;
    const mjvGeom& g = scn.geoms[id - 1];
    if (g.objtype != mjOBJ_GEOM || g.objid < 0 || g.objid >= vm->ngeom) return 0;
    return static_cast<std::uint16_t>(state.scene().visual_geom_instance()[g.objid]);
  }
  // The pinhole intrinsics and X_BC of camera `camera_id` at the state's pose.
  void CameraView(const SimState& state, int camera_id, CameraIntrinsics& K, Eigen::Isometry3d& X_BC) const {
    const mjModel* m = state.model();
    const mjData* d = state.data();
    K.width = width;
    K.height = height;
    const double fovy = m->cam_fovy[camera_id] * M_PI / 180.0;
    K.fy = height / 2.0 / std::tan(fovy / 2);
    K.fx = K.fy;  // MuJoCo cameras have square pixels
    K.cx = (width - 1) / 2.0;
    K.cy = (height - 1) / 2.0;
    const mjtNum* p = d->cam_xpos + 3 * camera_id;
    const mjtNum* R = d->cam_xmat + 9 * camera_id;
    Eigen::Matrix3d R_WM;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) R_WM(a, b) = R[3 * a + b];
    // MuJoCo's camera looks along -z with y up; the optical frame is rotated by diag(1,-1,-1).
    const Eigen::Isometry3d X_WC =
        MakeIsometry(Eigen::Vector3d(p[0], p[1], p[2]), R_WM * Eigen::Vector3d(1, -1, -1).asDiagonal());
    X_BC = state.scene().X_WB().inverse() * X_WC;
  }
};

Renderer::Renderer(const SimScene& scene) : impl_(std::make_unique<Impl>()) {
  const mjModel* m = scene.visual_model();
  Impl& s = *impl_;
  s.vm = m;
  if (m != scene.model()) {
    s.vd = mj_makeData(m);
    PB_CHECK(s.vd != nullptr, "mj_makeData failed for the visual model");
  }
  s.width = m->vis.global.offwidth;
  s.height = m->vis.global.offheight;
  s.osmesa = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  PB_CHECK(s.osmesa != nullptr, "OSMesaCreateContextExt failed (is libosmesa6 installed?)");
  s.buffer.resize(static_cast<std::size_t>(s.width) * s.height * 4);
  s.MakeCurrent();
  mjv_defaultScene(&s.scn);
  mjv_defaultCamera(&s.cam);
  mjv_defaultOption(&s.opt);
  mjr_defaultContext(&s.con);
  mjv_makeScene(m, &s.scn, 4000);
  mjr_makeContext(m, &s.con, mjFONTSCALE_100);
  mjr_setBuffer(mjFB_OFFSCREEN, &s.con);
  PB_CHECK(s.con.currentBuffer == mjFB_OFFSCREEN, "no off-screen buffer");
  PB_CHECK(s.con.offWidth >= s.width && s.con.offHeight >= s.height,
           "off-screen buffer " << s.con.offWidth << "x" << s.con.offHeight << " too small");
  // Visual geoms only: collision geoms live in group 3.
  for (int g = 0; g < mjNGROUP; ++g) s.opt.geomgroup[g] = g <= 2;
  const std::size_t n = static_cast<std::size_t>(s.width) * s.height;
  s.rgb_raw.resize(3 * n);
  s.seg_raw.resize(3 * n);
  s.depth_raw.resize(n);
}

Renderer::~Renderer() {
  if (!impl_) return;
  if (impl_->osmesa) {
    impl_->MakeCurrent();
    mjr_freeContext(&impl_->con);
    mjv_freeScene(&impl_->scn);
    OSMesaDestroyContext(impl_->osmesa);
  }
  if (impl_->vd) mj_deleteData(impl_->vd);
}

RgbdFrame Renderer::Render(const SimState& state, int camera_id,
                           const std::vector<RenderLight>& lights) {
  Impl& s = *impl_;
  const mjModel* m = s.vm;
  s.UpdateScene(state, camera_id);
  const mjrRect vp{0, 0, s.width, s.height};
  // Apply the varied lights: the headlight (ambient only) comes first when enabled.
  for (int i = 0, k = 0; i < s.scn.nlight; ++i) {
    if (s.scn.lights[i].headlight) continue;
    if (k < static_cast<int>(lights.size())) {
      for (int c = 0; c < 3; ++c) {
        s.scn.lights[i].pos[c] = static_cast<float>(lights[k].pos[c]);
        s.scn.lights[i].diffuse[c] = static_cast<float>(lights[k].diffuse);
      }
    }
    ++k;
  }
  s.scn.flags[mjRND_SEGMENT] = 0;
  s.scn.flags[mjRND_IDCOLOR] = 0;
  mjr_render(vp, &s.scn, &s.con);
  mjr_readPixels(s.rgb_raw.data(), s.depth_raw.data(), vp, &s.con);
  s.SegmentationPass();

  RgbdFrame f;
  f.rgb.create(s.height, s.width, CV_8UC3);
  f.depth.create(s.height, s.width, CV_32FC1);
  f.instance_mask.create(s.height, s.width, CV_16UC1);
  const double extent = m->stat.extent;
  const double znear = m->vis.map.znear * extent, zfar = m->vis.map.zfar * extent;
  const float kNaN = std::numeric_limits<float>::quiet_NaN();
  for (int r = 0; r < s.height; ++r) {
    // OpenGL rows run bottom-up.
    const int src_row = s.height - 1 - r;
    auto* rgb = f.rgb.ptr<cv::Vec3b>(r);
    auto* dep = f.depth.ptr<float>(r);
    auto* ins = f.instance_mask.ptr<std::uint16_t>(r);
    for (int c = 0; c < s.width; ++c) {
      const std::size_t i = static_cast<std::size_t>(src_row) * s.width + c;
      rgb[c] = cv::Vec3b(s.rgb_raw[3 * i], s.rgb_raw[3 * i + 1], s.rgb_raw[3 * i + 2]);
      const double db = s.depth_raw[i];
      // Metric depth from the depth buffer: z = znear / (1 - d (1 - znear / zfar)).
      dep[c] = db >= 1.0 ? kNaN : static_cast<float>(znear / (1.0 - db * (1.0 - znear / zfar)));
      ins[c] = s.Instance(state, i);
    }
  }
  s.CameraView(state, camera_id, f.intrinsics, f.X_BC);
  const char* name = mj_id2name(m, mjOBJ_CAMERA, camera_id);
  f.camera_name = name ? name : "camera" + std::to_string(camera_id);
  f.stamp = state.data()->time;
  return f;
}

Renderer::MaskView Renderer::RenderInstanceMask(const SimState& state, int camera_id) {
  Impl& s = *impl_;
  s.UpdateScene(state, camera_id);
  s.SegmentationPass();
  MaskView v;
  v.instance_mask.create(s.height, s.width, CV_16UC1);
  for (int r = 0; r < s.height; ++r) {
    const int src_row = s.height - 1 - r;  // OpenGL rows run bottom-up
    auto* ins = v.instance_mask.ptr<std::uint16_t>(r);
    for (int c = 0; c < s.width; ++c) ins[c] = s.Instance(state, static_cast<std::size_t>(src_row) * s.width + c);
  }
  s.CameraView(state, camera_id, v.intrinsics, v.X_BC);
  return v;
}

cv::Mat Renderer::RenderColour(const SimState& state, int camera_id, const std::vector<RenderLight>& lights,
                               int width, int height) {
  Impl& s = *impl_;
  PB_CHECK(width >= 1 && height >= 1 && width <= s.width && height <= s.height,
           "colour render of " << width << "x" << height << " exceeds " << s.width << "x" << s.height);
  s.UpdateScene(state, camera_id);
  const mjrRect vp{0, 0, width, height};
  for (int i = 0, k = 0; i < s.scn.nlight; ++i) {
    if (s.scn.lights[i].headlight) continue;
    if (k < static_cast<int>(lights.size()))
      for (int c = 0; c < 3; ++c) {
        s.scn.lights[i].pos[c] = static_cast<float>(lights[k].pos[c]);
        s.scn.lights[i].diffuse[c] = static_cast<float>(lights[k].diffuse);
      }
    ++k;
  }
  s.scn.flags[mjRND_SEGMENT] = 0;
  s.scn.flags[mjRND_IDCOLOR] = 0;
  mjr_render(vp, &s.scn, &s.con);
  mjr_readPixels(s.rgb_raw.data(), nullptr, vp, &s.con);
  cv::Mat rgb(height, width, CV_8UC3);
  for (int r = 0; r < height; ++r) {
    const unsigned char* src = s.rgb_raw.data() + 3 * static_cast<std::size_t>(height - 1 - r) * width;
    std::memcpy(rgb.ptr(r), src, 3 * static_cast<std::size_t>(width));
  }
  return rgb;
}

}  // namespace pb
