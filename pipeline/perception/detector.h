// Object detectors: from an RGB-D frame and the name of the target to one image box.
//
// The main paper's first stage is a lightly trained Faster R-CNN that returns the box of
// highest score for the query object, often too large and including neighbours; the GMM stage
// then cleans the box up. Here two detectors stand in for it:
//   "truth_box"  the target's box from the simulator's instance mask, degraded on purpose
//                (inflated, shifted, sometimes missed) - the weak detector of the paper;
//   "histogram"  depth-segmented blobs matched by hue-saturation histograms (the detector of
//                the mobile picking paper); needs a trained model file, works on real frames.
#pragma once

#include <optional>
#include <random>
#include <string>

#include <opencv2/core.hpp>

#include "pipeline/core/rgbd_frame.h"

namespace pb {

struct Detection {
  cv::Rect box;       // px, inside the frame, non-empty
  double score = 0;   // detector-specific confidence, higher is better, in [0, 1]
  std::string label;  // the object the box was found for
};

struct DetectResult {
  std::optional<Detection> detection;  // empty: the target was not found
  std::string reason;                  // why not (empty when there is a detection)
};

class Detector {
 public:
  virtual ~Detector() = default;
  virtual std::string name() const = 0;
  // Finds `target` in the frame. Never throws for a frame in which the target is simply not
  // found (that is a DetectResult with a reason); throws pb::InputError for a malformed frame.
  virtual DetectResult Detect(const RgbdFrame& frame, const std::string& target,
                              std::mt19937_64& rng) = 0;
};

}  // namespace pb
