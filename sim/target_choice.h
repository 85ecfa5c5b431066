// Which objects a pick may target: the ones the wrist camera sees. An object's visible
// fraction is its pixels in the instance mask over the pixels of its silhouette (the projection
// of its whole surface, as if nothing hid it), from the wrist camera at the observe pose.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/renderer.h"
#include "sim/sim_state.h"

namespace pb {

struct ObjectVisibility {
  std::string name;
  int visible_pixels = 0;     // in the instance mask
  int silhouette_pixels = 0;  // of its whole projected surface, clipped to the image
  double fraction = 0;        // visible / silhouette (0 when the silhouette is empty)
};

// Renders the state from the wrist camera (the arm where it is) and measures every object. The
// silhouette is the convex hull of the object's projected hull points: exact for boxes,
// cylinders and spheres; for a concave mesh it is larger than the true one, so its fraction
// is an underestimate.
std::vector<ObjectVisibility> MeasureVisibility(const SimState& state, Renderer& renderer);

// The target of the first pick: the scenario's named target (TargetHiddenError when it shows
// less than target.min_visible of itself), or one drawn by the seed (RngStream::kTarget) among
// the objects in `candidates` (scenario indices) that show at least that much
// (TargetHiddenError when none does).
std::string ChooseTarget(const SimState& state, Renderer& renderer, std::uint64_t seed,
                         const std::vector<int>& candidates);

}  // namespace pb
