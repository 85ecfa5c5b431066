// Off-screen RGB-D rendering of a SimState through OSMesa: colour, metric depth (converted
// exactly from the non-linear depth buffer), the per-pixel object-instance mask, the
// intrinsics and the camera pose in the robot base frame. No window or display is needed.
// It draws the scene's visual model (every geom, seen-only ones included) at the body poses of
// the state, which steps the physics model (sim/scene.h, "Two models" in sim/README.md).
//
// One Renderer owns one OSMesa context and one mjrContext; use one per worker thread. The
// context is made current on the calling thread at every Render call.
#pragma once

#include <memory>
#include <random>
#include <vector>

#include "pipeline/core/rgbd_frame.h"
#include "sim/sim_state.h"

namespace pb {

// Lights as rendered: the scenario's lights after seeded variation.
struct RenderLight {
  Eigen::Vector3d pos;
  double diffuse = 0.6;
};

// The scenario's lights varied by LightVariationConfig with draws from `rng`.
std::vector<RenderLight> VaryLights(const Scenario& scenario, std::mt19937_64& rng);

class Renderer {
 public:
  // Creates the OSMesa and MuJoCo rendering contexts for scenes of this model's size.
  explicit Renderer(const SimScene& scene);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders camera `camera_id` (a MuJoCo camera id) of the current state: ideal depth (NaN
  // where nothing was hit within the far plane), instance mask from a segmentation pass.
  RgbdFrame Render(const SimState& state, int camera_id, const std::vector<RenderLight>& lights);
  // The instance mask alone (CV_16UC1, as RgbdFrame::instance_mask) with the intrinsics and
  // X_BC of camera `camera_id`: Render's segmentation pass without its colour pass (no lights,
  // no shadows), for what only needs to know which object shows where (sim/target_choice.h).
  struct MaskView {
    cv::Mat instance_mask;
    CameraIntrinsics intrinsics;
    Eigen::Isometry3d X_BC = Eigen::Isometry3d::Identity();
  };
  MaskView RenderInstanceMask(const SimState& state, int camera_id);
  // Colour only (RGB, CV_8UC3) at width x height, at most the scene's image size: one render
  // pass over fewer pixels, for the strips of a trial's grasp (sim/trial_recorder.h).
  cv::Mat RenderColour(const SimState& state, int camera_id, const std::vector<RenderLight>& lights, int width,
                       int height);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pb
