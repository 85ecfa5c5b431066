#include "pipeline/campaign/suite.h"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/core/random.h"
#include "pipeline/core/config.h"
#include "pipeline/core/file_io.h"

namespace pb {

std::uint64_t StableHash(const std::string& text) {
  // FNV-1a, 64 bit (offset basis and prime from the published FNV parameters).
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : text) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

std::uint64_t TrialSeed(std::uint64_t suite_seed, const std::string& scenario_name, int trial) {
  return MixSeed(MixSeed(MixSeed(suite_seed) ^ StableHash(scenario_name)) ^
                 static_cast<std::uint64_t>(trial));
}

void SuiteEntry::Validate(const ConfigCheck& c) const {
  c.Require(c.Has("file") || !file.empty(), "file", "missing: the scenario file, relative to the suite");
  std::error_code ec;
  c.Require(std::filesystem::is_regular_file(file, ec), "file", "no such scenario file: " + file.string());
}

void Suite::Validate(const ConfigCheck& c) const {
  std::set<std::string> seen;
  for (const auto& p : planners) {
    c.Require(!p.empty(), "planners", "a planner name must not be empty");
    c.Require(seen.insert(p).second, "planners", "planner '" + p + "' listed twice");
  }
  c.Require(c.Has("scenarios"), "scenarios", "a suite needs a list of scenario files");
}

Suite ParseSuite(const std::string& yaml_text, const std::filesystem::path& file) {
  Suite s;
  s.file = file;
  s.name = file.stem().string();
  const YAML::Node root = ParseYamlText(yaml_text, file);
  std::map<std::string, int> lines;
  ConfigReader r(file, &lines);
  if (!root.IsDefined() || root.IsNull()) r.Fail(root, "(top level)", "the file is empty");
  r.Read(root, "", s);
  for (std::size_t i = 0; i < s.scenarios.size(); ++i)
    s.scenarios[i].source_line = lines["scenarios[" + std::to_string(i) + "]"];
  return s;
}

Suite LoadSuite(const std::filesystem::path& file) {
  return ParseSuite(ReadConfigFile(file, "suite file"), file);
}

bool IsSuiteFile(const std::filesystem::path& file) {
  const YAML::Node root = ParseYamlText(ReadConfigFile(file, "suite or scenario file"), file);
  return root.IsMap() && root["scenarios"] && !root["objects"];
}

}  // namespace pb
