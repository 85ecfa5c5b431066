// The `+refine` stage (Hong et al., "Plug-and-play shape matching module for zero-shot
// mesh-free grasp refinement"), as a GraspPlanner decorator over any planner:
//   step 1 (IV.B): each handle's tool centre, projected into the image, is the prompt of a
//                  segmentation: the segment holding that pixel in a class-agnostic graph
//                  segmentation of colour and depth around it (depth_segmentation.h; the
//                  paper prompts FastSAM, a learnt model that Debian does not package, so the
//                  Felzenszwalb-Huttenlocher segmentation on colour + depth stands in for it);
//   step 2 (IV.C): the region's points downsampled (voxel grid), points of lower local
//                  density than the average removed, points whose normals turn away from the
//                  camera's axis removed;
//   step 3 (IV.D): box / cylinder / sphere fits with a Huber loss (Ceres), model selection
//                  (primitive_fitting.h);
//   step 5 (IV.F): every handle rescored score = a Q - (1 - a) dist (eq. 9, a = 0.5) and
//                  re-ranked; where its pads can slide towards the primitive's centroid (along
//                  the tool's x axis, across the pads, fingers still clear of the scene) the
//                  re-centred pose is added as a candidate (scored by its own, smaller dist),
//                  and the planner's pose stays as a fallback for the pick cycle's reach checks.
// Step 4 (part segmentation of non-primitives with Semantic SAM) is not reproduced: a
// non-primitive region keeps its handles, scored with `no_centroid_distance`.
//
// Scale of eq. 9 (the paper gives no units): Q is the inner planner's score, min-max
// normalised over its handles of this frame to [0, 1]; dist is divided by the fitted
// primitive's size (half its largest extent), so that both terms lie in about [0, 1].
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "pipeline/perception/depth_segmentation.h"
#include "pipeline/perception/handle_search.h"
#include "pipeline/perception/primitive_fitting.h"
#include "pipeline/perception/planner.h"

namespace pb {

struct PromptRegionParams {
  int seed_search_px = 6;          // px: nearest pixel with depth to the prompt, at most this far
  double crop_radius = 0.17;       // m: the segmented window reaches this far from the seed
                                   // (a 16 cm object prompted at one end fits)
  HoleFillParams hole_fill{.enabled = false};  // holes stay holes (their own segments)
  GraphSegmentParams segmentation; // colour + depth graph segmentation of the window
  int normal_step_px = 2;          // px: normals from the depth this many pixels apart
  int min_points = 60;             // smaller regions give no fit
};

struct RefineParams {
  double alpha = 0.5;              // a of eq. 9 (the paper's fixed value)
  PromptRegionParams region;
  double voxel = 0.004;            // m, downsampling grid (IV.C)
  double density_radius = 0.01;    // m, neighbours counted for the density filter (IV.C)
  double density_ratio = 1.0;      // removed below this x the mean density (1: the paper's rule)
  double max_normal_angle = 1.31;  // rad (75 deg) between a normal and the camera's -z (IV.C)
  PrimitiveFitParams fit;
  int max_prompts = 3;             // segmentations per plan (handles in one region share it)
  double no_centroid_distance = 1.0;  // normalised dist of handles without a fitted primitive
  double width_margin = 0.01;      // m per side: re-centred spans must be <= D - 2 margin
  HandleSearchParams clearance;    // finger and hand check of the re-centred poses
  int scene_stride = 2;
};
void ValidateParams(const RefineParams& params);

// One prompt's segmentation and fit (camera frame C).
struct RefineRegion {
  int seed_pixel = -1;             // frame-wide index
  std::vector<int> pixels;         // the grown region
  std::vector<Eigen::Vector3d> points, normals;  // after post-processing, C
  ShapeMatch match;
  std::string reason;              // why there is no fit (empty when there is)
  bool ok() const { return reason.empty() && match.ok(); }
};

// The segment holding pixel (u, v) (the prompt) and its post-processed points and normals.
RefineRegion GrowPromptRegion(const RgbdFrame& frame, int u, int v, const RefineParams& params);

struct RefineDebug {
  PlanResult inner;                // what the inner planner returned
  std::vector<RefineRegion> regions;
  std::vector<int> region_of;      // per inner handle: index into regions, -1 none
  // Per inner handle: normalised Q, normalised dist (of the re-centred pose when there is
  // one), and how far it was re-centred (m, 0: not).
  std::vector<double> q, dist, moved;
};

// Rescoring and re-centring of `handles` (robot base frame B) against the fitted regions;
// exposed for tests. Returns the re-ranked handles (the inner ones and the re-centred ones).
std::vector<GraspHandle> RefineHandles(const RgbdFrame& frame, const std::vector<GraspHandle>& handles,
                                       const GripperSpec& gripper, const RefineParams& params,
                                       RefineDebug* debug);

class RefinePlanner : public GraspPlanner {
 public:
  RefinePlanner(std::unique_ptr<GraspPlanner> inner, RefineParams params = {});

  std::string name() const override { return inner_->name() + "+refine"; }
  // The inner plan's stages, then "refine". A plan without handles passes through.
  PlanResult Plan(const RgbdFrame& frame, const std::string& target, const GripperSpec& gripper,
                  std::mt19937_64& rng) override;

  const RefineDebug& last_debug() const { return debug_; }
  GraspPlanner& inner() { return *inner_; }

 private:
  std::unique_ptr<GraspPlanner> inner_;
  RefineParams params_;
  RefineDebug debug_;
};

}  // namespace pb
