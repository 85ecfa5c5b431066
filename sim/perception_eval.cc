#include "sim/perception_eval.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <cmath>
#include <iomanip>
#include <limits>
#include <numeric>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/campaign/object_library.h"
#include "pipeline/campaign/model_check.h"
#include "pipeline/core/check.h"
#include "pipeline/core/image_io.h"
#include "pipeline/perception/antipodal_segments_planner.h"
#include "pipeline/perception/handle_overlay.h"
#include "pipeline/pick/pick_cycle.h"
#include "pipeline/perception/gmm_handles_planner.h"
#include "pipeline/perception/quadric_handles_planner.h"
#include "pipeline/perception/refine_stage.h"
#include "pipeline/perception/histogram_detector.h"
#include "pipeline/perception/planner_error.h"
#include "pipeline/perception/truth_box_detector.h"
#include "pipeline/perception/planner_registry.h"
#include "pipeline/core/random.h"
#include "sim/depth_noise.h"
#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "pipeline/core/config.h"
#include "pipeline/core/file_io.h"

namespace pb {

PerceptionSuite LoadPerceptionSuite(const std::filesystem::path& file) {
  PerceptionSuite s;
  s.file = file;
  s.name = file.stem().string();
  const YAML::Node root = ParseYamlText(ReadConfigFile(file, "perception suite"), file);
  ConfigReader r(file, &s.lines);
  if (!root.IsDefined() || root.IsNull()) r.Fail(root, "(top level)", "the file is empty");
  r.Read(root, "", s);
  s.library = s.library.lexically_normal();
  s.gmm_model = s.gmm_model.lexically_normal();
  if (s.histogram_model.empty()) {
    s.histogram_model = s.gmm_model;
    s.histogram_model.replace_filename(s.gmm_model.stem().string() + "_histogram.json");
  } else {
    s.histogram_model = s.histogram_model.lexically_normal();
  }
  // A regular file (never a FIFO or /dev/zero, which would block or fill the memory).
  if (const std::string problem = InputFileProblem(s.library); !problem.empty())
    r.Fail(root["library"], "library",
           problem == "no such file" ? "no such scenario file: " + s.library.string()
                                     : "scenario file " + s.library.string() + ": " + problem);
  return s;
}

PerceptionSuite PerceptionSuiteForScenario(const std::filesystem::path& scenario, const std::filesystem::path& gmm) {
  PerceptionSuite s;
  s.file = scenario;
  s.name = scenario.stem().string();
  s.library = scenario.lexically_normal();
  s.gmm_model = gmm.empty() ? ScenarioModelsDir(scenario) / (s.name + "_gmm.json") : gmm.lexically_normal();
  s.histogram_model = s.gmm_model;
  s.histogram_model.replace_filename(s.gmm_model.stem().string() + "_histogram.json");
  (void)LoadScenario(scenario);  // bad input is reported before any frame is rendered
  return s;
}

bool IsPerceptionSuiteFile(const std::filesystem::path& file) {
  const YAML::Node root = ParseYamlText(ReadConfigFile(file, "suite or scenario"), file);
  return root.IsMap() && root["library"].IsDefined();
}

namespace {

// A mesh has no primitive shape to detect.
Shape ToPrimitive(Shape t) { return t == Shape::kMesh ? Shape::kUnknown : t; }

std::uint64_t FrameSeed(std::uint64_t suite_seed, FramePurpose purpose, int kind, int object,
                        int index) {
  const std::uint64_t key = (static_cast<std::uint64_t>(kind) << 48) ^
                            (static_cast<std::uint64_t>(object + 1) << 24) ^
                            static_cast<std::uint64_t>(index);
  return MixSeed(MixSeed(MixSeed(suite_seed) ^ static_cast<std::uint64_t>(purpose)) ^ key);
}

// Settles `scenario` with `seed`, renders the wrist camera with the suite's noise.
EvalFrame RenderSuiteFrame(const Scenario& scenario, std::uint64_t seed,
                           const PerceptionSuite& suite, bool meshes_are_targets) {
  auto scene = SimScene::Build(scenario);
  SimState state(scene);
  PlaceAndSettle(state, seed);
  Renderer renderer(*scene);
  std::mt19937_64 light_rng = DeriveRng(seed, RngStream::kLights);
  EvalFrame f;
  f.seed = seed;
  f.frame = renderer.Render(state, scene->wrist_camera_id(), VaryLights(scenario, light_rng));
  std::mt19937_64 noise_rng = DeriveRng(seed, RngStream::kDepthNoise);
  CameraConfig camera = scenario.cell.camera;
  camera.noise = suite.noise;
  ApplyDepthNoise(ParseDepthNoiseProfile(suite.noise), DepthNoiseConfigFor(camera), f.frame.intrinsics,
                  f.frame.rgb, f.frame.depth, noise_rng);
  f.truth = ComputeTruth(state, f.frame);
  for (std::size_t k = 0; k < scene->objects().size(); ++k) {
    const SceneObject& o = scene->objects()[k];
    f.instance_ids[o.name] = static_cast<int>(k) + 1;
    const ObjectTruth& t = f.truth[k];
    // A mesh has no primitive shape to score, but training takes its pixels like any other's.
    if (t.visible_pixels >= suite.min_visible_pixels && (meshes_are_targets || ToPrimitive(o.shape) != Shape::kUnknown))
      f.targets.push_back({o.name, ToPrimitive(o.shape), static_cast<int>(k) + 1, t.visible_pixels});
  }
  return f;
}

// One object alone: an explicit one as it is, a library entry drawn by the frame's seed (so that
// training sees the sizes and colours its draws take).
Scenario SingleObjectScenario(const Scenario& library, const CandidateEntry& candidate, int pose, std::uint64_t seed) {
  Scenario s = library;
  std::mt19937_64 rng = DeriveRng(seed, RngStream::kObjects);
  ObjectConfig o = candidate.entry ? DrawEntry(*candidate.entry, rng) : candidate.object;
  o.pose.reset();
  s.objects = {o};
  s.target.name = o.name;
  if (pose % 2 == 0) {
    s.placement.mode = PlacementMode::kPacked;
    s.placement.margin = std::max(s.placement.margin, 0.06);
  } else {
    s.placement.mode = PlacementMode::kDrop;
  }
  s.name = library.name + "/" + o.name;
  return s;
}

Scenario ClutterScenario(const Scenario& library_in, int count, std::uint64_t seed) {
  const Scenario library = ScenarioForSeed(library_in, seed);  // the seed's library draws
  Scenario s = library;
  const int n = static_cast<int>(library.objects.size());
  if (count > 0 && count < n) {
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::mt19937_64 rng = DeriveRng(seed, RngStream::kTarget, 17);
    std::shuffle(order.begin(), order.end(), rng);
    order.resize(count);
    std::sort(order.begin(), order.end());  // keep the library's order
    s.objects.clear();
    for (int i : order) s.objects.push_back(library.objects[i]);
  }
  for (auto& o : s.objects) o.pose.reset();
  s.placement.mode = PlacementMode::kDrop;
  s.target.name = "random";
  return s;
}

}  // namespace

void ForEachSuiteFrame(const PerceptionSuite& suite, FramePurpose purpose, int frames_per_object,
                       const std::function<void(const EvalFrame&)>& visit, const std::set<std::string>* only) {
  const Scenario library = LoadScenario(suite.library);
  const bool train = purpose == FramePurpose::kTrain;
  // Every object the library can show: its own and every entry its draws can pick.
  std::vector<CandidateEntry> candidates;
  for (auto& c : CandidateEntries(library))
    if (!only || only->count(c.object.name)) candidates.push_back(std::move(c));
  const int n = static_cast<int>(candidates.size());
  const int singles = purpose == FramePurpose::kEvaluate ? suite.single_poses
                                                         : (frames_per_object + 1) / 2;
  for (int oi = 0; oi < n; ++oi) {
    for (int p = 0; p < singles; ++p) {
      const std::uint64_t seed = FrameSeed(suite.seed, purpose, 1, oi, p);
      const Scenario s = SingleObjectScenario(library, candidates[oi], p, seed);
      EvalFrame f = RenderSuiteFrame(s, seed, suite, train);
      f.kind = "single";
      f.pose = p % 2 == 0 ? "upright" : "lying";
      f.index = oi * singles + p;
      visit(f);
    }
  }
  if (purpose == FramePurpose::kEvaluate) {
    for (int i = 0; i < suite.clutter_frames; ++i) {
      const std::uint64_t seed = FrameSeed(suite.seed, purpose, 2, -1, i);
      EvalFrame f = RenderSuiteFrame(ClutterScenario(library, suite.clutter_objects, seed), seed, suite, false);
      f.kind = "clutter";
      f.pose = "pile";
      f.index = i;
      visit(f);
    }
    return;
  }
  // Training: cluttered frames until every object was visible in its share of them (a cap
  // keeps an object that hides under the others from looping for ever).
  const int want = frames_per_object - singles;
  const int in_scene = static_cast<int>(CandidateEntries(library).size());
  if (want <= 0 || in_scene < 2 || n == 0) return;
  std::map<std::string, int> seen;
  const int per_frame = suite.clutter_objects > 0 ? std::min(suite.clutter_objects, in_scene) : in_scene;
  // A library draw shows a candidate in only some frames: the cap grows with the candidates the
  // scene could show, not only those wanted.
  const int cap = 3 * (want * in_scene + per_frame - 1) / per_frame + 3;
  for (int i = 0; i < cap; ++i) {
    bool done = true;
    for (const auto& c : candidates) done = done && seen[c.object.name] >= want;
    if (done) break;
    const std::uint64_t seed = FrameSeed(suite.seed, purpose, 2, -1, i);
    EvalFrame f = RenderSuiteFrame(ClutterScenario(library, suite.clutter_objects, seed), seed, suite, true);
    f.kind = "clutter";
    f.pose = "pile";
    f.index = i;
    for (const auto& t : f.targets) ++seen[t.name];
    visit(f);
  }
}

namespace {

// Signed distance (m) from p (object frame) to the object's surface; negative inside.
double SignedDistance(const ObjectTruth& o, const Eigen::Vector3d& p) {
  switch (o.shape) {
    case Shape::kSphere: return p.norm() - o.size.x() / 2;
    case Shape::kCylinder: {
      const double dr = std::hypot(p.x(), p.y()) - o.size.x() / 2;
      const double dz = std::abs(p.z()) - o.size.z() / 2;
      return std::min(std::max(dr, dz), 0.0) +
             std::hypot(std::max(dr, 0.0), std::max(dz, 0.0));
    }
    case Shape::kUnknown:
    case Shape::kBox:
    case Shape::kMesh: {  // a mesh by its bounding box
      const Eigen::Vector3d q = p.cwiseAbs() - o.size / 2;
      return std::min(q.maxCoeff(), 0.0) + q.cwiseMax(0.0).norm();
    }
  }
  return std::numeric_limits<double>::infinity();
}

// Full extent of the object along unit direction d (object frame).
double Span(const ObjectTruth& o, const Eigen::Vector3d& d) {
  switch (o.shape) {
    case Shape::kSphere: return o.size.x();
    case Shape::kCylinder:
      return o.size.x() * std::hypot(d.x(), d.y()) + o.size.z() * std::abs(d.z());
    default: return o.size.cwiseProduct(d.cwiseAbs()).sum();
  }
}

}  // namespace

std::optional<std::string> CheckHandleAgainstTruth(const GraspHandle& handle,
                                                   const std::string& target,
                                                   const std::vector<ObjectTruth>& truth,
                                                   const GripperSpec& gripper, double tolerance) {
  const ObjectTruth* t = nullptr;
  for (const auto& o : truth)
    if (o.name == target) t = &o;
  if (!t) return "target " + target + " is not in the truth";
  const Eigen::Isometry3d X_OB = t->X_BO.inverse();
  const Eigen::Vector3d p_O = X_OB * handle.position();
  const double sd = SignedDistance(*t, p_O);
  if (sd > tolerance) {
    std::ostringstream os;
    os << "tool centre " << std::fixed << std::setprecision(3) << sd << " m outside the target";
    return os.str();
  }
  const Eigen::Vector3d y_O = X_OB.linear() * handle.closing();
  const double span = Span(*t, y_O.normalized());
  if (span >= gripper.max_opening) {
    std::ostringstream os;
    os << "target spans " << std::fixed << std::setprecision(3) << span
       << " m along the closing axis, the gripper opens " << gripper.max_opening << " m";
    return os.str();
  }
  // The open fingers (opening: the span plus 2 cm, at most D) must not reach into any object,
  // the target included (a handle off the target's middle puts a finger into it).
  const double opening = std::min(gripper.max_opening, span + 0.02);
  for (int side : {-1, 1}) {
    for (int ix = -1; ix <= 1; ++ix)
      for (int iy = -1; iy <= 1; ++iy)
        for (int iz = -2; iz <= 2; ++iz) {
          const Eigen::Vector3d p_T(ix * gripper.finger_width / 2,
                                    side * (opening / 2 + (iy + 1) * gripper.finger_thickness / 2),
                                    iz * gripper.finger_depth / 4);
          const Eigen::Vector3d p_B = handle.X_BT * p_T;
          for (const auto& o : truth) {
            const double d = SignedDistance(o, o.X_BO.inverse() * p_B);
            if (d < -0.002) return "a finger reaches into " + o.name;
          }
        }
  }
  return std::nullopt;
}

nlohmann::json TrainPerceptionModels(const PerceptionSuite& suite, const TrainOptions& options) {
  PB_CHECK(options.frames_per_object >= 1, "train-gmm: frames per object must be >= 1");
  GmmTrainer trainer;
  HistogramDetectorModel histograms;
  int frames = 0;
  const double t0 = WallSeconds();
  const std::set<std::string>* only = options.only.empty() ? nullptr : &options.only;
  ForEachSuiteFrame(suite, FramePurpose::kTrain, options.frames_per_object, [&](const EvalFrame& f) {
    ++frames;
    TruthBoxDetector detector(f.instance_ids);
    for (std::size_t k = 0; k < f.targets.size(); ++k) {
      const EvalTarget& t = f.targets[k];
      if (only && !only->count(t.name)) continue;
      std::mt19937_64 rng = DeriveRng(f.seed, RngStream::kDetector, k);
      const DetectResult det = detector.Detect(f.frame, t.name, rng);
      if (!det.detection) continue;
      const cv::Mat mask = f.frame.instance_mask == t.instance_id;
      const OrganizedGeometry g = ComputeOrganizedGeometry(f.frame, det.detection->box);
      if (!g.ok()) continue;
      trainer.AddFrame(f.frame, det.detection->box, t.name, mask, DepthCurvatureImage(g));
      histograms.AddExample(f.frame, t.name, mask);
    }
    if (options.progress && frames % 25 == 0)
      std::fprintf(stderr, "train-gmm: %d frames rendered (%.0f s)\n", frames, WallSeconds() - t0);
  }, only);
  GmmModelSet models = trainer.TrainAll();
  // Each model records the object it was trained on, so that another object of the same name
  // is never served by it (pipeline/campaign/model_check.h).
  for (const CandidateEntry& c : CandidateEntries(LoadScenario(suite.library)))
    if (auto it = models.objects.find(c.object.name); it != models.objects.end()) it->second.appearance = c.object.appearance;
  if (only)
    for (const auto& name : *only)
      if (!models.objects.count(name))
        throw InputError(suite.file.string() + ": train-gmm: object '" + name +
                         "' was never visible enough to be trained on (at least " +
                         std::to_string(suite.min_visible_pixels) + " pixels)");
  const auto gmm_out = options.gmm_out.empty() ? suite.gmm_model : options.gmm_out;
  const auto hist_out = options.histogram_out.empty() ? suite.histogram_model : options.histogram_out;
  if (!gmm_out.parent_path().empty()) CreateDirectories(gmm_out.parent_path());
  if (!hist_out.parent_path().empty()) CreateDirectories(hist_out.parent_path());
  models.Save(gmm_out);
  histograms.Save(hist_out);
  nlohmann::json report = {{"suite", suite.name}, {"frames_rendered", frames},
                           {"frames_per_object", options.frames_per_object},
                           {"gmm_model", gmm_out.string()}, {"histogram_model", hist_out.string()},
                           {"wall_s", WallSeconds() - t0}};
  for (const auto& [name, m] : models.objects)
    report["objects"][name] = {{"frames", m.frames},
                               {"target_components", m.target.size()},
                               {"background_components", m.background.size()},
                               {"prior_target", m.prior_target}};
  return report;
}

namespace {

std::string Slug(const std::string& s) {
  std::string o;
  for (char c : s) o += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return o;
}

}  // namespace

std::vector<nlohmann::json> EvaluatePerception(const PerceptionSuite& suite, const EvalOptions& options) {
  PB_CHECK(!options.use_gmm.empty() || !options.planners.empty(), "eval-perception: no variant to run");
  // The variants: the given planners, else gmm_handles with the GMM stage on and/or off.
  std::vector<EvalPlanner> variants = options.planners;
  std::shared_ptr<const GmmModelSet> models;
  std::shared_ptr<const HistogramDetectorModel> histograms;
  if (variants.empty()) {
    if (!options.model_dirs.empty()) {
      // --models: the folders' models, the one trained on each object of the library serving it.
      std::map<std::string, std::string> appearances;
      for (const CandidateEntry& c : CandidateEntries(LoadScenario(suite.library)))
        appearances[c.object.name] = c.object.appearance;
      models = LoadGmmModels(options.model_dirs, appearances);
      if (options.detector == "histogram") histograms = LoadHistogramModels(options.model_dirs);
    } else if (std::find(options.use_gmm.begin(), options.use_gmm.end(), true) != options.use_gmm.end()) {
      if (!std::filesystem::exists(suite.gmm_model))
        throw InputError(suite.gmm_model.string() + ": no GMM model file; run pickbench train-gmm " +
                         suite.file.string() + " first");
      models = std::make_shared<const GmmModelSet>(GmmModelSet::Load(suite.gmm_model));
    }
    for (bool use_gmm : options.use_gmm)
      variants.push_back({use_gmm ? "gmm_handles" : "gmm_handles_nogmm", [&, use_gmm](const EvalFrame& f) {
                            GmmHandlesConfig cfg;
                            cfg.detector = options.detector;
                            cfg.detector_options.instance_ids = f.instance_ids;
                            cfg.detector_options.histogram_model = suite.histogram_model;
                            cfg.detector_options.histogram_models = histograms;
                            cfg.use_gmm = use_gmm;
                            cfg.gmm_model = suite.gmm_model;
                            return std::unique_ptr<GraspPlanner>(
                                std::make_unique<GmmHandlesPlanner>(cfg, use_gmm ? models : nullptr));
                          }});
  }
  std::vector<std::vector<PerceptionSample>> samples(variants.size());
  std::vector<std::string> names(variants.size());
  PrepareOutputFolder(options.out_dir, "--out");
  CreateDirectories(options.out_dir / "images");
  const GripperSpec gripper;
  int frames = 0, images = 0;
  const double t0 = WallSeconds();
  ForEachSuiteFrame(suite, FramePurpose::kEvaluate, 0, [&](const EvalFrame& f) {
    ++frames;
    // Images: the first frames of each kind.
    const bool draw = f.kind == "single" ? images < options.images / 2
                                          : images < options.images;
    for (std::size_t v = 0; v < variants.size(); ++v) {
      const std::unique_ptr<GraspPlanner> planner = variants[v].make(f);
      names[v] = planner->name();
      for (std::size_t k = 0; k < f.targets.size(); ++k) {
        const EvalTarget& t = f.targets[k];
        PerceptionSample s;
        s.kind = f.kind;
        s.pose = f.pose;
        s.object = t.name;
        s.frame = f.index;
        s.true_shape = t.shape;
        std::mt19937_64 rng = DeriveRng(f.seed, RngStream::kDetector, k);
        const double p0 = WallSeconds();
        PlanResult r;
        try {
          r = planner->Plan(f.frame, t.name, gripper, rng);
        } catch (const PlannerError& e) {  // an external planner failed: this target, not the run
          r.reason = std::string("planner_error: ") + e.what();
        }
        s.total_seconds = WallSeconds() - p0;
        s.stage_seconds = r.stage_seconds;
        s.detected = r.target_detected;
        s.detected_shape = r.detected_shape;
        s.primitive_ok = r.detected_shape == t.shape;
        s.handles = static_cast<int>(r.handles.size());
        for (const auto& o : f.truth)
          if (o.name == t.name && !r.handles.empty())
          {
            const GraspHandle& h = r.handles.front();
            const Eigen::Vector3d d = o.X_BO.translation() - h.position();
            s.centroid_offset = (d - d.dot(h.approach()) * h.approach()).norm();
          }
        if (r.handles.empty()) {
          s.reason = r.reason;
        } else if (auto bad = CheckHandleAgainstTruth(r.handles.front(), t.name, f.truth, gripper)) {
          s.reason = "invalid handle: " + *bad;
        } else {
          s.handle_ok = true;
        }
        samples[v].push_back(s);
        if (draw && (f.kind == "single" || k < 2)) {
          cv::Mat panel;
          if (const auto* gmm = dynamic_cast<const GmmHandlesPlanner*>(planner.get())) {
            const auto& d = gmm->last_debug();
            cv::hconcat(std::vector<cv::Mat>{DrawSegments(f.frame, d), DrawGmmMask(f.frame, d),
                                             DrawHandles(f.frame, d)}, panel);
          } else if (const auto* quad = dynamic_cast<const QuadricHandlesPlanner*>(planner.get())) {
            panel = DrawQuadricHandles(f.frame, quad->last_debug(), r.handles);
          } else if (const auto* anti = dynamic_cast<const AntipodalSegmentsPlanner*>(planner.get())) {
            panel = DrawAntipodalSegments(f.frame, anti->last_debug(), r.handles);
          } else {
            RgbdFrame canvas = f.frame;
            canvas.rgb = f.frame.rgb.clone();
            // The refine stage's prompt segments, tinted.
            if (const auto* ref = dynamic_cast<const RefinePlanner*>(planner.get()))
              for (const auto& region : ref->last_debug().regions)
                for (int idx : region.pixels) {
                  cv::Vec3b& px = canvas.rgb.at<cv::Vec3b>(idx / canvas.rgb.cols, idx % canvas.rgb.cols);
                  px = cv::Vec3b(static_cast<uchar>(0.5 * px[0] + 100), static_cast<uchar>(0.5 * px[1]),
                                 static_cast<uchar>(0.5 * px[2] + 100));
                }
            for (int i = std::min<int>(5, static_cast<int>(r.handles.size())) - 1; i >= 0; --i)
              canvas.rgb = DrawHandle(canvas, r.handles[static_cast<std::size_t>(i)], gripper,
                                      i == 0 ? planner->name() : "",
                                      i == 0 ? cv::Scalar(0, 255, 255) : cv::Scalar(0, 150, 150));
            panel = canvas.rgb;
          }
          const auto file = options.out_dir / "images" /
                            (f.kind + "_" + std::to_string(f.index) + "_" + Slug(t.name) + "_" +
                             Slug(planner->name()) + ".png");
          WriteRgbPng(file, panel);
        }
      }
    }
    if (draw) ++images;
    if (options.progress)
      std::fprintf(stderr, "eval-perception: frame %d (%s %s), %zu targets, %.0f s\n", frames,
                   f.kind.c_str(), f.pose.c_str(), f.targets.size(), WallSeconds() - t0);
  });
  std::vector<nlohmann::json> summaries;
  for (std::size_t v = 0; v < variants.size(); ++v)
    summaries.push_back(SummarizePerception(samples[v], names[v].empty() ? variants[v].name : names[v]));
  nlohmann::json all = {{"suite", suite.name}, {"suite_file", suite.file.string()},
                        {"detector", options.detector}, {"noise", suite.noise},
                        {"frames", frames}, {"wall_s", WallSeconds() - t0},
                        {"variants", summaries}};
  nlohmann::json raw = nlohmann::json::array();
  for (std::size_t v = 0; v < variants.size(); ++v)
    for (const auto& s : samples[v])
      raw.push_back({{"variant", summaries[v]["variant"]}, {"kind", s.kind}, {"pose", s.pose},
                     {"frame", s.frame}, {"object", s.object},
                     {"true_shape", ToString(s.true_shape)}, {"detected_shape", ToString(s.detected_shape)},
                     {"detected", s.detected}, {"P", s.primitive_ok}, {"H", s.handle_ok},
                     {"handles", s.handles}, {"reason", s.reason}, {"total_ms", s.total_seconds * 1e3},
                     {"centroid_offset_mm", std::isfinite(s.centroid_offset) ? nlohmann::json(s.centroid_offset * 1e3)
                                                                              : nlohmann::json()}});
  all["samples"] = raw;
  // Checked writes: a full disk is an IoError naming the file and the errno, not a cut report.
  WriteFile(options.out_dir / "perception.json", all.dump(2) + "\n");
  std::ostringstream md;
  md << "# Perception evaluation: " << suite.name << "\n\n"
     << "Detector `" << options.detector << "`, depth noise `" << suite.noise << "`, " << frames
     << " frames (" << suite.single_poses << " poses per object alone, " << suite.clutter_frames
     << " cluttered bins). P: the detected primitive is the true one. H: the best handle is "
        "valid against the truth (tool centre in the target, span below the opening, fingers "
        "clear of every object).\n\n"
     << PerceptionMarkdown(summaries);
  WriteFile(options.out_dir / "perception.md", md.str());
  return summaries;
}

double Percentile(std::vector<double> v, double percent) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const double pos = percent / 100.0 * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

nlohmann::json SummarizePerception(const std::vector<PerceptionSample>& samples,
                                   const std::string& variant) {
  using nlohmann::json;
  const std::vector<Shape> shapes = {Shape::kBox, Shape::kCylinder,
                                              Shape::kSphere};
  json j;
  j["variant"] = variant;
  j["samples"] = samples.size();
  // Table I/II: per object, single-object frames.
  std::map<std::string, json> objects;
  for (const auto& s : samples) {
    if (s.kind != "single") continue;
    json& o = objects[s.object];
    if (o.is_null()) {
      o = {{"true_shape", ToString(s.true_shape)}, {"frames", 0}, {"correct", 0}};
      for (auto sh : shapes) o["detected"][ToString(sh)] = 0;
      o["detected"]["unknown"] = 0;
    }
    o["frames"] = o["frames"].get<int>() + 1;
    const std::string d = ToString(s.detected_shape);
    o["detected"][d] = o["detected"][d].get<int>() + 1;
    if (s.primitive_ok) o["correct"] = o["correct"].get<int>() + 1;
  }
  double acc_sum = 0;
  int correct = 0, frames = 0;
  for (auto& [name, o] : objects) {
    o["accuracy"] = o["correct"].get<double>() / o["frames"].get<double>();
    acc_sum += o["accuracy"].get<double>();
    correct += o["correct"].get<int>();
    frames += o["frames"].get<int>();
    j["objects"][name] = o;
  }
  j["shape_accuracy_mean_per_object"] = objects.empty() ? 0.0 : acc_sum / static_cast<double>(objects.size());
  j["shape_accuracy_frames"] = frames ? static_cast<double>(correct) / frames : 0.0;
  // Confusion matrix over all single-object frames: true -> detected.
  for (const auto& s : samples) {
    if (s.kind != "single") continue;
    auto& cell = j["confusion"][ToString(s.true_shape)][ToString(s.detected_shape)];
    cell = (cell.is_null() ? 0 : cell.get<int>()) + 1;
  }
  // Table III: P and H per shape, single vs cluttered.
  for (const char* kind : {"single", "clutter"}) {
    for (auto sh : shapes) {
      int n = 0, p = 0, h = 0, det = 0;
      for (const auto& s : samples) {
        if (s.kind != kind || s.true_shape != sh) continue;
        ++n;
        p += s.primitive_ok;
        h += s.handle_ok;
        det += s.detected;
      }
      j["table3"][kind][ToString(sh)] = {
          {"n", n}, {"detected", det},
          {"P", n ? static_cast<double>(p) / n : 0.0},
          {"H", n ? static_cast<double>(h) / n : 0.0}};
    }
  }
  // Distance of the target's centre from the best handle's approach axis, per kind.
  for (const char* kind : {"single", "clutter"}) {
    std::vector<double> d;
    for (const auto& s : samples)
      if (s.kind == kind && std::isfinite(s.centroid_offset)) d.push_back(s.centroid_offset * 1e3);
    j["centroid_offset_mm"][kind] = {{"n", d.size()}, {"median", d.empty() ? 0.0 : Percentile(d, 50)},
                                     {"p95", d.empty() ? 0.0 : Percentile(d, 95)}};
  }
  // Latency per stage and in all.
  std::map<std::string, std::vector<double>> stage;
  std::vector<std::string> order;
  std::vector<double> total;
  for (const auto& s : samples) {
    for (const auto& [name, sec] : s.stage_seconds) {
      if (!stage.count(name)) order.push_back(name);
      stage[name].push_back(sec * 1e3);
    }
    total.push_back(s.total_seconds * 1e3);
  }
  json lat = json::array();
  for (const auto& name : order)
    lat.push_back({{"stage", name}, {"median_ms", Percentile(stage[name], 50)},
                   {"p95_ms", Percentile(stage[name], 95)}});
  lat.push_back({{"stage", "total"}, {"median_ms", Percentile(total, 50)},
                 {"p95_ms", Percentile(total, 95)}});
  j["latency"] = lat;
  // Why handles failed, counted.
  std::map<std::string, int> reasons;
  for (const auto& s : samples)
    if (!s.handle_ok) {
      std::string r = s.reason.substr(0, s.reason.find(':'));
      ++reasons[r.empty() ? "?" : r];
    }
  j["handle_failures"] = reasons;
  return j;
}

std::string PerceptionMarkdown(const std::vector<nlohmann::json>& summaries) {
  std::ostringstream md;
  md << std::fixed << std::setprecision(1);
  auto pct = [](double v) { return v * 100.0; };
  for (const auto& s : summaries) {
    md << "## Variant `" << s["variant"].get<std::string>() << "`\n\n";
    md << "### Shape detection, single objects (paper Tables I and II)\n\n";
    md << "| object | truth | frames | #box | #cylinder | #sphere | #none | % correct |\n";
    md << "|---|---|---|---|---|---|---|---|\n";
    if (s.contains("objects"))
      for (const auto& [name, o] : s["objects"].items())
        md << "| " << name << " | " << o["true_shape"].get<std::string>() << " | "
           << o["frames"].get<int>() << " | " << o["detected"]["box"].get<int>() << " | "
           << o["detected"]["cylinder"].get<int>() << " | " << o["detected"]["sphere"].get<int>()
           << " | " << o["detected"]["unknown"].get<int>() << " | "
           << pct(o["accuracy"].get<double>()) << " |\n";
    md << "| **mean accuracy per object** | | | | | | | **"
       << pct(s["shape_accuracy_mean_per_object"].get<double>()) << "** |\n\n";
    md << "### Primitive (P) and handle (H) detection, % (paper Table III)\n\n";
    md << "| scene | box P | box H | cylinder P | cylinder H | sphere P | sphere H | n (box/cyl/sph) |\n";
    md << "|---|---|---|---|---|---|---|---|\n";
    for (const char* kind : {"single", "clutter"}) {
      const auto& t = s["table3"][kind];
      md << "| " << kind;
      for (const char* sh : {"box", "cylinder", "sphere"})
        md << " | " << pct(t[sh]["P"].get<double>()) << " | " << pct(t[sh]["H"].get<double>());
      md << " | " << t["box"]["n"].get<int>() << "/" << t["cylinder"]["n"].get<int>() << "/"
         << t["sphere"]["n"].get<int>() << " |\n";
    }
    if (s.contains("centroid_offset_mm")) {
      md << "\nTarget's centre from the best handle's approach axis, mm (median / 95th percentile): single "
         << s["centroid_offset_mm"]["single"]["median"].get<double>() << " / "
         << s["centroid_offset_mm"]["single"]["p95"].get<double>() << ", clutter "
         << s["centroid_offset_mm"]["clutter"]["median"].get<double>() << " / "
         << s["centroid_offset_mm"]["clutter"]["p95"].get<double>() << "\n";
    }
    md << "\n### Latency per frame and target, ms\n\n| stage | median | 95th percentile |\n|---|---|---|\n";
    md << std::setprecision(2);
    for (const auto& l : s["latency"])
      md << "| " << l["stage"].get<std::string>() << " | " << l["median_ms"].get<double>() << " | "
         << l["p95_ms"].get<double>() << " |\n";
    md << std::setprecision(1);
    if (!s["handle_failures"].empty()) {
      md << "\n### Why H failed (count)\n\n| reason | count |\n|---|---|\n";
      for (const auto& [r, n] : s["handle_failures"].items())
        md << "| " << r << " | " << n.get<int>() << " |\n";
    }
    md << "\n";
  }
  return md.str();
}

}  // namespace pb
