// Shared by the perception geometry tests and benchmark: frame -> segments (restricted to the
// ideal target mask) -> primitive -> handles, and a few standard synthetic bin scenes.
#pragma once

#include "pipeline/perception/handle_search.h"
#include "pipeline/perception/primitive_shape.h"
#include "pipeline/perception/surface_segments.h"
#include "tests/pipeline/perception/perception_synthetic_scene.h"

namespace pb::testing {

struct GeometryRun {
  SegmentationResult segments;
  PrimitiveFit fit;
  HandleSearchResult handles;
};

// Target = instance 1. mask: true restricts segments to the instance mask (a perfect GMM).
inline GeometryRun RunGeometry(const RgbdFrame& f, bool mask = true, int box_pad = 6) {
  GeometryRun r;
  const cv::Rect box = InstanceBox(f, 1, box_pad);
  const SegmentationResult all = SegmentSurfaces(f, box);
  r.segments = mask ? RestrictSegments(all, InstanceMask(f, 1), f.depth.cols, f.depth.rows) : all;
  r.fit = FitPrimitive(r.segments.segments, f);
  r.handles = SearchHandles(r.fit, r.segments.segments, f, MakeSceneCloud(f), GripperSpec{});
  return r;
}

inline SynthShape Floor() { return SynthPlane({0, 0, 0}, {0, 0, 1}); }
inline SynthShape BackWall() { return SynthPlane({0.2, 0, 0}, {-1, 0, 0}); }

// Renders with the camera aimed at `aim`, Kinect-like noise at 0.65 m.
inline RgbdFrame RenderBin(std::vector<SynthShape> objects, const Eigen::Vector3d& aim,
                           std::uint64_t seed = 11, double sigma = 0.0013) {
  objects.push_back(Floor());
  objects.push_back(BackWall());
  return RenderSynthetic(objects, LookAtCamera(aim), sigma, seed);
}

}  // namespace pb::testing
