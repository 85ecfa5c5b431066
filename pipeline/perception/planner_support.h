// Small pieces the seed planners (quadric_handles, antipodal_segments, +refine) share: a stage
// clock for PlanResult::stage_seconds, the check that a frame can be planned on at all and the
// detector step after it, and organised points of a pixel rectangle.
//
// Frames and units: camera optical frame C unless a name says B (robot base), metres, seconds.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/perception/detector.h"
#include "pipeline/perception/handle_search.h"
#include "pipeline/perception/planner.h"
#include "pipeline/core/rgbd_frame.h"

namespace pb {

// Appends (name, seconds since the previous mark) to a PlanResult's stage_seconds.
class StageClock {
 public:
  explicit StageClock(PlanResult* out);
  void Mark(const std::string& stage);

 private:
  PlanResult* out_;
  double t0_;
};

// Why the frame cannot be planned on ("" when it can): no colour or depth image, sizes that
// disagree with each other or with the intrinsics, non-positive focal lengths. Wrong pixel
// types (depth not CV_32FC1, rgb not CV_8UC3) throw pb::InputError naming the camera, as
// elsewhere in the pipeline: those are programming errors of a camera backend, not data.
std::string FrameProblem(const RgbdFrame& frame);

// The first step of a seed planner: a frame with a FrameProblem is "bad frame: ...", then the
// detector (stage "detector" on `clock`); either way without a detection `out` says why
// (target_detected false, reason) and the result is empty.
std::optional<Detection> DetectOrSayWhy(const RgbdFrame& frame, const std::string& target, Detector& detector,
                                        std::mt19937_64& rng, StageClock& clock, PlanResult& out);

// The valid points (camera frame C) of the pixels of `rect` (clipped to the frame), with
// their frame-wide pixel indices v * width + u, every `stride`-th pixel in u and v.
struct RectPoints {
  std::vector<Eigen::Vector3f> points;
  std::vector<int> pixels;
};
RectPoints PointsInRect(const RgbdFrame& frame, const cv::Rect& rect, int stride = 1);

// Unit surface normal at pixel (u, v) in the camera frame C, pointing towards the camera,
// from the points +-step px away along u and v (one-sided at holes); NaN when unknown.
Eigen::Vector3d PixelNormal(const RgbdFrame& frame, int u, int v, int step = 2);

// True when z is a usable depth reading (finite and > 0).
inline bool ValidDepth(float z) { return z > 0.0f && z < 1e6f; }

// The points of `scene` within `radius` (m) of centre_B: the obstacles near one object, so
// that each clearance check does not walk the whole frame.
SceneCloud LocalScene(const SceneCloud& scene, const Eigen::Vector3d& centre_B, double radius);

// `rect` grown by `margin` px on every side and clipped to the frame's image.
cv::Rect GrowRect(const cv::Rect& rect, int margin, int width, int height);

}  // namespace pb
