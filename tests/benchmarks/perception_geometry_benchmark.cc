// Geometric perception stages on a synthetic 640x480 bin frame (a box, a cylinder and a ball
// on the floor, Kinect-like noise), one target box of 200 x 200 px around the cylinder.
#include <benchmark/benchmark.h>

#include "pipeline/perception/depth_curvature.h"
#include "tests/pipeline/perception/perception_geometry_pipeline.h"

namespace {

using namespace pb;
using namespace pb::testing;

struct Fixture {
  RgbdFrame frame;
  cv::Rect box;
  cv::Mat mask;
  Fixture() {
    const Eigen::Vector3d c(0.0, 0.0, 0.05);
    frame = RenderBin({SynthCylinder(c, {0, 0, 1}, 0.03, 0.10),
                       SynthBox({0.02, 0.09, 0.04}, {0.06, 0.05, 0.08}, 0.4),
                       SynthSphere({0.03, -0.085, 0.035}, 0.035)},
                      c, 5);
    const cv::Rect t = InstanceBox(frame, 1, 0);
    const cv::Point mid = (t.tl() + t.br()) / 2;
    box = cv::Rect(mid.x - 100, mid.y - 100, 200, 200);
    mask = InstanceMask(frame, 1);
  }
};

const Fixture& F() {
  static const Fixture f;
  return f;
}

void BM_Normals(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(ComputeOrganizedGeometry(F().frame, F().box));
}
BENCHMARK(BM_Normals)->Unit(benchmark::kMillisecond);

void BM_Segments(benchmark::State& st) {
  const OrganizedGeometry g = ComputeOrganizedGeometry(F().frame, F().box);
  for (auto _ : st) benchmark::DoNotOptimize(SegmentSurfaces(g));
}
BENCHMARK(BM_Segments)->Unit(benchmark::kMillisecond);

void BM_RestrictAndShape(benchmark::State& st) {
  const SegmentationResult all = SegmentSurfaces(F().frame, F().box);
  for (auto _ : st) {
    const SegmentationResult s = RestrictSegments(all, F().mask, 640, 480);
    benchmark::DoNotOptimize(FitPrimitive(s.segments, F().frame));
  }
}
BENCHMARK(BM_RestrictAndShape)->Unit(benchmark::kMillisecond);

void BM_SceneCloud(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(MakeSceneCloud(F().frame));
}
BENCHMARK(BM_SceneCloud)->Unit(benchmark::kMillisecond);

void BM_Handles(benchmark::State& st) {
  const SegmentationResult s =
      RestrictSegments(SegmentSurfaces(F().frame, F().box), F().mask, 640, 480);
  const PrimitiveFit fit = FitPrimitive(s.segments, F().frame);
  const SceneCloud scene = MakeSceneCloud(F().frame);
  for (auto _ : st)
    benchmark::DoNotOptimize(SearchHandles(fit, s.segments, F().frame, scene, GripperSpec{}));
}
BENCHMARK(BM_Handles)->Unit(benchmark::kMillisecond);

void BM_DepthCurvatureFromGeometry(benchmark::State& st) {
  const OrganizedGeometry g = ComputeOrganizedGeometry(F().frame, F().box);
  for (auto _ : st) benchmark::DoNotOptimize(DepthCurvatureImage(g));
}
BENCHMARK(BM_DepthCurvatureFromGeometry)->Unit(benchmark::kMillisecond);

// Everything of these stages for one frame: normals, segments, mask, shape, scene cloud,
// handles (the depth-curvature image reuses the same normals).
void BM_GeometryStagesTotal(benchmark::State& st) {
  for (auto _ : st) {
    const OrganizedGeometry g = ComputeOrganizedGeometry(F().frame, F().box);
    benchmark::DoNotOptimize(DepthCurvatureImage(g));
    const SegmentationResult s = RestrictSegments(SegmentSurfaces(g), F().mask, 640, 480);
    const PrimitiveFit fit = FitPrimitive(s.segments, F().frame);
    benchmark::DoNotOptimize(
        SearchHandles(fit, s.segments, F().frame, MakeSceneCloud(F().frame), GripperSpec{}));
  }
}
BENCHMARK(BM_GeometryStagesTotal)->Unit(benchmark::kMillisecond);

}  // namespace
