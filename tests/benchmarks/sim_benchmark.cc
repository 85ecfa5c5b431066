// Figures for the closing notes, not pass/fail tests: the time to render one frame (colour,
// depth and mask) of the cluttered bin from the wrist camera, one mj_step of that scene,
// the Kinect v1 depth noise, and the whole settle of a dropped scene. The whole suite's
// trials per hour and stage times: tools/bench_suite.
//
//   build/tests/pickbench_benchmarks                         # all
//   LP_NUM_THREADS=1 build/tests/pickbench_benchmarks --benchmark_filter=Render
#include <benchmark/benchmark.h>

#include "pipeline/core/random.h"
#include "sim/depth_noise.h"
#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "tests/test_data.h"

namespace pb {
namespace {

struct Clutter {
  std::shared_ptr<const SimScene> scene;
  std::unique_ptr<SimState> state;
  explicit Clutter(SceneGeoms geoms = SceneGeoms::kPhysicsWithoutDisplayOnly) {
    scene = SimScene::Build(LoadScenario(testing::RepoPath("scenarios/clutter.yaml")), geoms);
    state = std::make_unique<SimState>(scene);
    PlaceAndSettle(*state, scene->scenario().seed);
  }
};

Clutter& SettledClutter() {
  static Clutter c;
  return c;
}

void BM_RenderRgbDepthMask(benchmark::State& st) {
  Clutter& c = SettledClutter();
  Renderer renderer(*c.scene);
  std::mt19937_64 rng = DeriveRng(1, RngStream::kLights);
  const auto lights = VaryLights(c.scene->scenario(), rng);
  for (auto _ : st) {
    RgbdFrame f = renderer.Render(*c.state, c.scene->wrist_camera_id(), lights);
    benchmark::DoNotOptimize(f.depth.data);
  }
  st.counters["px"] = 640 * 480;
}
// Process CPU time: llvmpipe rasterises in its own thread(s), which the default (main-thread)
// CPU time leaves out. On a loaded machine this, not the wall time, is the figure to compare.
BENCHMARK(BM_RenderRgbDepthMask)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

// Colour only from camera `camera` at width x height, of the settled pile.
void RenderColourOf(benchmark::State& st, int camera, int width, int height) {
  Clutter& c = SettledClutter();
  Renderer renderer(*c.scene);
  std::mt19937_64 rng = DeriveRng(1, RngStream::kLights);
  const auto lights = VaryLights(c.scene->scenario(), rng);
  for (auto _ : st) {
    cv::Mat rgb = renderer.RenderColour(*c.state, camera, lights, width, height);
    benchmark::DoNotOptimize(rgb.data);
  }
}

// The colour pass alone (lights and the key light's shadow), 640 x 480, without depth or mask.
void BM_RenderColour(benchmark::State& st) { RenderColourOf(st, SettledClutter().scene->wrist_camera_id(), 640, 480); }
BENCHMARK(BM_RenderColour)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

// One tile of a trial's grasp strip: colour only, 320 x 240, from the recording camera (the
// trial recorder renders four and the frame after the lift at full size).
void BM_RenderStripTile(benchmark::State& st) { RenderColourOf(st, SettledClutter().scene->record_camera_id(), 320, 240); }
BENCHMARK(BM_RenderStripTile)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

// Making a renderer for a scene (once per scene and worker): the OSMesa context, MuJoCo's
// rendering context (textures, meshes, the shadow map) and the buffers.
void BM_RendererConstruct(benchmark::State& st) {
  Clutter& c = SettledClutter();
  for (auto _ : st) {
    Renderer renderer(*c.scene);
    benchmark::DoNotOptimize(&renderer);
  }
}
BENCHMARK(BM_RendererConstruct)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

// The segmentation pass alone (the target choice's instance mask), 640 x 480.
void BM_RenderInstanceMask(benchmark::State& st) {
  Clutter& c = SettledClutter();
  Renderer renderer(*c.scene);
  for (auto _ : st) {
    Renderer::MaskView v = renderer.RenderInstanceMask(*c.state, c.scene->wrist_camera_id());
    benchmark::DoNotOptimize(v.instance_mask.data);
  }
}
BENCHMARK(BM_RenderInstanceMask)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

void BM_KinectNoise(benchmark::State& st) {
  Clutter& c = SettledClutter();
  Renderer renderer(*c.scene);
  std::mt19937_64 rng = DeriveRng(1, RngStream::kLights);
  const RgbdFrame f = renderer.Render(*c.state, c.scene->wrist_camera_id(), VaryLights(c.scene->scenario(), rng));
  std::mt19937_64 noise = DeriveRng(1, RngStream::kDepthNoise);
  for (auto _ : st) {
    cv::Mat depth = f.depth.clone();
    ApplyDepthNoise(DepthNoiseProfile::kKinectV1, KinectV1NoiseConfig{}, f.intrinsics, f.rgb, depth, noise);
    benchmark::DoNotOptimize(depth.data);
  }
}
BENCHMARK(BM_KinectNoise)->Unit(benchmark::kMillisecond);

void BM_MjStepClutter(benchmark::State& st) {
  Clutter& c = SettledClutter();
  for (auto _ : st) c.state->Step(1);
  st.counters["nbody"] = c.scene->model()->nbody;
  st.counters["ncon"] = c.state->data()->ncon;
  st.counters["ngeom"] = c.scene->model()->ngeom;
}
BENCHMARK(BM_MjStepClutter)->Unit(benchmark::kMicrosecond);

// The same with the seen-only geoms in the physics model (as before the scene's two models).
void BM_MjStepClutterWholeModel(benchmark::State& st) {
  static Clutter c(SceneGeoms::kAll);
  for (auto _ : st) c.state->Step(1);
  st.counters["ncon"] = c.state->data()->ncon;
  st.counters["ngeom"] = c.scene->model()->ngeom;
}
BENCHMARK(BM_MjStepClutterWholeModel)->Unit(benchmark::kMicrosecond);

// One step of a single object in the bin (the arm at rest, the box on the floor).
void MjStepSingleBox(benchmark::State& st, SceneGeoms geoms) {
  const std::shared_ptr<const SimScene> scene =
      SimScene::Build(LoadScenario(testing::RepoPath("scenarios/single_box.yaml")), geoms);
  SimState state(scene);
  PlaceAndSettle(state, scene->scenario().seed);
  for (auto _ : st) state.Step(1);
  st.counters["ncon"] = state.data()->ncon;
  st.counters["ngeom"] = scene->model()->ngeom;
}
void BM_MjStepSingleBox(benchmark::State& st) { MjStepSingleBox(st, SceneGeoms::kPhysicsWithoutDisplayOnly); }
BENCHMARK(BM_MjStepSingleBox)->Unit(benchmark::kMicrosecond);
void BM_MjStepSingleBoxWholeModel(benchmark::State& st) { MjStepSingleBox(st, SceneGeoms::kAll); }
BENCHMARK(BM_MjStepSingleBoxWholeModel)->Unit(benchmark::kMicrosecond);

void BM_DropAndSettleClutter(benchmark::State& st) {
  Clutter& c = SettledClutter();
  SimState state(c.scene);
  std::uint64_t seed = 100;
  double sim_time = 0;
  for (auto _ : st) {
    const SettleReport r = PlaceAndSettle(state, seed++);
    sim_time += state.time();
    benchmark::DoNotOptimize(r.settle_time);
  }
  st.counters["sim_s"] = benchmark::Counter(sim_time, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_DropAndSettleClutter)->Unit(benchmark::kMillisecond)->Iterations(5);

}  // namespace
}  // namespace pb

BENCHMARK_MAIN();
