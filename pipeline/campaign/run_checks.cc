#include "pipeline/campaign/run_checks.h"

#include <cstdint>
#include <set>

#include "pipeline/campaign/records.h"
#include "pipeline/campaign/suite.h"
#include "pipeline/core/check.h"
#include "pipeline/results/results.h"

namespace pb {

namespace {

[[noreturn]] void Bad(const std::string& where, const std::string& key, const std::string& what) {
  throw InputError(where + ": key '" + key + "': " + what);
}

const nlohmann::json& Member(const nlohmann::json& j, const std::string& key, const std::string& where,
                             const std::string& path) {
  const auto it = j.find(key);
  if (it == j.end()) Bad(where, path, "missing");
  return *it;
}

long long IntIn(const nlohmann::json& v, const std::string& where, const std::string& key, long long lo, long long hi) {
  if (!v.is_number_integer()) Bad(where, key, "expected an integer, got " + v.dump());
  if (v.is_number_unsigned() ? v.get<std::uint64_t>() > static_cast<std::uint64_t>(hi) : false)
    Bad(where, key, "out of range: " + v.dump());
  const long long x = v.is_number_unsigned() ? static_cast<long long>(v.get<std::uint64_t>()) : v.get<long long>();
  if (x < lo || x > hi) Bad(where, key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + v.dump());
  return x;
}

std::string NonEmptyString(const nlohmann::json& v, const std::string& where, const std::string& key) {
  if (!v.is_string() || v.get<std::string>().empty()) Bad(where, key, "expected a non-empty string, got " + v.dump());
  return v.get<std::string>();
}

}  // namespace

void CheckRunJson(const nlohmann::json& run, const std::filesystem::path& file) {
  const std::string where = file.string();
  if (!run.is_object()) throw InputError(where + ": expected a JSON object (a pickbench run.json)");
  const nlohmann::json& seed = Member(run, "seed", where, "seed");
  if (!seed.is_number_unsigned() && !(seed.is_number_integer() && seed.get<long long>() >= 0))
    Bad(where, "seed", "expected a non-negative integer, got " + seed.dump());
  const nlohmann::json& planners = Member(run, "planners", where, "planners");
  if (!planners.is_array() || planners.empty()) Bad(where, "planners", "expected a non-empty list of names");
  std::set<std::string> pnames;
  for (std::size_t i = 0; i < planners.size(); ++i)
    if (!pnames.insert(NonEmptyString(planners[i], where, "planners[" + std::to_string(i) + "]")).second)
      Bad(where, "planners[" + std::to_string(i) + "]", "planner given twice");
  const nlohmann::json& scenarios = Member(run, "scenarios", where, "scenarios");
  if (!scenarios.is_array() || scenarios.empty()) Bad(where, "scenarios", "expected a non-empty list");
  std::set<std::string> snames;
  long long tasks = 0;
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    const std::string k = "scenarios[" + std::to_string(i) + "]";
    const nlohmann::json& s = scenarios[i];
    if (!s.is_object()) Bad(where, k, "expected an object");
    if (!snames.insert(NonEmptyString(Member(s, "name", where, k + ".name"), where, k + ".name")).second)
      Bad(where, k + ".name", "scenario name given twice");
    tasks += IntIn(Member(s, "trials", where, k + ".trials"), where, k + ".trials", 1, 1000000);
    if (!Member(s, "declutter", where, k + ".declutter").is_boolean()) Bad(where, k + ".declutter", "expected true or false");
    const nlohmann::json& ms = Member(s, "min_success", where, k + ".min_success");
    if (!ms.is_null() && !(ms.is_number() && ms.get<double>() >= 0 && ms.get<double>() <= 1))
      Bad(where, k + ".min_success", "expected null or a number in [0, 1], got " + ms.dump());
  }
  tasks *= static_cast<long long>(planners.size());
  const long long all = IntIn(Member(run, "tasks_all_shards", where, "tasks_all_shards"), where, "tasks_all_shards", 1,
                              1LL << 40);
  if (all != tasks)
    Bad(where, "tasks_all_shards",
        std::to_string(all) + " does not agree with the scenarios' trials times the planners (" + std::to_string(tasks) + ")");
  if (const auto it = run.find("shard"); it != run.end()) {
    if (!it->is_object()) Bad(where, "shard", "expected {index, count}");
    const long long count = IntIn(Member(*it, "count", where, "shard.count"), where, "shard.count", 1, 1LL << 40);
    IntIn(Member(*it, "index", where, "shard.index"), where, "shard.index", 1, count);
  }
}

void CheckRecordAgainstRun(const nlohmann::json& record, const nlohmann::json& run, const std::string& where) {
  const TrialRecord r = ParseTrialRecord(record, where);
  // The task's place in the plan's canonical order (campaign.cc: scenario, planner, trial).
  const nlohmann::json& planners = run.at("planners");
  long long planner_index = -1;
  for (std::size_t p = 0; p < planners.size(); ++p)
    if (planners[p].get<std::string>() == r.planner) planner_index = static_cast<long long>(p);
  if (planner_index < 0) Bad(where, "planner", "'" + r.planner + "' is not a planner of this run (" + planners.dump() + ")");
  long long before = 0;  // tasks of the scenarios before this one
  const nlohmann::json* scenario = nullptr;
  std::string names;
  for (const auto& s : run.at("scenarios")) {
    names += (names.empty() ? "" : ", ") + s.at("name").get<std::string>();
    if (s.at("name").get<std::string>() == r.scenario) {
      scenario = &s;
      break;
    }
    before += s.at("trials").get<long long>() * static_cast<long long>(planners.size());
  }
  if (!scenario) Bad(where, "scenario", "unknown scenario '" + r.scenario + "' (this run has: " + names + ")");
  const long long trials = scenario->at("trials").get<long long>();
  if (r.trial >= trials)
    Bad(where, "trial", std::to_string(r.trial) + " is not a trial of scenario '" + r.scenario + "' (it has " +
                            std::to_string(trials) + ": 0 to " + std::to_string(trials - 1) + ")");
  const std::uint64_t seed = TrialSeed(run.at("seed").get<std::uint64_t>(), r.scenario, r.trial);
  if (r.seed != seed)
    Bad(where, "seed", std::to_string(r.seed) + " is not the seed this run gives trial " + std::to_string(r.trial) +
                           " of '" + r.scenario + "' (" + std::to_string(seed) + ")");
  if (r.declutter != scenario->at("declutter").get<bool>())
    Bad(where, "declutter", std::string("the run's scenario '") + r.scenario + "' has declutter " +
                                (scenario->at("declutter").get<bool>() ? "true" : "false"));
  if (!r.declutter && r.pick != 0) Bad(where, "pick", "a plain trial has only pick 0");
  if (const auto sh = run.find("shard"); sh != run.end()) {
    const long long count = sh->at("count").get<long long>(), index = sh->at("index").get<long long>();
    const long long k = before + planner_index * trials + r.trial;
    if (k % count != index - 1)
      Bad(where, "trial", "trial " + std::to_string(r.trial) + " of '" + r.scenario + "' / '" + r.planner +
                              "' belongs to shard " + std::to_string(k % count + 1) + "/" + std::to_string(count) +
                              ", not to this folder's shard " + std::to_string(index) + "/" + std::to_string(count));
  }
  if (r.image) {
    const std::string expected = TrialImagePath(r.scenario, r.planner, r.trial, r.pick, r.declutter);
    if (*r.image != expected) Bad(where, "image", "'" + *r.image + "' is not this trial's image path '" + expected + "'");
  }
}

void CheckRecordsAgainstRun(const std::vector<nlohmann::json>& records, const std::vector<int>& lines,
                            const std::filesystem::path& file, const nlohmann::json& run) {
  for (std::size_t i = 0; i < records.size(); ++i)
    CheckRecordAgainstRun(records[i], run, file.string() + ":" + std::to_string(i < lines.size() ? lines[i] : 0));
}

std::filesystem::path ConfinedPath(const std::filesystem::path& root, const std::string& relative,
                                   const std::string& where) {
  const std::filesystem::path rel(relative);
  // Plain names only: std::filesystem folds "a//b" and drops a trailing "/", so check the text.
  bool ok = !relative.empty() && rel.is_relative() && !rel.has_root_name() &&
            relative.find("//") == std::string::npos && relative.back() != '/';
  for (const auto& part : rel) ok = ok && part != ".." && part != "." && !part.empty();
  if (!ok) throw InputError(where + ": " + relative + ": leaves the folder " + root.string());
  return root / rel;
}

}  // namespace pb
