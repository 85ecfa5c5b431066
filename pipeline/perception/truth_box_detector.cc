#include "pipeline/perception/truth_box_detector.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "pipeline/core/check.h"

namespace pb {

void ValidateTruthBoxParams(const TruthBoxParams& p) {
  auto bad = [](const std::string& what) { throw InputError("truth_box detector: " + what); };
  if (!(p.inflation >= 0.0 && p.inflation <= 10.0))
    bad("inflation = " + std::to_string(p.inflation) + " is outside [0, 10]");
  if (!(p.offset_jitter >= 0.0 && p.offset_jitter <= 1.0))
    bad("offset_jitter = " + std::to_string(p.offset_jitter) + " is outside [0, 1]");
  if (!(p.miss_probability >= 0.0 && p.miss_probability <= 1.0))
    bad("miss_probability = " + std::to_string(p.miss_probability) + " is outside [0, 1]");
  if (p.min_visible_pixels < 1)
    bad("min_visible_pixels = " + std::to_string(p.min_visible_pixels) + " must be >= 1");
}

MaskBox InstanceBox(const cv::Mat& instance_mask, int instance_id) {
  PB_CHECK(instance_mask.type() == CV_16UC1, "instance mask must be CV_16UC1");
  MaskBox out;
  if (instance_id <= 0 || instance_id > 65535) return out;
  const cv::Mat hit = instance_mask == static_cast<double>(instance_id);
  out.pixels = cv::countNonZero(hit);
  if (out.pixels > 0) out.box = cv::boundingRect(hit);
  return out;
}

TruthBoxDetector::TruthBoxDetector(std::map<std::string, int> instance_ids, TruthBoxParams params)
    : instance_ids_(std::move(instance_ids)), params_(params) {
  ValidateTruthBoxParams(params_);
  for (const auto& [name, id] : instance_ids_) {
    if (id < 1 || id > 65535)
      throw InputError("truth_box detector: instance id " + std::to_string(id) + " of '" + name +
                       "' is outside 1..65535");
  }
}

DetectResult TruthBoxDetector::Detect(const RgbdFrame& frame, const std::string& target,
                                      std::mt19937_64& rng) {
  DetectResult r;
  // The draws come first and always in the same number, so the stream a seed gives does not
  // depend on whether the target happens to be visible.
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double miss_draw = u01(rng);
  const double jx = u01(rng) * 2.0 - 1.0;
  const double jy = u01(rng) * 2.0 - 1.0;

  const auto it = instance_ids_.find(target);
  if (it == instance_ids_.end()) {
    std::ostringstream os;
    os << "truth_box: unknown target '" << target << "' (known:";
    for (const auto& kv : instance_ids_) os << " " << kv.first;
    os << ")";
    r.reason = os.str();
    return r;
  }
  if (frame.instance_mask.empty()) {
    r.reason = "truth_box: the frame has no instance mask (only the simulator provides one)";
    return r;
  }
  if (frame.instance_mask.type() != CV_16UC1)
    throw InputError("truth_box: the frame's instance mask is not CV_16UC1");
  const MaskBox truth = InstanceBox(frame.instance_mask, it->second);
  if (truth.pixels < params_.min_visible_pixels) {
    r.reason = "truth_box: target '" + target + "' is not visible (" +
               std::to_string(truth.pixels) + " pixels of instance " +
               std::to_string(it->second) + ", need " +
               std::to_string(params_.min_visible_pixels) + ")";
    return r;
  }
  if (miss_draw < params_.miss_probability) {
    r.reason = "truth_box: target '" + target + "' missed on purpose (miss probability " +
               std::to_string(params_.miss_probability) + ")";
    return r;
  }
  const double w = truth.box.width, h = truth.box.height;
  const double cx = truth.box.x + 0.5 * w + jx * params_.offset_jitter * w;
  const double cy = truth.box.y + 0.5 * h + jy * params_.offset_jitter * h;
  const double half_w = 0.5 * w * (1.0 + params_.inflation);
  const double half_h = 0.5 * h * (1.0 + params_.inflation);
  const int x0 = std::max(0, static_cast<int>(std::lround(cx - half_w)));
  const int y0 = std::max(0, static_cast<int>(std::lround(cy - half_h)));
  const int x1 = std::min(frame.instance_mask.cols, static_cast<int>(std::lround(cx + half_w)));
  const int y1 = std::min(frame.instance_mask.rows, static_cast<int>(std::lround(cy + half_h)));
  const cv::Rect box(x0, y0, std::max(1, x1 - x0), std::max(1, y1 - y0));
  const double inter = static_cast<double>((box & truth.box).area());
  const double uni = static_cast<double>(box.area() + truth.box.area()) - inter;
  r.detection = Detection{box & cv::Rect(0, 0, frame.instance_mask.cols, frame.instance_mask.rows),
                          uni > 0 ? inter / uni : 0.0, target};
  return r;
}

}  // namespace pb
