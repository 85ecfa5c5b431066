// Results of a pick campaign, derived from the trial records of `trials.jsonl` alone:
// reading the file, the summary (success rates with Wilson intervals per planner, scenario,
// true shape and single vs cluttered as in Table III of Kundu et al. 2021, failure classes,
// paired planner comparisons, declutter figures), and the summary.json, summary.md and
// junit.xml writers. The HTML report is in pipeline/report_html.h.
//
// Everything is a function of the set of records, not of their order: records are sorted by
// (scenario, planner, trial, pick) first and every table is keyed and sorted by name, so a
// merged shard run gives the same summary as the unsplit run. Wall-clock figures differ
// between runs and are kept apart, under "timing" (and in junit.xml's time attributes).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/outcome.h"
#include "pipeline/results/statistics.h"

namespace pb {


// ---- Reading trials.jsonl ----

struct JsonlRead {
  std::vector<nlohmann::json> records;
  std::vector<int> line_numbers;          // 1-based line of each record
  bool dropped_torn_last_line = false;    // a torn last line was tolerated and left out
  bool missing_final_newline = false;     // the last record has no '\n' after it
  std::uintmax_t valid_bytes = 0;         // bytes up to and including the last good line
};

// Reads one JSON object per line; blank lines are skipped. A malformed line throws InputError
// "FILE:LINE: ..." naming the problem. A last line without a trailing newline that does not
// parse is a torn write (an interrupted run): tolerated and dropped when
// `tolerate_torn_last_line`, an InputError otherwise. A missing file is an InputError.
JsonlRead ReadTrialsJsonl(const std::filesystem::path& file, bool tolerate_torn_last_line);
// The same from the file's text (`file` names it in messages).
JsonlRead ParseTrialsJsonl(const std::string& text, const std::filesystem::path& file, bool tolerate_torn_last_line);

// ---- One record ----

// The fields of a trials.jsonl record that the results use (schema: record_version 1).
struct TrialRecord {
  std::string scenario, planner;
  int trial = 0, pick = 0;
  std::uint64_t seed = 0;
  bool declutter = false, clutter = false, last_in_round = true;
  int objects_presented = 1, objects_in_bin = 1;
  std::string target, target_shape, detected_shape;  // detected_shape "" when null
  std::string outcome, stage, message;
  double lift_height_m = 0;
  std::optional<std::string> image;      // relative to the out dir
  std::optional<std::string> strip_image;  // the grasp seen from the recording camera: approach, close, lift, hold
  std::optional<std::string> after_image;  // the recording camera after the lift
  std::optional<std::string> view;         // the 3D view's data (<trial>.view.json; its page <trial>.view.html)
  std::optional<std::string> round_end;  // declutter, last pick of a round
  std::string pickbench_version, mujoco_version;
  std::map<std::string, double> timings;  // numeric timings; stages as "stage:<name>"
  // Perturbed draws of the trial (pickbench run --perturb): how many, and the share that succeeded.
  int perturbed_draws = 0;
  double perturbed_success_fraction = 0;

  bool success() const { return outcome == "success"; }
  // "scenario 'x', planner 'y', trial 3" (and ", pick 2" for declutter), for messages.
  std::string Describe() const;
};

// Parses and checks one record. Required: scenario, trial, seed, planner, target_shape,
// outcome (one of kOutcomes), clutter; the rest default when absent. Throws InputError
// "WHERE: key 'k': ..." for a missing key or a wrong type.
TrialRecord ParseTrialRecord(const nlohmann::json& record, const std::string& where);

// ---- Thresholds ----

// Minimum success rates (0..1) for the junit test cases. The command line wins over the
// suite's per-scenario value, which wins over the suite's default; no value: no threshold.
struct SuccessThresholds {
  std::optional<double> command_line;          // --min-success
  std::map<std::string, double> per_scenario;  // the suite's min_success per scenario
  std::optional<double> suite_default;         // the suite's top-level min_success
  std::optional<double> For(const std::string& scenario) const;
};

// ---- The summary ----

struct Rate {
  int successes = 0, trials = 0;
  double rate = 0;        // successes / trials (0 when no trials)
  Interval ci{0.0, 1.0};  // 95 % Wilson
};
Rate MakeRate(int successes, int trials);

// Layout names (the rows of Table III) and the "everything" key used in the maps below.
inline constexpr const char* kSingle = "single";
inline constexpr const char* kCluttered = "cluttered";
inline constexpr const char* kAll = "all";

struct PlannerSummary {
  // Plain (non-declutter) trials: the pick success rate, overall and split.
  Rate overall;
  std::map<std::string, Rate> by_shape;    // true shape
  std::map<std::string, Rate> by_layout;   // single / cluttered
  // Table III: [layout or "all"][shape or "all"]. H = pick success, P = detected shape equals
  // the true shape.
  std::map<std::string, std::map<std::string, Rate>> success;
  std::map<std::string, std::map<std::string, Rate>> shape_detected;
  // Outcome counts over all of the planner's records (plain trials and declutter picks), every
  // known outcome listed (zero included).
  std::map<std::string, int> outcomes;
};

// One junit test case: scenario x planner.
struct CaseResult {
  std::string scenario, planner;
  bool declutter = false;
  Rate rate;                         // plain: successes / trials; declutter: / attempts
  std::optional<double> threshold;   // minimum rate
  bool passed = false;               // trials > 0 and rate >= threshold (if any)
  std::string message;               // why it failed ("" when passed)
  std::map<std::string, int> outcomes;  // non-zero outcome counts
  double wall_s = 0;                 // sum of total_wall_s (varies between runs)
};

// Two planners on the same (scenario, trial) seeds: McNemar and the paired difference A - B.
struct PlannerComparison {
  std::string planner_a, planner_b;  // a < b by name
  std::string scenario;              // kAll = all plain scenarios pooled
  McNemarResult test;
  int unpaired = 0;                  // trials of either planner without a partner
};

// VGN clutter-removal figures for one declutter scenario and planner.
struct DeclutterSummary {
  std::string scenario, planner;
  int rounds = 0, picks = 0, attempts = 0, successes = 0;
  Rate grasp_success;            // successes / attempts (GSR)
  double declutter_rate = 0;     // mean over rounds of successes / objects_presented (DR)
  int objects_presented = 0, objects_removed = 0;  // summed over rounds
  std::map<std::string, int> round_ends;           // clear, no_grasp, two_failures, ...
};

// Robust success under perturbation (pickbench run --perturb) for one scenario (or kAll) and
// planner, over its plain trials that carry perturbed draws.
struct RobustnessSummary {
  std::string scenario, planner;
  int trials = 0, draws = 0;   // trials, and perturbed draws in all
  Rate nominal;                // the nominal outcome's success rate
  double robust = 0;           // mean over trials of the share of draws that succeeded
  Rate all_draws;              // trials that succeeded in every draw
  int nominal_only = 0;        // nominal successes that succeeded in fewer than half the draws
};

struct PlannerTiming {
  int records = 0;
  double total_wall_s = 0;             // sum
  std::map<std::string, double> mean;  // mean of each timing key over the records having it
};

struct Summary {
  int records = 0, plain_trials = 0, declutter_picks = 0;
  std::vector<std::string> planners, scenarios;     // sorted by name
  std::map<std::string, bool> scenario_declutter;   // scenario -> clears the bin
  std::map<std::string, PlannerSummary> by_planner;
  std::vector<CaseResult> cases;                    // by scenario, then planner
  std::vector<PlannerComparison> comparisons;       // by (a, b), pooled first, then scenario
  std::vector<DeclutterSummary> declutter;          // by scenario, then planner
  std::vector<RobustnessSummary> robustness;        // by scenario (kAll first), then planner
  std::map<std::string, PlannerTiming> timing;      // varies between runs
  std::vector<std::string> pickbench_versions, mujoco_versions;  // distinct, sorted
  bool all_passed = false;  // every case passed (false when there are no cases)

  // Pick success of `planner` over plain trials, e.g. Success("oracle", "cluttered", "box").
  // layout: "all", "single" or "cluttered"; shape: "all" or a true shape. Throws InputError
  // naming what exists when the planner or the cell has no trials.
  const Rate& Success(const std::string& planner, const std::string& layout = kAll,
                      const std::string& shape = kAll) const;
  // The test case of a scenario and planner; throws InputError when absent.
  const CaseResult& Case(const std::string& scenario, const std::string& planner) const;
};

// The summary of a set of records (in any order). Throws InputError naming the record for a
// malformed one, two records with the same (scenario, planner, trial, pick), or two planners
// whose trials of one scenario have different seeds (the run was not paired). An empty set
// gives an empty summary with all_passed == false.
Summary Summarize(const std::vector<nlohmann::json>& records, const SuccessThresholds& thresholds);
Summary Summarize(const std::vector<TrialRecord>& records, const SuccessThresholds& thresholds);

// ---- Writers ----

// summary.json: deterministic (sorted keys); wall-clock figures only under "timing".
nlohmann::json SummaryToJson(const Summary& summary);
// summary.md: Markdown tables.
std::string SummaryMarkdown(const Summary& summary);
// junit.xml: <testsuites><testsuite name="pickbench:<planner>"><testcase name="<scenario>"
// classname="pickbench.<planner>" time="s"> with a <failure message=...> when below threshold.
std::string JUnitXml(const Summary& summary);

// Write the above; throw IoError naming the file when it cannot be written.
void WriteSummaryJson(const Summary& summary, const std::filesystem::path& file);
void WriteSummaryMarkdown(const Summary& summary, const std::filesystem::path& file);
// Returns summary.all_passed.
bool WriteJUnitXml(const Summary& summary, const std::filesystem::path& file);

// Writes text to a file (binary, truncating); IoError naming the file and errno on failure.
void WriteTextFile(const std::filesystem::path& file, const std::string& text);

// Percent with one decimal, e.g. "83.3 %"; and "83.3 % [71.2, 91.0]" with the interval.
std::string Percent(double fraction);
std::string RateText(const Rate& rate);

}  // namespace pb
