// `pickbench check SCENARIO`: what a scenario author needs to know before a campaign. It
// settles N seeds (the scene seeds a campaign's first N trials get) and reports, per seed and
// object: objects that do not come to rest (and why), objects that do not fit the RG2 (too
// large across every side for its opening, or too small to be held), targets the wrist camera
// hardly sees, objects that overlap at spawn, and a contact sheet of the settled seeds.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pipeline/campaign/scenario.h"

namespace pb {

struct SceneCheckOptions {
  int seeds = 8;                    // scenes to settle
  std::uint64_t suite_seed = 1;     // the campaign seed they derive from (TrialSeed), as `pickbench run`
  int min_visible_pixels = 300;     // a target showing fewer pixels to the wrist camera is hidden
  double min_graspable_span = 0.01; // m, an object narrower than this on every side is too small to hold
  int thumb_width = 320;            // contact sheet tiles
};

struct CheckIssue {
  std::uint64_t seed = 0;
  std::string object;   // "" for the whole scene
  std::string kind;     // not_at_rest, out_of_bin, overlap_at_spawn, cannot_place, too_large, too_small, hidden, unstable
  std::string message;
};

struct SeedCheck {
  std::uint64_t seed = 0;
  bool settled = false;
  double settle_time_s = 0;       // simulated
  std::vector<std::string> objects;
  std::vector<int> visible_pixels;  // per object, wrist camera
  cv::Mat wrist_rgb;              // the settled scene from the wrist camera (empty when not settled)
};

struct SceneCheckReport {
  std::string scenario;
  std::vector<SeedCheck> seeds;
  std::vector<CheckIssue> issues;
  bool ok() const { return issues.empty(); }
  nlohmann::json ToJson() const;
  std::string Text() const;  // for people, one line per issue
};

SceneCheckReport CheckScene(const Scenario& scenario, const SceneCheckOptions& options);

// The settled seeds side by side (RGB, CV_8UC3), each tile labelled with its seed and issues.
cv::Mat ContactSheet(const SceneCheckReport& report, const SceneCheckOptions& options);

}  // namespace pb
