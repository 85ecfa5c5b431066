// Figures for the perception stages of the GMM pipeline, not pass/fail tests: (h, s, d)
// feature extraction and GMM classification of a 200 x 200 box, fitting one mixture, and the
// truth_box and histogram detectors on a 640 x 480 wrist frame of the cluttered bin
// (scenarios/clutter.yaml, settled, Kinect v1 depth noise). The curvature image is synthetic
// (the geometry stage computes the real one); its values do not change the cost.
//
//   build/tests/pickbench_benchmarks --benchmark_filter='Gmm|Detect|Blobs'
#include <benchmark/benchmark.h>

#include <map>
#include <memory>

#include "pipeline/perception/detector_factory.h"
#include "pipeline/perception/gmm.h"
#include "pipeline/core/random.h"
#include "sim/depth_noise.h"
#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "tests/test_data.h"

namespace pb {
namespace {

struct ClutterFrame {
  RgbdFrame frame;
  cv::Mat curvature;
  std::map<std::string, int> ids;  // object name -> instance id
  std::string target = "red_box";
  cv::Rect box200;                 // 200 x 200 around the target
  GmmObjectModel model;
  HistogramDetectorModel hist;

  ClutterFrame() {
    auto scene = SimScene::Build(LoadScenario(testing::RepoPath("scenarios/clutter.yaml")));
    SimState state(scene);
    PlaceAndSettle(state, scene->scenario().seed);
    Renderer renderer(*scene);
    std::mt19937_64 lights = DeriveRng(1, RngStream::kLights);
    frame = renderer.Render(state, scene->wrist_camera_id(), VaryLights(scene->scenario(), lights));
    std::mt19937_64 noise = DeriveRng(1, RngStream::kDepthNoise);
    ApplyDepthNoise(DepthNoiseProfile::kKinectV1, KinectV1NoiseConfig{}, frame.intrinsics,
                    frame.rgb, frame.depth, noise);
    curvature = cv::Mat(frame.depth.size(), CV_32FC1);
    cv::RNG cv_rng(5);
    cv_rng.fill(curvature, cv::RNG::UNIFORM, 0.0, 40.0);
    for (size_t i = 0; i < scene->scenario().objects.size(); ++i)
      ids[scene->scenario().objects[i].name] = static_cast<int>(i) + 1;
    const MaskBox mb = InstanceBox(frame.instance_mask, ids.at(target));
    const cv::Point c(mb.box.x + mb.box.width / 2, mb.box.y + mb.box.height / 2);
    box200 = cv::Rect(c.x - 100, c.y - 100, 200, 200) &
             cv::Rect(0, 0, frame.depth.cols, frame.depth.rows);
    GmmTrainer trainer;
    const cv::Mat target_mask = frame.instance_mask == ids.at(target);
    trainer.AddFrame(frame, box200, target, target_mask, curvature);
    model = trainer.Train(target);
    for (const auto& [name, id] : ids) {
      const cv::Mat m = frame.instance_mask == id;
      if (cv::countNonZero(m) > 0) hist.AddExample(frame, name, m);
    }
  }
};

ClutterFrame& Frame() {
  static ClutterFrame f;
  return f;
}

void BM_GmmFeatures200(benchmark::State& st) {
  ClutterFrame& c = Frame();
  for (auto _ : st) {
    PixelFeatures f = ExtractFeatures(c.frame, c.box200, c.curvature);
    benchmark::DoNotOptimize(f.values.data);
  }
  st.counters["px"] = c.box200.area();
}
BENCHMARK(BM_GmmFeatures200)->Unit(benchmark::kMillisecond);

void BM_GmmSegment200(benchmark::State& st) {
  ClutterFrame& c = Frame();
  int classified = 0;
  for (auto _ : st) {
    TargetSegmentation s = SegmentTarget(c.model, c.frame, c.box200, c.curvature);
    classified = s.classified;
    benchmark::DoNotOptimize(s.mask.data);
  }
  st.counters["classified_px"] = classified;
  st.counters["K_target"] = c.model.target.size();
  st.counters["K_background"] = c.model.background.size();
}
BENCHMARK(BM_GmmSegment200)->Unit(benchmark::kMillisecond);

void BM_GmmFit10k(benchmark::State& st) {
  ClutterFrame& c = Frame();
  const PixelFeatures f = ExtractFeatures(c.frame, c.box200, c.curvature);
  GmmFitReport rep;
  for (auto _ : st) {
    GaussianMixture g = FitGaussianMixture(f.values, GmmTrainParams{}, "bench", &rep);
    benchmark::DoNotOptimize(g.size());
  }
  st.counters["samples"] = rep.samples;
  st.counters["alg1_K"] = rep.algorithm1_clusters;
  st.counters["K"] = rep.components;
}
BENCHMARK(BM_GmmFit10k)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_TruthBoxDetect640(benchmark::State& st) {
  ClutterFrame& c = Frame();
  TruthBoxDetector det(c.ids);
  std::mt19937_64 rng = DeriveRng(1, RngStream::kDetector);
  for (auto _ : st) {
    DetectResult r = det.Detect(c.frame, c.target, rng);
    benchmark::DoNotOptimize(r.detection);
  }
}
BENCHMARK(BM_TruthBoxDetect640)->Unit(benchmark::kMillisecond);

void BM_DepthBlobs640(benchmark::State& st) {
  ClutterFrame& c = Frame();
  size_t blobs = 0;
  for (auto _ : st) {
    BlobSegmentation s = SegmentDepthBlobs(c.frame);
    blobs = s.blobs.size();
    benchmark::DoNotOptimize(s.labels.data);
  }
  st.counters["blobs"] = static_cast<double>(blobs);
}
BENCHMARK(BM_DepthBlobs640)->Unit(benchmark::kMillisecond);

void BM_HistogramDetect640(benchmark::State& st) {
  ClutterFrame& c = Frame();
  HistogramDetector det(c.hist);
  std::mt19937_64 rng(1);
  int found = 0;
  for (auto _ : st) {
    DetectResult r = det.Detect(c.frame, c.target, rng);
    found = r.detection.has_value();
    benchmark::DoNotOptimize(r.detection);
  }
  st.counters["found"] = found;
  st.counters["templates"] = static_cast<double>(c.hist.Objects().size());
}
BENCHMARK(BM_HistogramDetect640)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace pb
