// Trial records: the one writer of the JSON object that a trial (or a pick of a declutter round)
// becomes in trials.jsonl, used by `pickbench pick`, `run` and `merge` alike, and the image it
// refers to. The reading side (and the summaries) is pipeline/results/results.h.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "pipeline/campaign/trial_result.h"
#include "pipeline/robot/rg2_geometry.h"

namespace pb {

// What the campaign knows about a record beyond the trial itself.
struct RecordContext {
  std::filesystem::path scenario_file;
  std::string planner;         // the run's name for the planner (a user planner's name() may differ)
  bool declutter = false;
  bool clutter = false;        // more than one object in the scenario
  bool last_in_round = true;   // the last pick of its declutter round (always true for a plain trial)
  std::optional<std::string> image;  // the image's path relative to the results folder
  // Where recorded (TrialConfig::record): the grasp strip, the frame after the lift and the 3D
  // view's data, relative to the results folder.
  std::optional<std::string> strip_image, after_image, view;
  nlohmann::json versions = nlohmann::json::object();  // the backend's versions (e.g. mujoco_version)
};

inline constexpr int kRecordVersion = 1;

// The record of one pick: the trial's own fields plus the context, in one JSON object.
nlohmann::json MakeTrialRecord(const TrialResult& result, const RecordContext& context);

// The path of a trial's image under a results folder: trials/<scenario>/<planner>/<trial>.jpg
// (declutter: <trial>_<pick>.jpg), with every name reduced to letters, digits, '_', '-', '.'.
std::string TrialImagePath(const std::string& scenario, const std::string& planner, int trial, int pick,
                           bool declutter);
std::string SafeFileName(const std::string& name);

// The captured colour image with the executed handle drawn and the outcome, as JPEG (written
// under a temporary name and renamed, so a killed process leaves no torn image). Throws IoError.
void WriteTrialImage(const TrialResult& result, const GripperSpec& gripper, const std::filesystem::path& file);

// The strip (tiles side by side), the frame after the lift (JPEG) and the 3D view's data (JSON) of
// a trial beside its image: <base>_strip.jpg, <base>_after.jpg, <base>.view.json, where <base> is
// the image path without ".jpg". Writes what the result holds; returns the context with the paths.
void WriteTrialRecordings(const TrialResult& result, const std::filesystem::path& out_dir, const std::string& image,
                          RecordContext& context);

// "0.1.0 (git describe)" of this build, as written into the records.
std::string PickbenchVersion();

}  // namespace pb
