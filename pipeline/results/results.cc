#include "pipeline/results/results.h"

#include "pipeline/core/file_io.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <tuple>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/json_input.h"

namespace pb {

namespace {

bool IsKnownOutcome(const std::string& outcome) {
  for (const char* o : kOutcomes)
    if (outcome == o) return true;
  return false;
}

bool IsAttempt(const std::string& outcome) {
  for (const char* o : kNoAttemptOutcomes)
    if (outcome == o) return false;
  return true;
}

std::string KnownOutcomesText() {
  std::string s;
  for (const char* o : kOutcomes) s += (s.empty() ? "" : ", ") + std::string(o);
  return s;
}

std::string TypeName(const nlohmann::json& v) { return v.type_name(); }

[[noreturn]] void Bad(const std::string& where, const std::string& key, const std::string& what) {
  throw InputError(where + ": key '" + key + "': " + what);
}

const nlohmann::json* Find(const nlohmann::json& j, const std::string& key) {
  auto it = j.find(key);
  return it == j.end() ? nullptr : &*it;
}

const nlohmann::json& Need(const nlohmann::json& j, const std::string& key, const std::string& where) {
  const nlohmann::json* v = Find(j, key);
  if (!v) Bad(where, key, "missing");
  return *v;
}

std::string String(const nlohmann::json& v, const std::string& key, const std::string& where) {
  if (!v.is_string()) Bad(where, key, "expected a string, got " + TypeName(v));
  return v.get<std::string>();
}

std::string NeedString(const nlohmann::json& j, const std::string& key, const std::string& where) {
  std::string s = String(Need(j, key, where), key, where);
  if (s.empty()) Bad(where, key, "empty");
  return s;
}

std::string OptString(const nlohmann::json& j, const std::string& key, const std::string& where) {
  const nlohmann::json* v = Find(j, key);
  if (!v || v->is_null()) return "";
  return String(*v, key, where);
}

std::optional<std::string> NullableString(const nlohmann::json& j, const std::string& key,
                                          const std::string& where) {
  const nlohmann::json* v = Find(j, key);
  if (!v || v->is_null()) return std::nullopt;
  return String(*v, key, where);
}

int Int(const nlohmann::json& v, const std::string& key, const std::string& where, int min) {
  if (!v.is_number_integer()) Bad(where, key, "expected an integer, got " + TypeName(v));
  const auto x = v.get<std::int64_t>();
  if (x < min || x > std::numeric_limits<int>::max())
    Bad(where, key, "out of range: " + std::to_string(x));
  return static_cast<int>(x);
}

int OptInt(const nlohmann::json& j, const std::string& key, const std::string& where, int def, int min) {
  const nlohmann::json* v = Find(j, key);
  return v ? Int(*v, key, where, min) : def;
}

bool Bool(const nlohmann::json& v, const std::string& key, const std::string& where) {
  if (!v.is_boolean()) Bad(where, key, "expected true or false, got " + TypeName(v));
  return v.get<bool>();
}

bool OptBool(const nlohmann::json& j, const std::string& key, const std::string& where, bool def) {
  const nlohmann::json* v = Find(j, key);
  return v ? Bool(*v, key, where) : def;
}

double OptNumber(const nlohmann::json& j, const std::string& key, const std::string& where, double def) {
  const nlohmann::json* v = Find(j, key);
  if (!v || v->is_null()) return def;
  if (!v->is_number()) Bad(where, key, "expected a number, got " + TypeName(*v));
  return v->get<double>();
}

std::string Fmt(const char* format, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, x);
  return buf;
}

// Sort key of a record: the canonical order, independent of the input order.
auto Key(const TrialRecord& r) { return std::tie(r.scenario, r.planner, r.trial, r.pick); }

std::map<std::string, int> ZeroOutcomes() {
  std::map<std::string, int> m;
  for (const char* o : kOutcomes) m[o] = 0;
  return m;
}

struct Counter {
  int s = 0, n = 0;
  void Add(bool success) {
    ++n;
    s += success ? 1 : 0;
  }
  Rate rate() const { return MakeRate(s, n); }
};

std::string OutcomeList(const std::map<std::string, int>& outcomes, bool failures_only) {
  std::string s;
  for (const auto& [o, n] : outcomes) {
    if (n == 0 || (failures_only && o == "success")) continue;
    s += (s.empty() ? "" : ", ") + o + " " + std::to_string(n);
  }
  return s;
}

}  // namespace

// ---- Reading ----

JsonlRead ReadTrialsJsonl(const std::filesystem::path& file, bool tolerate_torn_last_line) {
  // A regular file within the size limit (never a FIFO or a device, pipeline/core/file_io.h).
  return ParseTrialsJsonl(ReadInputFile(file, "trial records"), file, tolerate_torn_last_line);
}

JsonlRead ParseTrialsJsonl(const std::string& text, const std::filesystem::path& file, bool tolerate_torn_last_line) {

  JsonlRead out;
  std::size_t pos = 0;
  int line = 0;
  while (pos < text.size()) {
    ++line;
    const std::size_t nl = text.find('\n', pos);
    const bool has_newline = nl != std::string::npos;
    const std::size_t end = has_newline ? nl : text.size();
    const std::string content = text.substr(pos, end - pos);
    const std::size_t next = has_newline ? nl + 1 : text.size();
    const std::string where = file.string() + ":" + std::to_string(line);
    if (content.find_first_not_of(" \t\r") == std::string::npos) {
      pos = next;
      if (has_newline) out.valid_bytes = next;
      continue;
    }
    nlohmann::json j;
    std::string parse_error;
    bool syntax = false;  // not JSON at all (a torn write), rather than a duplicate key or too deep
    try {
      j = ParseJsonInput(content, where, false);
    } catch (const InputError& e) {
      parse_error = e.what();
      syntax = parse_error.find("parse error") != std::string::npos;
    }
    if (!parse_error.empty()) {
      if (!has_newline && syntax) {
        if (tolerate_torn_last_line) {
          out.dropped_torn_last_line = true;
          break;
        }
        throw InputError(where + ": torn last line (not valid JSON and no newline at the end: "
                                 "the run was interrupted while writing it)");
      }
      throw InputError(parse_error);
    }
    if (!j.is_object()) throw InputError(where + ": expected a JSON object, got " + TypeName(j));
    out.records.push_back(std::move(j));
    out.line_numbers.push_back(line);
    out.missing_final_newline = !has_newline;
    out.valid_bytes = next;
    pos = next;
  }
  return out;
}

// ---- Records ----

std::string TrialRecord::Describe() const {
  std::string s = "scenario '" + scenario + "', planner '" + planner + "', trial " + std::to_string(trial);
  if (declutter) s += ", pick " + std::to_string(pick);
  return s;
}

TrialRecord ParseTrialRecord(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw InputError(where + ": expected a JSON object, got " + TypeName(j));
  TrialRecord r;
  r.scenario = NeedString(j, "scenario", where);
  r.planner = NeedString(j, "planner", where);
  r.trial = Int(Need(j, "trial", where), "trial", where, 0);
  const nlohmann::json& seed = Need(j, "seed", where);
  if (!seed.is_number_integer() || (!seed.is_number_unsigned() && seed.get<std::int64_t>() < 0))
    Bad(where, "seed", "expected a non-negative integer, got " + seed.dump());
  r.seed = seed.get<std::uint64_t>();
  r.outcome = NeedString(j, "outcome", where);
  if (!IsKnownOutcome(r.outcome))
    Bad(where, "outcome", "unknown outcome '" + r.outcome + "' (known: " + KnownOutcomesText() + ")");
  r.target_shape = NeedString(j, "target_shape", where);
  r.clutter = Bool(Need(j, "clutter", where), "clutter", where);
  r.pick = OptInt(j, "pick", where, 0, 0);
  r.declutter = OptBool(j, "declutter", where, false);
  r.last_in_round = OptBool(j, "last_in_round", where, true);
  r.objects_presented = OptInt(j, "objects_presented", where, 1, 0);
  r.objects_in_bin = OptInt(j, "objects_in_bin", where, 1, 0);
  r.target = OptString(j, "target", where);
  r.detected_shape = OptString(j, "detected_shape", where);
  r.stage = OptString(j, "stage", where);
  r.message = OptString(j, "message", where);
  r.lift_height_m = OptNumber(j, "lift_height_m", where, 0);
  r.image = NullableString(j, "image", where);
  if (r.image && r.image->empty()) Bad(where, "image", "empty path (use null for no image)");
  if (j.contains("strip_image")) r.strip_image = NullableString(j, "strip_image", where);
  if (j.contains("after_image")) r.after_image = NullableString(j, "after_image", where);
  if (j.contains("view")) r.view = NullableString(j, "view", where);
  r.round_end = NullableString(j, "round_end", where);
  if (const nlohmann::json* pj = Find(j, "perturbation"); pj && !pj->is_null()) {
    if (!pj->is_object() || !pj->contains("draws") || !(*pj)["draws"].is_number_integer() ||
        !pj->contains("success_fraction") || !(*pj)["success_fraction"].is_number())
      Bad(where, "perturbation", "expected {draws, successes, success_fraction, outcomes}");
    r.perturbed_draws = (*pj)["draws"].get<int>();
    r.perturbed_success_fraction = (*pj)["success_fraction"].get<double>();
    if (r.perturbed_draws < 1 || !(r.perturbed_success_fraction >= 0 && r.perturbed_success_fraction <= 1))
      Bad(where, "perturbation", "draws must be >= 1 and success_fraction in [0, 1]");
  }
  r.pickbench_version = OptString(j, "pickbench_version", where);
  r.mujoco_version = OptString(j, "mujoco_version", where);
  if (r.declutter && r.objects_presented < 1)
    Bad(where, "objects_presented", "a declutter round presents at least one object");
  if (const nlohmann::json* t = Find(j, "timings"); t && !t->is_null()) {
    if (!t->is_object()) Bad(where, "timings", "expected an object, got " + TypeName(*t));
    for (const auto& [k, v] : t->items()) {
      if (v.is_number()) {
        r.timings[k] = v.get<double>();
      } else if (k == "stages" && v.is_object()) {
        for (const auto& [stage, s] : v.items())
          if (s.is_number()) r.timings["stage:" + stage] = s.get<double>();
      }
    }
  }
  return r;
}

// ---- Thresholds and rates ----

std::optional<double> SuccessThresholds::For(const std::string& scenario) const {
  if (command_line) return command_line;
  if (auto it = per_scenario.find(scenario); it != per_scenario.end()) return it->second;
  return suite_default;
}

Rate MakeRate(int successes, int trials) {
  Rate r;
  r.successes = successes;
  r.trials = trials;
  r.rate = trials > 0 ? double(successes) / trials : 0.0;
  r.ci = WilsonInterval(successes, trials);
  return r;
}

std::string Percent(double fraction) { return Fmt("%.1f %%", 100 * fraction); }

std::string RateText(const Rate& r) {
  if (r.trials == 0) return "- (no trials)";
  return Percent(r.rate) + " [" + Fmt("%.1f", 100 * r.ci.low) + ", " + Fmt("%.1f", 100 * r.ci.high) + "]";
}

const Rate& Summary::Success(const std::string& planner, const std::string& layout,
                             const std::string& shape) const {
  auto p = by_planner.find(planner);
  if (p == by_planner.end()) {
    std::string known;
    for (const auto& n : planners) known += (known.empty() ? "" : ", ") + n;
    throw InputError("no trials of planner '" + planner + "' (planners: " + known + ")");
  }
  auto l = p->second.success.find(layout);
  if (l != p->second.success.end()) {
    auto s = l->second.find(shape);
    if (s != l->second.end()) return s->second;
  }
  std::string known;
  for (const auto& [ln, shapes] : p->second.success)
    for (const auto& [sn, r] : shapes) known += (known.empty() ? "" : ", ") + ln + "/" + sn;
  throw InputError("planner '" + planner + "' has no plain trials for layout '" + layout +
                   "', shape '" + shape + "' (has: " + known + ")");
}

const CaseResult& Summary::Case(const std::string& scenario, const std::string& planner) const {
  for (const auto& c : cases)
    if (c.scenario == scenario && c.planner == planner) return c;
  throw InputError("no test case for scenario '" + scenario + "' and planner '" + planner + "'");
}

// ---- Summarize ----

Summary Summarize(const std::vector<nlohmann::json>& records, const SuccessThresholds& thresholds) {
  std::vector<TrialRecord> parsed;
  parsed.reserve(records.size());
  for (std::size_t i = 0; i < records.size(); ++i) {
    std::string where = "record " + std::to_string(i + 1);
    // Name the record by what it has of its key, for people to find it in trials.jsonl.
    if (records[i].is_object()) {
      std::string key;
      for (const char* k : {"scenario", "planner", "trial", "pick"}) {
        const nlohmann::json* v = Find(records[i], k);
        if (!v || !(v->is_string() || v->is_number_integer())) continue;
        key += (key.empty() ? "" : ", ") + std::string(k) + " " + (v->is_string() ? "'" + v->get<std::string>() + "'" : v->dump());
      }
      if (!key.empty()) where += " (" + key + ")";
    }
    parsed.push_back(ParseTrialRecord(records[i], where));
  }
  return Summarize(parsed, thresholds);
}

Summary Summarize(const std::vector<TrialRecord>& input, const SuccessThresholds& thresholds) {
  std::vector<TrialRecord> recs = input;
  std::sort(recs.begin(), recs.end(), [](const TrialRecord& a, const TrialRecord& b) { return Key(a) < Key(b); });
  for (std::size_t i = 1; i < recs.size(); ++i)
    if (Key(recs[i - 1]) == Key(recs[i]))
      throw InputError("two records for " + recs[i].Describe() + " (a trial was repeated)");

  Summary sum;
  sum.records = static_cast<int>(recs.size());
  std::set<std::string> planners, scenarios, pv, mv;
  for (const auto& r : recs) {
    planners.insert(r.planner);
    scenarios.insert(r.scenario);
    auto [it, inserted] = sum.scenario_declutter.emplace(r.scenario, r.declutter);
    if (!inserted && it->second != r.declutter)
      throw InputError(r.Describe() + ": the scenario has both declutter and plain records");
    if (!r.pickbench_version.empty()) pv.insert(r.pickbench_version);
    if (!r.mujoco_version.empty()) mv.insert(r.mujoco_version);
    (r.declutter ? sum.declutter_picks : sum.plain_trials)++;
  }
  sum.planners.assign(planners.begin(), planners.end());
  sum.scenarios.assign(scenarios.begin(), scenarios.end());
  sum.pickbench_versions.assign(pv.begin(), pv.end());
  sum.mujoco_versions.assign(mv.begin(), mv.end());

  // Per planner: plain-trial rates by layout x shape, outcome counts, timings.
  for (const auto& planner : sum.planners) {
    PlannerSummary ps;
    ps.outcomes = ZeroOutcomes();
    std::map<std::string, std::map<std::string, Counter>> success, detected;
    PlannerTiming timing;
    std::map<std::string, std::pair<double, int>> timing_sums;
    for (const auto& r : recs) {
      if (r.planner != planner) continue;
      ps.outcomes[r.outcome]++;
      ++timing.records;
      for (const auto& [k, v] : r.timings) {
        timing_sums[k].first += v;
        timing_sums[k].second++;
      }
      if (auto it = r.timings.find("total_wall_s"); it != r.timings.end()) timing.total_wall_s += it->second;
      if (r.declutter) continue;
      const std::string layout = r.clutter ? kCluttered : kSingle;
      const bool shape_ok = !r.detected_shape.empty() && r.detected_shape == r.target_shape;
      for (const std::string& l : {layout, std::string(kAll)})
        for (const std::string& s : {r.target_shape, std::string(kAll)}) {
          success[l][s].Add(r.success());
          detected[l][s].Add(shape_ok);
        }
    }
    for (const auto& [l, shapes] : success)
      for (const auto& [s, c] : shapes) ps.success[l][s] = c.rate();
    for (const auto& [l, shapes] : detected)
      for (const auto& [s, c] : shapes) ps.shape_detected[l][s] = c.rate();
    if (auto it = ps.success.find(kAll); it != ps.success.end()) {
      ps.overall = it->second.at(kAll);
      for (const auto& [s, rate] : it->second)
        if (s != kAll) ps.by_shape[s] = rate;
    }
    for (const char* l : {kSingle, kCluttered})
      if (auto it = ps.success.find(l); it != ps.success.end()) ps.by_layout[l] = it->second.at(kAll);
    for (const auto& [k, v] : timing_sums) timing.mean[k] = v.first / v.second;
    sum.by_planner[planner] = std::move(ps);
    sum.timing[planner] = std::move(timing);
  }

  // Declutter figures, per scenario and planner, from the rounds (records sharing a trial).
  for (const auto& scenario : sum.scenarios) {
    if (!sum.scenario_declutter.at(scenario)) continue;
    for (const auto& planner : sum.planners) {
      DeclutterSummary d;
      d.scenario = scenario;
      d.planner = planner;
      double dr_sum = 0;
      std::size_t i = 0;
      while (i < recs.size()) {
        const TrialRecord& first = recs[i];
        std::size_t j = i;
        while (j < recs.size() && recs[j].scenario == first.scenario && recs[j].planner == first.planner &&
               recs[j].trial == first.trial)
          ++j;
        if (first.scenario == scenario && first.planner == planner) {
          int successes = 0, presented = 0;
          std::string end = "incomplete";
          for (std::size_t k = i; k < j; ++k) {
            const TrialRecord& r = recs[k];
            ++d.picks;
            if (IsAttempt(r.outcome)) ++d.attempts;
            if (r.success()) ++successes;
            presented = std::max(presented, r.objects_presented);
            if (r.last_in_round) end = r.round_end.value_or("unspecified");
          }
          ++d.rounds;
          d.successes += successes;
          d.objects_presented += presented;
          d.objects_removed += successes;
          dr_sum += std::min(1.0, double(successes) / presented);
          d.round_ends[end]++;
        }
        i = j;
      }
      if (d.rounds == 0) continue;
      d.grasp_success = MakeRate(d.successes, d.attempts);
      d.declutter_rate = dr_sum / d.rounds;
      sum.declutter.push_back(std::move(d));
    }
  }

  // Test cases, scenario x planner.
  for (const auto& scenario : sum.scenarios) {
    const bool declutter = sum.scenario_declutter.at(scenario);
    for (const auto& planner : sum.planners) {
      CaseResult c;
      c.scenario = scenario;
      c.planner = planner;
      c.declutter = declutter;
      Counter counter;
      bool any = false;
      for (const auto& r : recs) {
        if (r.scenario != scenario || r.planner != planner) continue;
        any = true;
        c.outcomes[r.outcome]++;
        if (auto it = r.timings.find("total_wall_s"); it != r.timings.end()) c.wall_s += it->second;
        if (!declutter || IsAttempt(r.outcome)) counter.Add(r.success());
      }
      if (!any) continue;
      c.rate = counter.rate();
      c.threshold = thresholds.For(scenario);
      const std::string unit = declutter ? "grasp attempts" : "trials";
      if (c.rate.trials == 0) {
        c.message = "no " + unit + " (outcomes: " + OutcomeList(c.outcomes, false) + ")";
      } else if (c.threshold && c.rate.rate < *c.threshold) {
        c.message = std::string(declutter ? "grasp success " : "success ") + RateText(c.rate) + ", " +
                    std::to_string(c.rate.successes) + "/" + std::to_string(c.rate.trials) + " " + unit +
                    ", below the minimum " + Percent(*c.threshold) + "; failures: " +
                    OutcomeList(c.outcomes, true);
      }
      c.passed = c.message.empty();
      sum.cases.push_back(std::move(c));
    }
  }
  sum.all_passed = !sum.cases.empty() &&
                   std::all_of(sum.cases.begin(), sum.cases.end(), [](const CaseResult& c) { return c.passed; });

  // Robustness under perturbation: per scenario (and all pooled) and planner.
  {
    struct Acc {
      int trials = 0, draws = 0, ok = 0, all_ok = 0, nominal_only = 0;
      double fraction_sum = 0;
    };
    std::map<std::pair<std::string, std::string>, Acc> acc;
    for (const auto& r : recs) {
      if (r.declutter || r.perturbed_draws == 0) continue;
      for (const std::string& sc : {std::string(kAll), r.scenario}) {
        Acc& a = acc[{sc, r.planner}];
        ++a.trials;
        a.draws += r.perturbed_draws;
        a.ok += r.success();
        a.fraction_sum += r.perturbed_success_fraction;
        a.all_ok += r.perturbed_success_fraction >= 1.0;
        a.nominal_only += r.success() && r.perturbed_success_fraction < 0.5;
      }
    }
    for (const auto& [key, a] : acc) {
      RobustnessSummary rs;
      rs.scenario = key.first;
      rs.planner = key.second;
      rs.trials = a.trials;
      rs.draws = a.draws;
      rs.nominal = MakeRate(a.ok, a.trials);
      rs.robust = a.fraction_sum / a.trials;
      rs.all_draws = MakeRate(a.all_ok, a.trials);
      rs.nominal_only = a.nominal_only;
      sum.robustness.push_back(rs);
    }
    std::stable_sort(sum.robustness.begin(), sum.robustness.end(), [](const auto& x, const auto& y) {
      return (x.scenario != kAll) < (y.scenario != kAll);
    });
  }

  // Paired comparisons on plain trials: the same (scenario, trial) for both planners.
  std::map<std::pair<std::string, int>, std::map<std::string, const TrialRecord*>> by_trial;
  for (const auto& r : recs)
    if (!r.declutter) by_trial[{r.scenario, r.trial}][r.planner] = &r;
  for (std::size_t ia = 0; ia < sum.planners.size(); ++ia) {
    for (std::size_t ib = ia + 1; ib < sum.planners.size(); ++ib) {
      const std::string& a = sum.planners[ia];
      const std::string& b = sum.planners[ib];
      // [scenario] -> table a, b, c, d and unpaired; kAll pools them.
      std::map<std::string, std::array<int, 5>> tables;
      for (const auto& [key, by_planner] : by_trial) {
        auto ra = by_planner.find(a), rb = by_planner.find(b);
        if (ra == by_planner.end() && rb == by_planner.end()) continue;
        for (const std::string& scope : {std::string(kAll), key.first}) {
          auto& t = tables[scope];
          if (ra == by_planner.end() || rb == by_planner.end()) {
            ++t[4];
            continue;
          }
          if (ra->second->seed != rb->second->seed)
            throw InputError(ra->second->Describe() + " has seed " + std::to_string(ra->second->seed) +
                             " but planner '" + b + "' has seed " + std::to_string(rb->second->seed) +
                             " for the same trial: the planners did not run the same scenes");
          const bool sa = ra->second->success(), sb = rb->second->success();
          ++t[sa && sb ? 0 : sa ? 1 : sb ? 2 : 3];
        }
      }
      // Pooled first, then scenarios by name.
      std::vector<std::string> scopes;
      if (tables.count(kAll)) scopes.push_back(kAll);
      for (const auto& [scope, t] : tables)
        if (scope != kAll) scopes.push_back(scope);
      for (const auto& scope : scopes) {
        const auto& t = tables.at(scope);
        if (t[0] + t[1] + t[2] + t[3] == 0 && scope != kAll) continue;
        PlannerComparison pc;
        pc.planner_a = a;
        pc.planner_b = b;
        pc.scenario = scope;
        pc.test = McNemar(t[0], t[1], t[2], t[3]);
        pc.unpaired = t[4];
        sum.comparisons.push_back(std::move(pc));
      }
    }
  }
  return sum;
}

// ---- summary.json ----

namespace {

nlohmann::json RateJson(const Rate& r) {
  return {{"successes", r.successes}, {"trials", r.trials}, {"rate", r.rate},
          {"ci95", {r.ci.low, r.ci.high}}};
}

nlohmann::json TableJson(const std::map<std::string, std::map<std::string, Rate>>& t) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [l, shapes] : t)
    for (const auto& [s, r] : shapes) j[l][s] = RateJson(r);
  return j;
}

}  // namespace

nlohmann::json SummaryToJson(const Summary& s) {
  nlohmann::json j;
  j["summary_version"] = 1;
  j["records"] = s.records;
  j["plain_trials"] = s.plain_trials;
  j["declutter_picks"] = s.declutter_picks;
  j["planners"] = s.planners;
  j["scenarios"] = nlohmann::json::array();
  for (const auto& sc : s.scenarios)
    j["scenarios"].push_back({{"name", sc}, {"declutter", s.scenario_declutter.at(sc)}});
  j["all_passed"] = s.all_passed;
  j["versions"] = {{"pickbench", s.pickbench_versions}, {"mujoco", s.mujoco_versions}};
  j["statistics"] = {{"interval", "Wilson score, 95 %"},
                     {"paired_difference", "Newcombe paired score interval (method 10), 95 %"},
                     {"mcnemar", "exact two-sided binomial below " + std::to_string(kMcNemarExactBelow) +
                                     " discordant pairs, else chi-square with continuity correction"}};
  nlohmann::json planners = nlohmann::json::object();
  for (const auto& [name, p] : s.by_planner) {
    nlohmann::json pj;
    pj["overall"] = RateJson(p.overall);
    pj["by_shape"] = nlohmann::json::object();
    for (const auto& [k, r] : p.by_shape) pj["by_shape"][k] = RateJson(r);
    pj["by_layout"] = nlohmann::json::object();
    for (const auto& [k, r] : p.by_layout) pj["by_layout"][k] = RateJson(r);
    pj["table3"] = {{"pick_success_H", TableJson(p.success)}, {"shape_detected_P", TableJson(p.shape_detected)}};
    pj["outcomes"] = p.outcomes;
    planners[name] = pj;
  }
  j["by_planner"] = planners;
  j["cases"] = nlohmann::json::array();
  for (const auto& c : s.cases) {
    nlohmann::json cj = {{"scenario", c.scenario}, {"planner", c.planner}, {"declutter", c.declutter},
                         {"rate", RateJson(c.rate)}, {"passed", c.passed}, {"message", c.message},
                         {"outcomes", c.outcomes}};
    cj["threshold"] = c.threshold ? nlohmann::json(*c.threshold) : nlohmann::json(nullptr);
    j["cases"].push_back(cj);
  }
  j["robustness"] = nlohmann::json::array();
  for (const auto& r : s.robustness)
    j["robustness"].push_back({{"scenario", r.scenario}, {"planner", r.planner}, {"trials", r.trials},
                               {"draws", r.draws}, {"nominal", RateJson(r.nominal)}, {"robust_success", r.robust},
                               {"success_in_every_draw", RateJson(r.all_draws)}, {"nominal_only", r.nominal_only}});
  j["comparisons"] = nlohmann::json::array();
  for (const auto& c : s.comparisons) {
    const auto& t = c.test;
    j["comparisons"].push_back(
        {{"planner_a", c.planner_a}, {"planner_b", c.planner_b}, {"scenario", c.scenario},
         {"pairs", t.pairs}, {"both_success", t.both_success}, {"only_a", t.only_a},
         {"only_b", t.only_b}, {"both_fail", t.both_fail}, {"rate_a", t.rate_a}, {"rate_b", t.rate_b},
         {"difference", t.difference}, {"difference_ci95", {t.difference_ci.low, t.difference_ci.high}},
         {"method", t.method}, {"statistic", t.statistic}, {"p_value", t.p_value}, {"unpaired", c.unpaired}});
  }
  j["declutter"] = nlohmann::json::array();
  for (const auto& d : s.declutter)
    j["declutter"].push_back({{"scenario", d.scenario}, {"planner", d.planner}, {"rounds", d.rounds},
                              {"picks", d.picks}, {"attempts", d.attempts}, {"successes", d.successes},
                              {"grasp_success_rate", RateJson(d.grasp_success)},
                              {"declutter_rate", d.declutter_rate},
                              {"objects_presented", d.objects_presented},
                              {"objects_removed", d.objects_removed}, {"round_ends", d.round_ends}});
  nlohmann::json timing = nlohmann::json::object();
  for (const auto& [name, t] : s.timing)
    timing[name] = {{"records", t.records}, {"total_wall_s", t.total_wall_s}, {"mean_s", t.mean}};
  j["timing"] = timing;
  return j;
}

// ---- summary.md ----

namespace {

std::string Md(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += "\\|";
    else if (c == '\n') out += ' ';
    else out += c;
  }
  return out;
}

std::string Row(const std::vector<std::string>& cells) {
  std::string s = "|";
  for (const auto& c : cells) s += " " + c + " |";
  return s + "\n";
}

std::string Header(const std::vector<std::string>& cells) {
  std::string s = Row(cells) + "|";
  for (std::size_t i = 0; i < cells.size(); ++i) s += "---|";
  return s + "\n";
}

std::string Count(const Rate& r) { return std::to_string(r.successes) + "/" + std::to_string(r.trials); }

std::vector<std::string> Shapes(const Summary& s) {
  std::set<std::string> shapes;
  for (const auto& [n, p] : s.by_planner)
    for (const auto& [shape, r] : p.by_shape) shapes.insert(shape);
  return {shapes.begin(), shapes.end()};
}

}  // namespace

std::string SummaryMarkdown(const Summary& s) {
  std::ostringstream md;
  md << "# pickbench results\n\n";
  int failed = 0;
  for (const auto& c : s.cases) failed += c.passed ? 0 : 1;
  md << "**" << (s.all_passed ? "PASSED" : "FAILED") << "**: " << s.cases.size() - failed << " of "
     << s.cases.size() << " test cases (scenario x planner) passed. " << s.records << " records ("
     << s.plain_trials << " trials, " << s.declutter_picks << " declutter picks).";
  if (!s.pickbench_versions.empty()) {
    md << " pickbench";
    for (const auto& v : s.pickbench_versions) md << " " << v;
  }
  if (!s.mujoco_versions.empty()) {
    md << ", MuJoCo";
    for (const auto& v : s.mujoco_versions) md << " " << v;
  }
  md << "\n\nRates are successes / trials with a 95 % Wilson interval in brackets.\n\n";

  md << "## Success per planner\n\n"
     << Header({"planner", "trials", "success", "single", "cluttered"});
  for (const auto& [name, planner] : s.by_planner) {
    const auto& p = planner;  // clang 14 (the fuzz build) cannot capture a structured binding
    auto layout = [&](const char* l) {
      auto it = p.by_layout.find(l);
      return it == p.by_layout.end() ? std::string("-") : RateText(it->second) + " (" + Count(it->second) + ")";
    };
    md << Row({Md(name), std::to_string(p.overall.trials), RateText(p.overall), layout(kSingle), layout(kCluttered)});
  }

  md << "\n## Test cases\n\n"
     << Header({"scenario", "planner", "success", "n", "minimum", "result", "failures"});
  for (const auto& c : s.cases)
    md << Row({Md(c.scenario) + (c.declutter ? " (declutter)" : ""), Md(c.planner), RateText(c.rate), Count(c.rate),
               c.threshold ? Percent(*c.threshold) : "-", c.passed ? "pass" : "**FAIL**",
               Md(OutcomeList(c.outcomes, true))});

  if (!s.robustness.empty()) {
    md << "\n## Robustness under perturbation\n\n"
       << "Each trial was also run under perturbed draws of its scenario (`--perturb`): robust = the mean share "
          "of draws that succeeded; nominal only = nominal successes that succeeded in fewer than half the "
          "draws (fragile grasps).\n\n"
       << Header({"scenario", "planner", "trials", "draws", "nominal", "robust", "every draw", "nominal only"});
    for (const auto& r : s.robustness)
      md << Row({Md(r.scenario), Md(r.planner), std::to_string(r.trials), std::to_string(r.draws),
                 RateText(r.nominal), Percent(r.robust), RateText(r.all_draws), std::to_string(r.nominal_only)});
  }

  const std::vector<std::string> shapes = Shapes(s);
  if (!shapes.empty()) {
    md << "\n## Per true shape and layout (Table III layout)\n\n"
       << "P: the planner's detected shape equals the true shape; H: the pick succeeded.\n";
    for (const auto& [name, planner] : s.by_planner) {
      const auto& p = planner;  // clang 14 cannot capture a structured binding
      if (p.overall.trials == 0) continue;
      md << "\n### " << Md(name) << "\n\n";
      std::vector<std::string> head = {"scene"};
      for (const auto& sh : shapes) {
        head.push_back(sh + " P");
        head.push_back(sh + " H");
      }
      head.push_back("all P");
      head.push_back("all H");
      md << Header(head);
      for (const char* l : {kSingle, kCluttered, kAll}) {
        auto it = p.success.find(l);
        if (it == p.success.end()) continue;
        std::vector<std::string> row = {l};
        auto cell = [&](const std::string& sh) {
          auto h = it->second.find(sh);
          if (h == it->second.end()) {
            row.push_back("-");
            row.push_back("-");
            return;
          }
          const Rate& pr = p.shape_detected.at(l).at(sh);
          row.push_back(Percent(pr.rate));
          row.push_back(RateText(h->second) + " (" + Count(h->second) + ")");
        };
        for (const auto& sh : shapes) cell(sh);
        cell(kAll);
        md << Row(row);
      }
    }
  }

  md << "\n## Outcomes\n\n";
  std::vector<std::string> head = {"planner"};
  for (const char* o : kOutcomes) head.push_back(o);
  md << Header(head);
  for (const auto& [name, p] : s.by_planner) {
    std::vector<std::string> row = {Md(name)};
    for (const char* o : kOutcomes) row.push_back(std::to_string(p.outcomes.at(o)));
    md << Row(row);
  }

  if (!s.comparisons.empty()) {
    md << "\n## Paired comparisons\n\n"
       << "The same seeded scenes for both planners. Difference = rate A - rate B with Newcombe's "
          "paired 95 % interval; McNemar's test on the discordant pairs (exact binomial below "
       << kMcNemarExactBelow << " discordant pairs, else chi-square with continuity correction).\n\n"
       << Header({"A", "B", "scenario", "pairs", "both", "only A", "only B", "neither", "A - B", "95 % CI",
                  "test", "p"});
    for (const auto& c : s.comparisons) {
      const auto& t = c.test;
      md << Row({Md(c.planner_a), Md(c.planner_b), Md(c.scenario), std::to_string(t.pairs),
                 std::to_string(t.both_success), std::to_string(t.only_a), std::to_string(t.only_b),
                 std::to_string(t.both_fail), Fmt("%+.1f", 100 * t.difference) + " pts",
                 "[" + Fmt("%+.1f", 100 * t.difference_ci.low) + ", " + Fmt("%+.1f", 100 * t.difference_ci.high) + "]",
                 t.method == "exact_binomial" ? "exact" : "chi2 cc", Fmt("%.3g", t.p_value)});
    }
  }

  if (!s.declutter.empty()) {
    md << "\n## Declutter (VGN protocol)\n\n"
       << "Grasp success rate = successes / grasp attempts; declutter rate = objects removed / "
          "objects presented per round, averaged over rounds. A round ends when the bin is clear, "
          "no grasp is found, or two picks in a row fail.\n\n"
       << Header({"scenario", "planner", "rounds", "attempts", "grasp success", "declutter rate", "round ends"});
    for (const auto& d : s.declutter) {
      std::string ends;
      for (const auto& [e, n] : d.round_ends) ends += (ends.empty() ? "" : ", ") + e + " " + std::to_string(n);
      md << Row({Md(d.scenario), Md(d.planner), std::to_string(d.rounds), std::to_string(d.attempts),
                 RateText(d.grasp_success), Percent(d.declutter_rate), Md(ends)});
    }
  }

  md << "\n## Timing (wall clock; varies between runs)\n\n" << Header({"planner", "records", "total", "mean per record"});
  for (const auto& [name, t] : s.timing) {
    auto mean = t.mean.find("total_wall_s");
    md << Row({Md(name), std::to_string(t.records), Fmt("%.1f s", t.total_wall_s),
               mean == t.mean.end() ? "-" : Fmt("%.3f s", mean->second)});
  }
  return md.str();
}

// ---- junit.xml ----

namespace {

// Escapes text for XML attributes and content; drops control characters XML 1.0 forbids.
std::string Xml(const std::string& s) {
  std::string out;
  for (unsigned char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default:
        if (c >= 0x20 || c == '\t' || c == '\n' || c == '\r') out += static_cast<char>(c);
    }
  }
  return out;
}

}  // namespace

std::string JUnitXml(const Summary& s) {
  std::ostringstream x;
  int failures = 0;
  double total_time = 0;
  for (const auto& c : s.cases) {
    failures += c.passed ? 0 : 1;
    total_time += c.wall_s;
  }
  const bool empty = s.cases.empty();
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  x << "<testsuites name=\"pickbench\" tests=\"" << (empty ? 1 : s.cases.size()) << "\" failures=\""
    << (empty ? 1 : failures) << "\" errors=\"0\" time=\"" << Fmt("%.3f", total_time) << "\">\n";
  if (empty) {
    x << "  <testsuite name=\"pickbench\" tests=\"1\" failures=\"1\" errors=\"0\" skipped=\"0\" time=\"0\">\n"
      << "    <testcase name=\"no_trials\" classname=\"pickbench\" time=\"0\">\n"
      << "      <failure message=\"no trial records\" type=\"no_trials\"/>\n"
      << "    </testcase>\n  </testsuite>\n";
  }
  for (const auto& planner : s.planners) {
    int n = 0, f = 0;
    double t = 0;
    for (const auto& c : s.cases)
      if (c.planner == planner) {
        ++n;
        f += c.passed ? 0 : 1;
        t += c.wall_s;
      }
    if (n == 0) continue;
    x << "  <testsuite name=\"pickbench." << Xml(planner) << "\" tests=\"" << n << "\" failures=\"" << f
      << "\" errors=\"0\" skipped=\"0\" time=\"" << Fmt("%.3f", t) << "\">\n";
    for (const auto& c : s.cases) {
      if (c.planner != planner) continue;
      x << "    <testcase name=\"" << Xml(c.scenario) << "\" classname=\"pickbench." << Xml(planner)
        << "\" time=\"" << Fmt("%.3f", c.wall_s) << "\">\n";
      if (!c.passed)
        x << "      <failure message=\"" << Xml(c.message) << "\" type=\"below_min_success\">"
          << Xml(c.message) << "</failure>\n";
      x << "      <system-out>" << Xml((c.declutter ? "grasp success " : "success ") + RateText(c.rate) + " (" +
                                       Count(c.rate) + "), minimum " +
                                       (c.threshold ? Percent(*c.threshold) : std::string("none")) +
                                       "; outcomes: " + OutcomeList(c.outcomes, false))
        << "</system-out>\n";
      x << "    </testcase>\n";
    }
    x << "  </testsuite>\n";
  }
  x << "</testsuites>\n";
  return x.str();
}

// ---- Files ----

void WriteTextFile(const std::filesystem::path& file, const std::string& text) { WriteFile(file, text); }

void WriteSummaryJson(const Summary& summary, const std::filesystem::path& file) {
  WriteTextFile(file, SummaryToJson(summary).dump(2) + "\n");
}

void WriteSummaryMarkdown(const Summary& summary, const std::filesystem::path& file) {
  WriteTextFile(file, SummaryMarkdown(summary));
}

bool WriteJUnitXml(const Summary& summary, const std::filesystem::path& file) {
  WriteTextFile(file, JUnitXml(summary));
  return summary.all_passed;
}

}  // namespace pb
