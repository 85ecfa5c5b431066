// Planner `quadric_handles`: the handle localisation of the mobile picking paper (section 3.3,
// after ten Pas and Platt), the baseline of the GMM grasp-handle paper's Table IV, from the
// RGB-D frame and the target's name only:
//   colour-histogram detector box (the same paper's section 3.2; truth_box for parity)
//   -> Taubin quadrics on random neighbourhoods -> shell axis along the minor curvature
//   -> circle fit -> gap (clearance) and occlusion tests -> aligned shells make handles
//   -> tool poses approaching the handle axis from the gap's side, fingers and hand checked
//      against every point of the frame (the same check gmm_handles uses).
// It does not classify the object: PlanResult::detected_shape stays kUnknown and every handle
// has shape kCylinder (a shell is a cylinder).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/perception/detector.h"
#include "pipeline/perception/detector_factory.h"
#include "pipeline/perception/handle_search.h"
#include "pipeline/perception/quadric_shells.h"
#include "pipeline/perception/planner.h"

namespace pb {

struct QuadricHandlesConfig {
  std::string detector = "histogram";  // the paper's colour-histogram detector; or truth_box
  DetectorOptions detector_options;    // histogram model file / truth_box instance ids
  ShellParams shells;
  // Finger and hand clearance of the final tool poses (handle_search.h); its width_margin,
  // opening_margin, clearance, approach_travel and hand box are used.
  HandleSearchParams clearance;
  int scene_stride = 2;             // px between scene points of the clearance check
  int positions_per_handle = 3;     // tool positions along each handle (centre first)
  double position_step = 0.015;     // m between them along the axis
  int max_handles = 12;
};

struct QuadricHandlesDebug {
  std::optional<Detection> detection;
  ShellSearchResult shells;
  std::vector<ShellHandle> handles;  // camera frame C
};

class QuadricHandlesPlanner : public GraspPlanner {
 public:
  // Builds the detector (InputError naming what is missing, e.g. the histogram model file).
  explicit QuadricHandlesPlanner(QuadricHandlesConfig config);

  std::string name() const override { return "quadric_handles"; }
  PlanResult Plan(const RgbdFrame& frame, const std::string& target, const GripperSpec& gripper,
                  std::mt19937_64& rng) override;

  const QuadricHandlesDebug& last_debug() const { return debug_; }
  const QuadricHandlesConfig& config() const { return config_; }

 private:
  QuadricHandlesConfig config_;
  std::unique_ptr<Detector> detector_;
  QuadricHandlesDebug debug_;
};

// The frame's colour with the detector box, every shell's sample (cyan) and centre line, and
// the best handles (DrawHandle).
cv::Mat DrawQuadricHandles(const RgbdFrame& frame, const QuadricHandlesDebug& debug,
                           const std::vector<GraspHandle>& handles, int max_handles = 5);

}  // namespace pb
