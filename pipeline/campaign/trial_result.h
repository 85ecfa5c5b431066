// The result of one pick trial (one pick of a declutter round), whichever backend ran it, and
// its JSON form, the body of a trials.jsonl record (pipeline/campaign/records.h adds the
// campaign's fields).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/core/rgbd_frame.h"
#include "pipeline/robot/grasp_handle.h"

namespace pb {

struct TrialResult {
  std::string scenario;
  int trial = 0;     // trial index (a declutter round's index)
  int pick = 0;      // pick index within a declutter round (0 for a plain trial)
  int objects_presented = 0;  // objects in the scenario
  int objects_in_bin = 0;     // objects in the bin when the pick started
  std::string round_end;      // declutter: why the round ended, on its last pick ("" otherwise)
  std::uint64_t seed = 0;
  std::string planner;
  std::string backend;
  std::string target, target_shape = "unknown";
  std::string detected_shape = "unknown";  // what the planner made of the target's shape
  std::string outcome;   // one of kOutcomes (pipeline/core/outcome.h)
  std::string stage;     // where the cycle ended
  std::string message;
  std::string stop_cause = "none";  // why the motion that ended the cycle stopped (StopCause)
  std::vector<std::string> scored_by;  // the checks the backend's scorer used
  // Each scorer's verdict by name when more than one looked at the pick (the real backend on
  // the twin: "twin_physics" gives the outcome, "grip" and "place_empty" what the cell alone
  // would have said); empty otherwise.
  std::vector<std::pair<std::string, std::string>> verdicts;
  // What the scorer measured (the simulator: from the physics; absent checks stay 0 / false).
  double lift_height = 0;     // m, highest rise of the target while held between the pads
  double final_rise = 0;      // m, rise of the target at the end
  double max_rise = 0;        // m, highest rise of the target at any moment (held or not: tipped, pushed)
  bool target_out_of_bin = false;
  bool held_at_end = false;
  std::vector<std::pair<std::string, double>> displacement;  // non-targets, m, end vs settled
  std::optional<GraspHandle> handle;
  int handles = 0, handle_index = -1;
  std::vector<std::string> rejections;
  // Timings: wall clock (s) and the backend's clock (s).
  double settle_wall_s = 0, capture_wall_s = 0, perception_wall_s = 0, planning_wall_s = 0;
  double execution_sim_s = 0, execution_wall_s = 0, total_wall_s = 0, sim_time_s = 0;
  std::vector<std::pair<std::string, double>> stage_seconds;  // the planner's stages, wall s
  RgbdFrame frame;  // the captured frame (not in the JSON)
  // Recorded where the backend can (the simulator, TrialConfig::record), none in the JSON: the
  // grasp from a fixed camera (label, RGB tile), the frame after the lift (RGB) and the 3D view's
  // data (sim/scene_view_data.h).
  std::vector<std::pair<std::string, cv::Mat>> strip;
  cv::Mat after_lift;
  nlohmann::json view;

  nlohmann::json ToJson() const;
};

}  // namespace pb
