// Physics sensitivity as a feature: each trial of a campaign is run again under K seeded
// perturbed draws of the scenario - object friction, mass and size, the camera mount's pose and
// the depth noise's scale - with the same scene seed, and its record reports the fraction of
// draws that succeed beside the nominal outcome. A grasp that succeeds nominally but in few
// draws is fragile: the summary counts such trials ("nominal only").
//
// `pickbench run --perturb friction=0.2,mass=0.2,size=0.05,mount=0.01,noise=0.3 --draws 8`.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "pipeline/campaign/scenario.h"
#include "pipeline/core/config.h"

namespace pb {

// Half-widths of the uniform perturbations; 0 leaves a quantity alone.
struct PerturbationConfig {
  double friction = 0;     // fraction: each object's friction times 1 + U(-f, f)
  double mass = 0;         // fraction: each object's mass times 1 + U(-m, m)
  double size = 0;         // fraction: each object's extents (box size, radius, height, mesh scale)
  double mount = 0;        // m: the camera mount moved by U(-t, t) on each axis
  double mount_angle = 0;  // rad: the camera mount turned by U(-a, a) about each axis
  double noise = 0;        // fraction: the depth noise's scale times 1 + U(-n, n)
  int draws = 8;           // perturbed runs per trial

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("friction", friction, Between(0.0, 0.9));
    v("mass", mass, Between(0.0, 0.9));
    v("size", size, Between(0.0, 0.5));
    v("mount", mount, Between(0.0, 0.1));
    v("mount_angle", mount_angle, Between(0.0, 0.3));
    v("noise", noise, Between(0.0, 0.9));
    v("draws", draws, Between(1, 1000));
  }
  bool any() const { return friction > 0 || mass > 0 || size > 0 || mount > 0 || mount_angle > 0 || noise > 0; }
};

// Parses "friction=0.2,mass=0.2,..." (the --perturb option) through the same reader and limits
// as a config file; throws InputError naming the option and the key.
PerturbationConfig ParsePerturbation(const std::string& text, int draws);

// Draw `draw` (1-based) of the scenario for the trial with `seed`: a function of (seed, draw)
// only, so every planner sees the same perturbed scenes. Objects drawn from a library are
// drawn for `seed` first (ScenarioForSeed) and perturbed with the others; the result holds
// them as plain objects (no draws left), so that the trial uses exactly these.
Scenario PerturbScenario(const Scenario& nominal, const PerturbationConfig& config, std::uint64_t seed, int draw);

// The record fields of a trial's perturbed draws: {"draws", "successes", "success_fraction",
// "outcomes": {outcome: count}}.
nlohmann::json PerturbationRecord(const std::vector<std::string>& outcomes);

}  // namespace pb
