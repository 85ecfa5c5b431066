// Planner `gmm_handles`: the method of Kundu et al. 2021 ("A novel method for finding grasping
// handles in a clutter using RGBD Gaussian mixture models") from an RGB-D frame and the name
// of the target, with no simulator access:
//   detector box -> normals and region growing (+ merging) in the box
//   -> colour + curvature GMM mask of the target -> segments restricted to the mask
//   -> primitive shape rules -> two-finger handle search with clearance against the scene.
// With `use_gmm = false` the segments of the whole box go to the shape rules (the ablation of
// the paper's Fig. 5).
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "pipeline/perception/depth_curvature.h"
#include "pipeline/perception/detector.h"
#include "pipeline/perception/detector_factory.h"
#include "pipeline/perception/gmm.h"
#include "pipeline/perception/handle_search.h"
#include "pipeline/perception/primitive_shape.h"
#include "pipeline/perception/surface_segments.h"
#include "pipeline/perception/planner.h"

namespace pb {

struct GmmHandlesConfig {
  std::string detector = "truth_box";  // truth_box | histogram
  DetectorOptions detector_options;    // instance ids (truth_box), model file (histogram)
  bool use_gmm = true;
  std::filesystem::path gmm_model;     // GmmModelSet file (pickbench train-gmm)
  NormalParams normals;
  SegmentationParams segmentation;
  int curvature_window_px = 15;        // DepthCurvatureImage window of the GMM feature d
  SegmentParams gmm;                   // P_target threshold (0.5) and prior
  PrimitiveParams primitive;
  HandleSearchParams handles;
  int scene_stride = 2;                // pixels between scene points of the clearance check
};

// Everything the last Plan() computed, for images and diagnostics.
struct GmmHandlesDebug {
  std::optional<Detection> detection;
  SegmentationResult segments;    // region growing + merging in the box
  TargetSegmentation gmm;         // empty mats when use_gmm is off
  SegmentationResult target_segments;  // segments restricted to the GMM mask
  PrimitiveFit fit;
  HandleSearchResult handles;
};

class GmmHandlesPlanner : public GraspPlanner {
 public:
  // Loads the GMM model file (when use_gmm) and builds the detector. Throws InputError
  // naming the file or option that is wrong.
  explicit GmmHandlesPlanner(GmmHandlesConfig config);
  // With models already loaded (shared between planners of parallel trials).
  GmmHandlesPlanner(GmmHandlesConfig config, std::shared_ptr<const GmmModelSet> models);

  std::string name() const override { return config_.use_gmm ? "gmm_handles" : "gmm_handles_nogmm"; }
  // Throws InputError when the target has no GMM in the model file; every data problem (no
  // detection, no depth, no segment, no shape, no handle) is a PlanResult with its reason.
  PlanResult Plan(const RgbdFrame& frame, const std::string& target, const GripperSpec& gripper,
                  std::mt19937_64& rng) override;

  const GmmHandlesDebug& last_debug() const { return debug_; }
  const GmmHandlesConfig& config() const { return config_; }

 private:
  GmmHandlesConfig config_;
  std::shared_ptr<const GmmModelSet> models_;
  std::unique_ptr<Detector> detector_;
  GmmHandlesDebug debug_;
};

// Images of the last plan over the frame's colour (R, G, B, frame sized): the detector box and
// the surface segments in colours; the GMM's P_target (target green, background red); the
// fitted primitive's segments and the handles drawn with DrawHandle.
cv::Mat DrawSegments(const RgbdFrame& frame, const GmmHandlesDebug& debug);
cv::Mat DrawGmmMask(const RgbdFrame& frame, const GmmHandlesDebug& debug);
cv::Mat DrawHandles(const RgbdFrame& frame, const GmmHandlesDebug& debug, int max_handles = 5);

}  // namespace pb
