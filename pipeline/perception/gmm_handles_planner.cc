#include "pipeline/perception/gmm_handles_planner.h"

#include <opencv2/imgproc.hpp>

#include "pipeline/core/check.h"
#include "pipeline/perception/handle_overlay.h"
#include "pipeline/core/clock.h"

namespace pb {

namespace {

std::shared_ptr<const GmmModelSet> LoadModels(const GmmHandlesConfig& config) {
  if (!config.use_gmm) return nullptr;
  if (config.gmm_model.empty())
    throw InputError("gmm_handles: no GMM model file given (train one with pickbench train-gmm)");
  return std::make_shared<const GmmModelSet>(GmmModelSet::Load(config.gmm_model));
}

}  // namespace

GmmHandlesPlanner::GmmHandlesPlanner(GmmHandlesConfig config)
    : GmmHandlesPlanner(config, LoadModels(config)) {}

GmmHandlesPlanner::GmmHandlesPlanner(GmmHandlesConfig config,
                                     std::shared_ptr<const GmmModelSet> models)
    : config_(std::move(config)), models_(std::move(models)) {
  if (config_.use_gmm && !models_)
    throw InputError("gmm_handles: the GMM stage is on but no models were given");
  ValidateParams(config_.normals);
  ValidateParams(config_.segmentation);
  ValidateParams(config_.primitive);
  ValidateParams(config_.handles);
  PB_CHECK(config_.scene_stride >= 1, "gmm_handles: scene_stride must be >= 1");
  detector_ = MakeDetector(config_.detector, config_.detector_options);
}

PlanResult GmmHandlesPlanner::Plan(const RgbdFrame& frame, const std::string& target,
                                   const GripperSpec& gripper, std::mt19937_64& rng) {
  PlanResult out;
  debug_ = GmmHandlesDebug{};
  const GmmObjectModel* model = nullptr;
  if (config_.use_gmm) {
    if (!models_->Contains(target))
      throw InputError(config_.gmm_model.string() + ": no GMM for target '" + target +
                       "' (train the object set with pickbench train-gmm)");
    model = &models_->Get(target);
  }
  double t0 = WallSeconds();
  auto stage = [&](const char* name) {
    const double t1 = WallSeconds();
    out.stage_seconds.emplace_back(name, t1 - t0);
    t0 = t1;
  };

  // 1. Detector box.
  const DetectResult det = detector_->Detect(frame, target, rng);
  stage("detector");
  if (!det.detection) {
    out.target_detected = false;
    out.reason = "not detected: " + det.reason;
    return out;
  }
  debug_.detection = det.detection;
  const cv::Rect box = det.detection->box;

  // 2. Surface segments in the box.
  const OrganizedGeometry geometry = ComputeOrganizedGeometry(frame, box, config_.normals);
  if (!geometry.ok()) {
    stage("segments");
    out.reason = "no segment: " + geometry.reason;
    return out;
  }
  debug_.segments = SegmentSurfaces(geometry, config_.segmentation);
  stage("segments");
  if (!debug_.segments.ok()) {
    out.reason = "no segment: " + debug_.segments.reason;
    return out;
  }

  // 3. Colour + curvature GMM: keep the target's pixels of each segment.
  if (model) {
    const cv::Mat curvature = DepthCurvatureImage(geometry, config_.curvature_window_px,
                                                  config_.segmentation.max_jump_per_m);
    debug_.gmm = SegmentTarget(*model, frame, box, curvature, config_.gmm);
    if (!debug_.gmm.reason.empty()) {
      stage("gmm");
      out.reason = "no target pixels: " + debug_.gmm.reason;
      return out;
    }
    debug_.target_segments = RestrictSegments(debug_.segments, debug_.gmm.mask, frame.depth.cols,
                                              frame.depth.rows, config_.segmentation);
    stage("gmm");
    if (!debug_.target_segments.ok()) {
      out.reason = "no target segment: " + debug_.target_segments.reason;
      return out;
    }
  } else {
    debug_.target_segments = debug_.segments;
  }

  // 4. Primitive shape.
  debug_.fit = FitPrimitive(debug_.target_segments.segments, frame, config_.primitive);
  // A sphere's radius and centre from the target pixels' outline (primitive_shape.h): the
  // cap's noisy points fix them poorly.
  if (model) SphereFromOutline(debug_.gmm.mask, frame, config_.primitive, debug_.fit);
  stage("shape");
  out.detected_shape = debug_.fit.shape;
  if (!debug_.fit.ok()) {
    out.reason = "no shape: " + debug_.fit.reason;
    return out;
  }

  // 5. Handles, clear of every point of the scene.
  const SceneCloud scene = MakeSceneCloud(frame, config_.scene_stride);
  debug_.handles = SearchHandles(debug_.fit, debug_.target_segments.segments, frame, scene, gripper,
                                 config_.handles);
  stage("handles");
  if (!debug_.handles.ok()) {
    out.reason = "no handle: " + debug_.handles.reason;
    return out;
  }
  for (GraspHandle h : debug_.handles.handles) {
    h.planner = name();
    h.target = target;
    h.shape = debug_.fit.shape;
    out.handles.push_back(h);
  }
  return out;
}

namespace {

cv::Scalar SegmentColour(int i) {
  static const cv::Scalar kColours[] = {{230, 25, 75},  {60, 180, 75},  {255, 225, 25},
                                        {0, 130, 200},  {245, 130, 48}, {145, 30, 180},
                                        {70, 240, 240}, {240, 50, 230}, {210, 245, 60},
                                        {250, 190, 212}};
  return kColours[i % 10];
}

void PaintPixels(cv::Mat& img, const std::vector<int>& pixels, const cv::Scalar& c, double alpha) {
  for (int idx : pixels) {
    cv::Vec3b& p = img.at<cv::Vec3b>(idx / img.cols, idx % img.cols);
    for (int k = 0; k < 3; ++k)
      p[k] = cv::saturate_cast<uchar>((1 - alpha) * p[k] + alpha * c[k]);
  }
}

void DrawBox(cv::Mat& img, const GmmHandlesDebug& debug) {
  if (debug.detection) cv::rectangle(img, debug.detection->box, cv::Scalar(255, 0, 0), 2);
}

}  // namespace

cv::Mat DrawSegments(const RgbdFrame& frame, const GmmHandlesDebug& debug) {
  cv::Mat img = frame.rgb.clone();
  const auto& segs = debug.segments.segments;
  for (std::size_t i = 0; i < segs.size(); ++i)
    PaintPixels(img, segs[i].pixels, SegmentColour(static_cast<int>(i)), 0.6);
  DrawBox(img, debug);
  return img;
}

cv::Mat DrawGmmMask(const RgbdFrame& frame, const GmmHandlesDebug& debug) {
  cv::Mat img = frame.rgb.clone();
  if (!debug.gmm.p_target.empty()) {
    for (int v = 0; v < img.rows; ++v)
      for (int u = 0; u < img.cols; ++u) {
        const float p = debug.gmm.p_target.at<float>(v, u);
        if (!std::isfinite(p)) continue;
        cv::Vec3b& px = img.at<cv::Vec3b>(v, u);
        const cv::Scalar c = p > 0.5f ? cv::Scalar(0, 230, 0) : cv::Scalar(230, 0, 0);
        for (int k = 0; k < 3; ++k) px[k] = cv::saturate_cast<uchar>(0.4 * px[k] + 0.6 * c[k]);
      }
  }
  DrawBox(img, debug);
  return img;
}

cv::Mat DrawHandles(const RgbdFrame& frame, const GmmHandlesDebug& debug, int max_handles) {
  RgbdFrame canvas = frame;
  canvas.rgb = frame.rgb.clone();
  const auto& segs = debug.target_segments.segments;
  const cv::Scalar shape_colour = debug.fit.shape == Shape::kBox        ? cv::Scalar(0, 200, 0)
                                  : debug.fit.shape == Shape::kSphere   ? cv::Scalar(220, 0, 0)
                                                                                 : cv::Scalar(0, 80, 230);
  for (int i : debug.fit.segments)
    if (i >= 0 && i < static_cast<int>(segs.size())) PaintPixels(canvas.rgb, segs[i].pixels, shape_colour, 0.45);
  DrawBox(canvas.rgb, debug);
  const auto& hs = debug.handles.handles;
  for (int i = std::min<int>(max_handles, static_cast<int>(hs.size())) - 1; i >= 0; --i) {
    GraspHandle h = hs[i];
    h.shape = debug.fit.shape;
    canvas.rgb = DrawHandle(canvas, h, GripperSpec{}, i == 0 ? ToString(debug.fit.shape) : "",
                            i == 0 ? cv::Scalar(0, 255, 255) : cv::Scalar(0, 160, 160));
  }
  return canvas.rgb;
}

}  // namespace pb
