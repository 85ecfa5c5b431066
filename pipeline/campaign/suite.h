// Suite files: which scenarios a campaign (`pickbench run`) runs, how many trials of each,
// with which planners, from which base seed, and the success rate each must reach.
//
// LoadSuite() reads one YAML file strictly (unknown keys and wrong types rejected, ranges
// checked) and throws pb::InputError "FILE:LINE: KEY: problem". Scenario paths are relative
// to the suite file. scenarios/README.md documents the format.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/config.h"

namespace pb {

// One scenario of a suite: `- file.yaml`, or `- {file: file.yaml, trials: 20, min_success: 0.8}`.
struct SuiteEntry {
  std::filesystem::path file;         // the scenario file (resolved against the suite's folder)
  std::optional<int> trials;          // default: the suite's trials
  std::optional<double> min_success;  // 0-1; default: the suite's min_success
  int source_line = 0;                // line of the entry in the suite file (errors)

  static constexpr const char* kScalarKey = "file";
  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("file", file);
    v("trials", trials, Between(1, 1000000));
    v("min_success", min_success, Between(0.0, 1.0));
  }
  void Validate(const ConfigCheck& c) const;
};

struct Suite {
  std::filesystem::path file;  // where it was read from ("" for a suite made on the fly)
  std::string name;
  std::string description;
  std::uint64_t seed = 1;                     // base seed of every trial seed
  int trials = 10;                            // per scenario and planner
  std::vector<std::string> planners{"oracle"};
  std::optional<double> min_success;          // 0-1, for every scenario without its own
  std::vector<SuiteEntry> scenarios;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("name", name);
    v("description", description);
    v("seed", seed);
    v("trials", trials, Between(1, 1000000));
    v("planners", planners, Count{1});
    v("min_success", min_success, Between(0.0, 1.0));
    v("scenarios", scenarios, Count{1});
  }
  void Validate(const ConfigCheck& c) const;
};

Suite LoadSuite(const std::filesystem::path& file);
Suite ParseSuite(const std::string& yaml_text, const std::filesystem::path& file);
// A suite file has a top-level `scenarios:` list; a scenario file has `objects:`.
bool IsSuiteFile(const std::filesystem::path& file);

// A stable 64-bit hash of a name (FNV-1a), the same on every platform and build (unlike
// std::hash).
std::uint64_t StableHash(const std::string& text);

// The scene seed of trial i of a scenario: a function of (suite seed, scenario name, i) only,
// so every planner gets the same scenes (paired comparisons) and a shard or a resumed run
// the same seeds as the whole run.
std::uint64_t TrialSeed(std::uint64_t suite_seed, const std::string& scenario_name, int trial);

}  // namespace pb
