// The "truth_box" detector: the target's box taken from the simulator's instance mask and
// degraded on purpose, to play the main paper's lightly trained Faster R-CNN whose box is
// too large and often includes neighbours (so that the GMM stage has something to remove).
//
// Degradation, drawn from the caller's rng in a fixed order (miss, x offset, y offset) so a
// seed gives the same box every time:
//   - miss: with probability miss_probability no box at all;
//   - inflation: width and height grow by the fraction `inflation` (half on each side);
//   - jitter: the centre moves by U(-offset_jitter, offset_jitter) x (truth width, height);
//   - the box is then clipped to the image.
// The score is the IoU of the returned box with the truth box, in [0, 1].
#pragma once

#include <map>
#include <random>
#include <string>

#include "pipeline/perception/detector.h"

namespace pb {

struct TruthBoxParams {
  double inflation = 0.25;       // fraction of the truth box size added around it (>= 0)
  double offset_jitter = 0.10;   // max centre shift as a fraction of the box size ([0, 1])
  double miss_probability = 0.0; // chance to report no detection ([0, 1])
  int min_visible_pixels = 20;   // fewer visible target pixels count as not visible (>= 1)
};

// Throws pb::InputError naming the parameter that is out of range.
void ValidateTruthBoxParams(const TruthBoxParams& params);

// The bounding box of the pixels of `instance_id` in a CV_16UC1 instance mask, and how many
// there are (0 and an empty box when none).
struct MaskBox {
  cv::Rect box;
  int pixels = 0;
};
MaskBox InstanceBox(const cv::Mat& instance_mask, int instance_id);

class TruthBoxDetector : public Detector {
 public:
  // instance_ids: target name -> its value in RgbdFrame::instance_mask (1-based).
  TruthBoxDetector(std::map<std::string, int> instance_ids, TruthBoxParams params = {});

  std::string name() const override { return "truth_box"; }
  // Reasons: the target has no instance id, the frame has no instance mask (a real camera),
  // the target is not visible, or it was missed on purpose.
  DetectResult Detect(const RgbdFrame& frame, const std::string& target,
                      std::mt19937_64& rng) override;

  const TruthBoxParams& params() const { return params_; }

 private:
  std::map<std::string, int> instance_ids_;
  TruthBoxParams params_;
};

}  // namespace pb
