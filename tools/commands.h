// The pickbench command line: one file per command, each adding its subcommand to the app and
// returning the function that runs it (the exit code, or -1 when that subcommand was not the
// one given). Exit codes: 0 success, 1 failure at run time (a failed pick, an unmet threshold,
// an unstable simulation, a write that failed), 2 bad input (a malformed file, a bad option).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/campaign/backend.h"
#include "pipeline/campaign/model_check.h"
#include "pipeline/core/config.h"

namespace pb {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitBadInput = 2;

using CommandRunner = std::function<int()>;

CommandRunner AddRenderCommand(CLI::App& app);
CommandRunner AddPickCommand(CLI::App& app);
CommandRunner AddRunCommands(CLI::App& app);        // run, merge, compare
CommandRunner AddPerceptionCommands(CLI::App& app); // train-gmm, eval-perception
CommandRunner AddPlannersCommand(CLI::App& app);    // planners
CommandRunner AddValidateCommand(CLI::App& app);    // validate (tools/validate_command.cc)
CommandRunner AddTrainAntipodalCommand(CLI::App& app);  // train-antipodal
CommandRunner AddTwinCommand(CLI::App& app);        // twin
CommandRunner AddCheckCommand(CLI::App& app);       // check (tools/check_command.cc)
CommandRunner AddViewCommand(CLI::App& app);        // view (tools/view_command.cc)
CommandRunner AddSlurmCommands(CLI::App& app);      // slurm, slurm-status (tools/slurm_command.cc)

// --- shared by the commands ---

// The backends this binary has, by name (--backend).
std::vector<std::string> BackendNames();
// What --backend real needs from the command line (the simulator ignores it).
struct BackendChoice {
  bool execute = false;       // --execute: move the real arm; otherwise a dry run
  std::filesystem::path out;  // the results folder (a dry run writes its planned motions there)
};
// Throws InputError naming the known backends for an unknown name.
std::shared_ptr<const Backend> MakeBackendByName(const std::string& name, const BackendChoice& choice = {});

// The --cell option: a bare name is models/cells/NAME.yaml, else a path; empty stays empty.
std::filesystem::path CellOption(const std::filesystem::path& cell);

// --train-missing: trains the missing objects of each scenario (frames per object) into the folder
// given, with the simulator (tools/model_training.cc).
std::function<void(const std::vector<MissingModel>&, const std::filesystem::path&)> MakeModelTrainer(int frames);

// "a,b,c" -> {"a", "b", "c"} (empty items dropped).
std::vector<std::string> SplitComma(const std::string& text);

// A seed given on the command line: digits only, below 2^64 (the same check as a YAML seed).
std::uint64_t ParseSeedOption(const std::string& option, const std::string& text);

// Sets one key of a config struct from command-line text through the same reader, type and
// range checks (and the struct's own cross-field checks) as the YAML key it overrides, e.g.
// OverrideConfig(pick, "--hold", "hold_time", "1e9") throws InputError
// "--hold: hold_time: must be in [0, 60], got 1e+09".
template <class T>
void OverrideConfig(T& config, const std::string& option, const std::string& key, const std::string& text) {
  YAML::Node map(YAML::NodeType::Map);
  map[key] = text;
  ConfigReader reader(option);
  reader.Read(map, "", config);
}

}  // namespace pb
