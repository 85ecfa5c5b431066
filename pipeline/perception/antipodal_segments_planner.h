// Planner `antipodal_segments`: the method of Rao et al. ("Grasping novel objects with depth
// segmentation") from the RGB-D frame and the target's name only:
//   detector box -> crop around it -> SOR hole filling -> graph segmentation on colour and
//   depth (weights 0.1 / 0.7) -> segment features -> RBF SVM: graspable segments -> the
//   graspable segment that fills the box best -> antipodal grasps on it, ranked by the
//   distance of their centre to the centroid of the (symmetry-completed) object.
// The paper picks "the graspable segment closest to the robot and farthest from the others";
// here the target is named, so the detector box picks it. The SVM model comes from
// `pickbench train-antipodal` (SegmentClassifier). The planner does not classify shapes.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "pipeline/perception/antipodal_grasps.h"
#include "pipeline/perception/depth_segmentation.h"
#include "pipeline/perception/detector.h"
#include "pipeline/perception/detector_factory.h"
#include "pipeline/perception/planner.h"

namespace pb {

struct AntipodalSegmentsConfig {
  std::string detector = "truth_box";  // truth_box | histogram (the paper has none: its
                                       // classifier looks at every segment of the scene)
  DetectorOptions detector_options;
  std::filesystem::path svm_model;     // SegmentClassifier file (pickbench train-antipodal)
  // The segmented crop: the detector box grown by this fraction of its size on each side,
  // at least crop_min_margin px (segments need context to look like walls or floors).
  double crop_margin = 0.25;
  int crop_min_margin_px = 24;
  HoleFillParams hole_fill;
  GraphSegmentParams segmentation;
  // A graspable segment must have at least this fraction of its pixels inside the box.
  double min_inside_box = 0.5;
  AntipodalParams antipodal;
  int scene_stride = 2;                // px between scene points of the clearance check
  int max_handles = 12;
};

struct AntipodalSegmentsDebug {
  std::optional<Detection> detection;
  DepthSegmentation segmentation;
  std::vector<char> graspable;         // per segment
  int chosen = -1;                     // index into segmentation.segments
  AntipodalResult grasps;
};

class AntipodalSegmentsPlanner : public GraspPlanner {
 public:
  // Loads the SVM model file and builds the detector; InputError naming what is wrong.
  explicit AntipodalSegmentsPlanner(AntipodalSegmentsConfig config);
  // With the classifier already loaded (shared between planners of parallel trials).
  AntipodalSegmentsPlanner(AntipodalSegmentsConfig config,
                           std::shared_ptr<const SegmentClassifier> classifier);

  std::string name() const override { return "antipodal_segments"; }
  PlanResult Plan(const RgbdFrame& frame, const std::string& target, const GripperSpec& gripper,
                  std::mt19937_64& rng) override;

  const AntipodalSegmentsDebug& last_debug() const { return debug_; }

 private:
  AntipodalSegmentsConfig config_;
  std::shared_ptr<const SegmentClassifier> classifier_;
  std::unique_ptr<Detector> detector_;
  AntipodalSegmentsDebug debug_;
};

// The crop that is segmented for a detector box (the training command uses it too).
cv::Rect AntipodalCrop(const cv::Rect& box, const AntipodalSegmentsConfig& config, int width, int height);

// The frame's colour with the segments of the crop (graspable ones tinted green, others red,
// the chosen one bright), the detector box and the best handles.
cv::Mat DrawAntipodalSegments(const RgbdFrame& frame, const AntipodalSegmentsDebug& debug,
                              const std::vector<GraspHandle>& handles, int max_handles = 5);

}  // namespace pb
