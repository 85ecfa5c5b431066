// Cell files (models/cells/NAME.yaml): everything fixed about one installation - the rack and
// the bin, the robot's base pose and (calibrated) DH table, the wrist camera and its mount, the
// gripper, the pick cycle's parameters and the safety limits - read by one strict reader. A
// scenario names its cell and may override any of these keys (pipeline/campaign/scenario.h);
// the simulator builds its scene from the cell, the real backend checks every motion against it.
#pragma once

#include <filesystem>
#include <map>
#include <string>

#include "pipeline/core/config.h"
#include "pipeline/pick/pick_config.h"
#include "pipeline/pick/validation_config.h"
#include "pipeline/robot/cell.h"
#include "pipeline/robot/real_config.h"

namespace pb {

struct CellConfig {
  std::string name;         // default: the file's stem
  std::string description;
  RackConfig rack;
  RobotConfig robot;
  CameraConfig camera;
  GripperConfig gripper;
  PickConfig pick;
  SafetyConfig safety;
  RealConfig real;  // the real cell's connections (--backend real); no defaults for addresses
  ValidationConfig validation;  // what `pickbench validate` checks (pick/validation_config.h)

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("name", name);
    v("description", description);
    v("rack", rack);
    v("robot", robot);
    v("camera", camera);
    v("gripper", gripper);
    v("pick", pick);
    v("safety", safety);
    v("real", real);
    v("validation", validation);
  }
};

// Where every key of a config came from ("FILE:LINE"), across the files that set it (a cell file
// and the scenario that overrides it), for errors found after reading.
class ConfigSources {
 public:
  // Records the lines one reader collected from `file`, under `prefix` (e.g. "" or "rack").
  void Add(const std::filesystem::path& file, const std::map<std::string, int>& lines);
  // "FILE:LINE: KEY" of the nearest enclosing key that was read, else "FILE: KEY" of `fallback`.
  std::string Where(const std::string& key, const std::filesystem::path& fallback) const;

 private:
  std::map<std::string, std::string> where_;
};

// models/cells/default.yaml of this source tree.
std::filesystem::path DefaultCellPath();
// models/cells/NAME.yaml for a bare name (no '/' and no extension), else `name_or_path` itself.
std::filesystem::path ResolveCellPath(const std::string& name_or_path);

// Reads a cell file strictly (pb::InputError "FILE:LINE: KEY: problem"). `sources`, when given,
// records where each key came from.
CellConfig LoadCell(const std::filesystem::path& file, ConfigSources* sources = nullptr);

// The cell as the pick cycle sees it: the rack, the pedestal and the floor as obstacles in the
// base frame, the robot's collision model with the camera housing at its mount, the bin frame,
// and the observe configuration (the cell's robot.observe_q, or IK for camera.observe with the
// cell's DH). Throws InputError naming `where_observe` when the observe pose is out of reach.
PickCell MakePickCell(const CellConfig& cell, const std::string& where_observe = "camera.observe");

}  // namespace pb
