#include "pipeline/perception/antipodal_segments_planner.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/perception/handle_overlay.h"
#include "pipeline/perception/planner_support.h"

namespace pb {

namespace {

std::shared_ptr<const SegmentClassifier> LoadClassifier(const AntipodalSegmentsConfig& c) {
  if (c.svm_model.empty())
    throw InputError("antipodal_segments: no SVM model file given (train one with pickbench train-antipodal)");
  return std::make_shared<const SegmentClassifier>(SegmentClassifier::Load(c.svm_model));
}

}  // namespace

AntipodalSegmentsPlanner::AntipodalSegmentsPlanner(AntipodalSegmentsConfig config)
    : AntipodalSegmentsPlanner(config, LoadClassifier(config)) {}

AntipodalSegmentsPlanner::AntipodalSegmentsPlanner(AntipodalSegmentsConfig config,
                                                   std::shared_ptr<const SegmentClassifier> classifier)
    : config_(std::move(config)), classifier_(std::move(classifier)) {
  if (!classifier_ || !classifier_->trained())
    throw InputError("antipodal_segments: no trained SVM classifier given");
  ValidateParams(config_.hole_fill);
  ValidateParams(config_.segmentation);
  ValidateParams(config_.antipodal);
  PB_CHECK(config_.crop_margin >= 0.0 && config_.crop_min_margin_px >= 0,
           "antipodal_segments: crop margin " << config_.crop_margin << ", " << config_.crop_min_margin_px << " px");
  PB_CHECK(config_.min_inside_box >= 0.0 && config_.min_inside_box <= 1.0,
           "antipodal_segments: min_inside_box = " << config_.min_inside_box);
  PB_CHECK(config_.scene_stride >= 1 && config_.max_handles >= 1,
           "antipodal_segments: scene_stride " << config_.scene_stride << ", max_handles " << config_.max_handles);
  detector_ = MakeDetector(config_.detector, config_.detector_options);
}

PlanResult AntipodalSegmentsPlanner::Plan(const RgbdFrame& frame, const std::string& target,
                                          const GripperSpec& gripper, std::mt19937_64& rng) {
  PlanResult out;
  debug_ = AntipodalSegmentsDebug{};
  StageClock clock(&out);
  const std::optional<Detection> detection = DetectOrSayWhy(frame, target, *detector_, rng, clock, out);
  if (!detection) return out;
  debug_.detection = detection;
  const cv::Rect box = detection->box;

  // Sections III-IV: hole filling and graph segmentation of the crop.
  const cv::Rect crop = AntipodalCrop(box, config_, frame.depth.cols, frame.depth.rows);
  debug_.segmentation = SegmentRgbdCrop(frame, crop, config_.hole_fill, config_.segmentation);
  clock.Mark("segments");
  if (!debug_.segmentation.ok()) {
    out.reason = "no segment: " + debug_.segmentation.reason;
    return out;
  }

  // Section V: graspable segments; the one that fills the detector box best.
  const auto& segs = debug_.segmentation.segments;
  debug_.graspable.assign(segs.size(), 0);
  int n_graspable = 0;
  long best_inside = 0;
  double best_margin = 0.0;
  for (std::size_t i = 0; i < segs.size(); ++i) {
    if (!classifier_->Graspable(segs[i].features)) continue;
    debug_.graspable[i] = 1;
    ++n_graspable;
    long inside = 0;
    for (int idx : segs[i].pixels)
      inside += box.contains(cv::Point(idx % frame.depth.cols, idx / frame.depth.cols));
    if (inside < config_.min_inside_box * static_cast<double>(segs[i].pixels.size())) continue;
    const double m = classifier_->Margin(segs[i].features);
    if (inside > best_inside || (inside == best_inside && m > best_margin)) {
      best_inside = inside;
      best_margin = m;
      debug_.chosen = static_cast<int>(i);
    }
  }
  clock.Mark("classifier");
  if (debug_.chosen < 0) {
    std::ostringstream os;
    os << "no graspable segment: " << segs.size() << " segment(s) in the crop, " << n_graspable
       << " classified graspable, none with " << config_.min_inside_box * 100 << " % of its pixels in the box";
    out.reason = os.str();
    return out;
  }

  // Section VI: antipodal grasps on the chosen segment.
  const SceneCloud scene = MakeSceneCloud(frame, config_.scene_stride);
  debug_.grasps = AntipodalGrasps(frame, segs[static_cast<std::size_t>(debug_.chosen)].pixels, scene,
                                  gripper, config_.antipodal, rng);
  clock.Mark("grasps");
  if (!debug_.grasps.ok()) {
    out.reason = "no grasp: " + debug_.grasps.reason;
    return out;
  }
  for (GraspHandle h : debug_.grasps.handles) {
    if (static_cast<int>(out.handles.size()) >= config_.max_handles) break;
    h.planner = name();
    h.target = target;
    out.handles.push_back(h);
  }
  return out;
}

cv::Rect AntipodalCrop(const cv::Rect& box, const AntipodalSegmentsConfig& c, int width, int height) {
  const int margin = std::max(c.crop_min_margin_px,
                              static_cast<int>(std::lround(c.crop_margin * std::max(box.width, box.height))));
  return GrowRect(box, margin, width, height);
}

cv::Mat DrawAntipodalSegments(const RgbdFrame& frame, const AntipodalSegmentsDebug& debug,
                              const std::vector<GraspHandle>& handles, int max_handles) {
  RgbdFrame canvas = frame;
  canvas.rgb = frame.rgb.clone();
  const auto& segs = debug.segmentation.segments;
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const bool g = i < debug.graspable.size() && debug.graspable[i];
    const bool chosen = static_cast<int>(i) == debug.chosen;
    const cv::Vec3b c = chosen ? cv::Vec3b(0, 255, 0) : g ? cv::Vec3b(60, 170, 60) : cv::Vec3b(190, 40, 40);
    const double alpha = chosen ? 0.6 : 0.35;
    for (int idx : segs[i].pixels) {
      cv::Vec3b& p = canvas.rgb.at<cv::Vec3b>(idx / frame.rgb.cols, idx % frame.rgb.cols);
      for (int k = 0; k < 3; ++k) p[k] = cv::saturate_cast<uchar>((1 - alpha) * p[k] + alpha * c[k]);
    }
  }
  if (debug.detection) cv::rectangle(canvas.rgb, debug.detection->box, cv::Scalar(255, 0, 0), 2);
  for (int i = std::min<int>(max_handles, static_cast<int>(handles.size())) - 1; i >= 0; --i)
    canvas.rgb = DrawHandle(canvas, handles[static_cast<std::size_t>(i)], GripperSpec{},
                            i == 0 ? "antipodal" : "", i == 0 ? cv::Scalar(0, 255, 255) : cv::Scalar(0, 150, 150));
  return canvas.rgb;
}

}  // namespace pb
