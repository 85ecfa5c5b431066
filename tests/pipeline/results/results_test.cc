// Results from trial records: reading trials.jsonl, the summary's counts and intervals, the
// paired comparison, declutter figures, thresholds, and the summary.md / junit.xml text.
#include "pipeline/results/results.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <random>

#include "pipeline/core/check.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using nlohmann::json;

json Record(const std::string& scenario, int trial, const std::string& planner, const std::string& outcome,
            const std::string& shape = "box", bool clutter = false) {
  return {{"record_version", 1}, {"scenario", scenario}, {"trial", trial}, {"pick", 0},
          {"declutter", false}, {"seed", 1000 + trial}, {"planner", planner}, {"clutter", clutter},
          {"objects_presented", clutter ? 5 : 1}, {"objects_in_bin", clutter ? 5 : 1},
          {"target", shape + "_1"}, {"target_shape", shape}, {"detected_shape", shape},
          {"outcome", outcome}, {"stage", "done"}, {"message", ""}, {"lift_height_m", 0.1},
          {"image", "trials/" + scenario + "/" + planner + "/" + std::to_string(trial) + ".jpg"},
          {"round_end", nullptr}, {"last_in_round", true}, {"pickbench_version", "0.1.0"},
          {"mujoco_version", "2.2.2"},
          {"timings", {{"total_wall_s", 0.5}, {"settle_wall_s", 0.1}, {"stages", {{"segment", 0.01}}}}}};
}

void WriteLines(const std::filesystem::path& file, const std::string& text) {
  std::ofstream(file, std::ios::binary) << text;
}

TEST(ReadTrialsJsonl, ReadsObjectsAndSkipsBlankLines) {
  const auto dir = testing::ScratchDir("results_read");
  WriteLines(dir / "t.jsonl", Record("a", 0, "p", "success").dump() + "\n\n" + Record("a", 1, "p", "missed").dump() + "\n");
  const JsonlRead r = ReadTrialsJsonl(dir / "t.jsonl", false);
  ASSERT_EQ(r.records.size(), 2u);
  EXPECT_EQ(r.line_numbers, (std::vector<int>{1, 3}));
  EXPECT_FALSE(r.dropped_torn_last_line);
  EXPECT_FALSE(r.missing_final_newline);
  EXPECT_EQ(r.valid_bytes, std::filesystem::file_size(dir / "t.jsonl"));
  EXPECT_EQ(r.records[1]["outcome"], "missed");
}

TEST(ReadTrialsJsonl, MalformedLineNamesFileAndLine) {
  const auto dir = testing::ScratchDir("results_bad_line");
  WriteLines(dir / "t.jsonl", Record("a", 0, "p", "success").dump() + "\n{\"scenario\": \n" +
                                  Record("a", 1, "p", "success").dump() + "\n");
  try {
    ReadTrialsJsonl(dir / "t.jsonl", true);  // tolerance is for the last line only
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("t.jsonl:2: not valid JSON"), std::string::npos) << e.what();
  }
  WriteLines(dir / "array.jsonl", "[1, 2]\n");
  try {
    ReadTrialsJsonl(dir / "array.jsonl", false);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("array.jsonl:1: expected a JSON object, got array"), std::string::npos)
        << e.what();
  }
  try {
    ReadTrialsJsonl(dir / "missing.jsonl", false);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.jsonl: trial records: no such file"), std::string::npos) << e.what();
  }
}

TEST(ReadTrialsJsonl, TornLastLineToleratedOnlyWhenAsked) {
  const auto dir = testing::ScratchDir("results_torn");
  const std::string good = Record("a", 0, "p", "success").dump() + "\n";
  const std::string torn = Record("a", 1, "p", "success").dump().substr(0, 40);
  WriteLines(dir / "t.jsonl", good + torn);
  const JsonlRead r = ReadTrialsJsonl(dir / "t.jsonl", true);
  EXPECT_EQ(r.records.size(), 1u);
  EXPECT_TRUE(r.dropped_torn_last_line);
  EXPECT_EQ(r.valid_bytes, good.size());
  try {
    ReadTrialsJsonl(dir / "t.jsonl", false);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("t.jsonl:2: torn last line"), std::string::npos) << e.what();
  }
  // A complete last record without its newline is kept, and said so.
  WriteLines(dir / "n.jsonl", good + Record("a", 1, "p", "success").dump());
  const JsonlRead n = ReadTrialsJsonl(dir / "n.jsonl", false);
  EXPECT_EQ(n.records.size(), 2u);
  EXPECT_TRUE(n.missing_final_newline);
  EXPECT_EQ(n.valid_bytes, std::filesystem::file_size(dir / "n.jsonl"));
}

TEST(ParseTrialRecord, NamesTheRecordAndKey) {
  json r = Record("a", 0, "p", "success");
  r.erase("outcome");
  try {
    Summarize(std::vector<json>{Record("a", 1, "p", "success"), r}, {});
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("record 2 (scenario 'a', planner 'p', trial 0, pick 0): key 'outcome': missing"),
              std::string::npos)
        << e.what();
  }
  json bad = Record("a", 0, "p", "exploded");
  EXPECT_THROW(ParseTrialRecord(bad, "x"), InputError);
  try {
    ParseTrialRecord(bad, "x");
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown outcome 'exploded'"), std::string::npos) << e.what();
  }
  json t = Record("a", 0, "p", "success");
  t["trial"] = "zero";
  EXPECT_THROW(ParseTrialRecord(t, "x"), InputError);
  t = Record("a", 0, "p", "success");
  t["clutter"] = 1;
  EXPECT_THROW(ParseTrialRecord(t, "x"), InputError);
  t = Record("a", 0, "p", "success");
  t["seed"] = -3;
  EXPECT_THROW(ParseTrialRecord(t, "x"), InputError);
  const TrialRecord ok = ParseTrialRecord(Record("a", 0, "p", "success"), "x");
  EXPECT_EQ(ok.timings.at("total_wall_s"), 0.5);
  EXPECT_EQ(ok.timings.at("stage:segment"), 0.01);
  EXPECT_EQ(*ok.image, "trials/a/p/0.jpg");
}

// Two planners on 10 paired trials of a single-box and a cluttered scenario.
std::vector<json> PairedSet() {
  std::vector<json> v;
  // single_box: A succeeds 9/10 (fails trial 3), B 6/10 (fails 0, 1, 2, 3).
  for (int i = 0; i < 10; ++i) {
    v.push_back(Record("single_box", i, "alpha", i == 3 ? "missed" : "success", "box", false));
    v.push_back(Record("single_box", i, "beta", i <= 3 ? (i == 0 ? "no_grasp" : "slipped") : "success", "box", false));
  }
  // clutter: cylinders then spheres; A 4/6, B 5/6.
  for (int i = 0; i < 6; ++i) {
    const std::string shape = i < 3 ? "cylinder" : "sphere";
    v.push_back(Record("clutter", i, "alpha", i == 1 || i == 4 ? "collision" : "success", shape, true));
    v.push_back(Record("clutter", i, "beta", i == 4 ? "wrong_object" : "success", shape, true));
  }
  return v;
}

TEST(Summarize, CountsRatesAndTableThree) {
  std::vector<json> v = PairedSet();
  v[0]["detected_shape"] = "cylinder";  // alpha, single_box trial 0: shape wrong, pick fine
  const Summary s = Summarize(v, {});
  EXPECT_EQ(s.records, 32);
  EXPECT_EQ(s.plain_trials, 32);
  EXPECT_EQ(s.planners, (std::vector<std::string>{"alpha", "beta"}));
  EXPECT_EQ(s.scenarios, (std::vector<std::string>{"clutter", "single_box"}));
  const PlannerSummary& a = s.by_planner.at("alpha");
  EXPECT_EQ(a.overall.successes, 13);
  EXPECT_EQ(a.overall.trials, 16);
  EXPECT_DOUBLE_EQ(a.overall.rate, 13.0 / 16);
  EXPECT_EQ(a.overall.ci.low, WilsonInterval(13, 16).low);
  EXPECT_EQ(a.by_shape.at("box").successes, 9);
  EXPECT_EQ(a.by_shape.at("cylinder").successes, 2);
  EXPECT_EQ(a.by_shape.at("sphere").trials, 3);
  EXPECT_EQ(a.by_layout.at(kSingle).trials, 10);
  EXPECT_EQ(a.by_layout.at(kCluttered).successes, 4);
  EXPECT_EQ(s.Success("alpha", kCluttered, "sphere").successes, 2);
  EXPECT_EQ(s.Success("alpha", kSingle, "box").successes, 9);
  EXPECT_EQ(s.Success("beta").successes, 11);
  EXPECT_THROW(s.Success("gamma"), InputError);
  EXPECT_THROW(s.Success("alpha", kSingle, "sphere"), InputError);
  // P: 9 of alpha's 10 single boxes were detected as boxes.
  EXPECT_EQ(a.shape_detected.at(kSingle).at("box").successes, 9);
  EXPECT_EQ(a.shape_detected.at(kAll).at(kAll).successes, 15);
  // Every outcome is listed, zeros included.
  EXPECT_EQ(a.outcomes.size(), std::size(kOutcomes));
  EXPECT_EQ(a.outcomes.at("collision"), 2);
  EXPECT_EQ(a.outcomes.at("missed"), 1);
  EXPECT_EQ(a.outcomes.at("timeout"), 0);
  EXPECT_EQ(s.by_planner.at("beta").outcomes.at("slipped"), 3);
  EXPECT_EQ(s.pickbench_versions, (std::vector<std::string>{"0.1.0"}));
  EXPECT_EQ(s.timing.at("alpha").records, 16);
  EXPECT_DOUBLE_EQ(s.timing.at("alpha").total_wall_s, 8.0);
  EXPECT_DOUBLE_EQ(s.timing.at("alpha").mean.at("stage:segment"), 0.01);
}

TEST(Summarize, PairedComparison) {
  const Summary s = Summarize(PairedSet(), {});
  ASSERT_EQ(s.comparisons.size(), 3u);  // pooled, clutter, single_box
  const PlannerComparison& all = s.comparisons[0];
  EXPECT_EQ(all.planner_a, "alpha");
  EXPECT_EQ(all.planner_b, "beta");
  EXPECT_EQ(all.scenario, kAll);
  // single_box: both 6, only alpha 3 (trials 0-2), only beta 0, neither 1 (trial 3);
  // clutter: both 3, only alpha 1 (trial 4), only beta 2 (trials 1, 4? no: 1 only), neither 0.
  EXPECT_EQ(all.test.pairs, 16);
  const PlannerComparison& box = s.comparisons[2];
  EXPECT_EQ(box.scenario, "single_box");
  EXPECT_EQ(box.test.both_success, 6);
  EXPECT_EQ(box.test.only_a, 3);
  EXPECT_EQ(box.test.only_b, 0);
  EXPECT_EQ(box.test.both_fail, 1);
  EXPECT_EQ(box.test.method, "exact_binomial");
  EXPECT_DOUBLE_EQ(box.test.p_value, 0.25);  // 2 * (1/2)^3
  EXPECT_DOUBLE_EQ(box.test.difference, 0.3);
  const PlannerComparison& cl = s.comparisons[1];
  EXPECT_EQ(cl.test.both_success, 4);  // trials 0, 2, 3, 5
  EXPECT_EQ(cl.test.only_a, 0);
  EXPECT_EQ(cl.test.only_b, 1);        // trial 1
  EXPECT_EQ(cl.test.both_fail, 1);     // trial 4
  EXPECT_EQ(all.test.only_a, 3);
  EXPECT_EQ(all.test.only_b, 1);
  EXPECT_EQ(all.unpaired, 0);

  // A missing partner counts as unpaired; different seeds for one trial are an error.
  std::vector<json> v = PairedSet();
  v.pop_back();
  EXPECT_EQ(Summarize(v, {}).comparisons[0].unpaired, 1);
  v = PairedSet();
  v[1]["seed"] = 7;
  try {
    Summarize(v, {});
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("did not run the same scenes"), std::string::npos) << e.what();
  }
}

TEST(Summarize, DuplicateTrialIsAnError) {
  std::vector<json> v = PairedSet();
  v.push_back(v[5]);
  try {
    Summarize(v, {});
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("two records for scenario 'single_box', planner 'beta', trial 2"),
              std::string::npos)
        << e.what();
  }
}

TEST(Summarize, ThresholdsAndCases) {
  SuccessThresholds t;
  t.suite_default = 0.5;
  t.per_scenario["single_box"] = 0.8;
  EXPECT_EQ(*t.For("clutter"), 0.5);
  EXPECT_EQ(*t.For("single_box"), 0.8);
  Summary s = Summarize(PairedSet(), t);
  ASSERT_EQ(s.cases.size(), 4u);
  EXPECT_EQ(s.cases[0].scenario, "clutter");
  EXPECT_EQ(s.cases[0].planner, "alpha");
  EXPECT_TRUE(s.Case("clutter", "alpha").passed);            // 4/6 >= 0.5
  EXPECT_TRUE(s.Case("single_box", "alpha").passed);         // 9/10 >= 0.8
  const CaseResult& fail = s.Case("single_box", "beta");     // 6/10 < 0.8
  EXPECT_FALSE(fail.passed);
  EXPECT_NE(fail.message.find("success 60.0 %"), std::string::npos) << fail.message;
  EXPECT_NE(fail.message.find("below the minimum 80.0 %"), std::string::npos) << fail.message;
  EXPECT_NE(fail.message.find("no_grasp 1, slipped 3"), std::string::npos) << fail.message;
  EXPECT_DOUBLE_EQ(fail.wall_s, 5.0);
  EXPECT_FALSE(s.all_passed);
  // The command line wins over the suite.
  t.command_line = 0.6;
  s = Summarize(PairedSet(), t);
  EXPECT_TRUE(s.all_passed);
  // Exactly at the threshold passes; no threshold passes; no records fails.
  t.command_line = 0.9;
  EXPECT_TRUE(Summarize(PairedSet(), t).Case("single_box", "alpha").passed);
  EXPECT_TRUE(Summarize(PairedSet(), {}).all_passed);
  const Summary empty = Summarize(std::vector<json>{}, {});
  EXPECT_FALSE(empty.all_passed);
  EXPECT_NE(JUnitXml(empty).find("no_trials"), std::string::npos);
  EXPECT_THROW(s.Case("nope", "alpha"), InputError);
}

json Pick(int round, int pick, const std::string& outcome, int presented, bool last,
          const std::string& round_end = "") {
  json r = Record("pile", round, "alpha", outcome, "box", true);
  r["declutter"] = true;
  r["pick"] = pick;
  r["objects_presented"] = presented;
  r["last_in_round"] = last;
  r["round_end"] = round_end.empty() ? json(nullptr) : json(round_end);
  return r;
}

TEST(Summarize, DeclutterFollowsTheVgnProtocol) {
  std::vector<json> v = {
      // Round 0: 3 objects, all removed in 3 picks.
      Pick(0, 0, "success", 3, false), Pick(0, 1, "success", 3, false), Pick(0, 2, "success", 3, true, "clear"),
      // Round 1: 4 objects; success, two failures in a row -> ends; 1 of 4 removed.
      Pick(1, 0, "success", 4, false), Pick(1, 1, "slipped", 4, false), Pick(1, 2, "missed", 4, true, "two_failures"),
      // Round 2: 2 objects; one removed, then no grasp found (not an attempt).
      Pick(2, 0, "success", 2, false), Pick(2, 1, "no_grasp", 2, true, "no_grasp")};
  SuccessThresholds t;
  t.command_line = 0.7;
  const Summary s = Summarize(v, t);
  EXPECT_EQ(s.declutter_picks, 8);
  EXPECT_EQ(s.plain_trials, 0);
  ASSERT_EQ(s.declutter.size(), 1u);
  const DeclutterSummary& d = s.declutter[0];
  EXPECT_EQ(d.rounds, 3);
  EXPECT_EQ(d.picks, 8);
  EXPECT_EQ(d.attempts, 7);
  EXPECT_EQ(d.successes, 5);
  EXPECT_DOUBLE_EQ(d.grasp_success.rate, 5.0 / 7);
  EXPECT_DOUBLE_EQ(d.declutter_rate, (1.0 + 0.25 + 0.5) / 3);
  EXPECT_EQ(d.objects_presented, 9);
  EXPECT_EQ(d.objects_removed, 5);
  EXPECT_EQ(d.round_ends, (std::map<std::string, int>{{"clear", 1}, {"no_grasp", 1}, {"two_failures", 1}}));
  // The test case uses the grasp success rate: 5/7 = 71 % >= 70 %.
  EXPECT_TRUE(s.Case("pile", "alpha").declutter);
  EXPECT_EQ(s.Case("pile", "alpha").rate.trials, 7);
  EXPECT_TRUE(s.all_passed);
  // Declutter picks are not plain trials: no Table III cell, no pairing.
  EXPECT_THROW(s.Success("alpha"), InputError);
  EXPECT_TRUE(s.comparisons.empty());
  // An interrupted round (no last pick) is counted as incomplete.
  v.pop_back();
  EXPECT_EQ(Summarize(v, {}).declutter[0].round_ends.at("incomplete"), 1);
  // A scenario cannot be both.
  v.push_back(Record("pile", 9, "alpha", "success", "box", true));
  EXPECT_THROW(Summarize(v, {}), InputError);
}

TEST(Summarize, OrderDoesNotMatterSoShardsMergeToTheSameSummary) {
  const std::vector<json> v = PairedSet();
  SuccessThresholds t;
  t.suite_default = 0.75;
  const std::string whole = SummaryToJson(Summarize(v, t)).dump();
  // Two shards (alternate trials) concatenated in the other order, then shuffled.
  std::vector<json> merged;
  for (std::size_t i = 1; i < v.size(); i += 2) merged.push_back(v[i]);
  for (std::size_t i = 0; i < v.size(); i += 2) merged.push_back(v[i]);
  EXPECT_EQ(SummaryToJson(Summarize(merged, t)).dump(), whole);
  std::mt19937 rng(5);
  std::shuffle(merged.begin(), merged.end(), rng);
  const Summary s = Summarize(merged, t);
  EXPECT_EQ(SummaryToJson(s).dump(), whole);
  EXPECT_EQ(SummaryMarkdown(s), SummaryMarkdown(Summarize(v, t)));
  EXPECT_EQ(JUnitXml(s), JUnitXml(Summarize(v, t)));
}

TEST(Writers, SummaryJsonMarkdownAndJUnit) {
  SuccessThresholds t;
  t.per_scenario["single_box"] = 0.8;
  const Summary s = Summarize(PairedSet(), t);
  const json j = SummaryToJson(s);
  EXPECT_EQ(j["by_planner"]["alpha"]["overall"]["successes"], 13);
  EXPECT_EQ(j["by_planner"]["alpha"]["table3"]["pick_success_H"]["cluttered"]["sphere"]["trials"], 3);
  EXPECT_EQ(j["cases"].size(), 4u);
  EXPECT_EQ(j["cases"][3]["passed"], false);
  EXPECT_EQ(j["cases"][3]["threshold"], 0.8);
  EXPECT_EQ(j["cases"][0]["threshold"], nullptr);
  EXPECT_EQ(j["comparisons"][0]["method"], "exact_binomial");
  EXPECT_TRUE(j.contains("timing"));

  const std::string md = SummaryMarkdown(s);
  EXPECT_NE(md.find("**FAILED**: 3 of 4 test cases"), std::string::npos) << md;
  EXPECT_NE(md.find("| single_box | beta | 60.0 % [31.3, 83.2] | 6/10 | 80.0 % | **FAIL** |"), std::string::npos) << md;
  EXPECT_NE(md.find("| alpha | 16 | 81.2 % [57.0, 93.4] |"), std::string::npos) << md;
  EXPECT_NE(md.find("| alpha | beta | single_box | 10 | 6 | 3 | 0 | 1 | +30.0 pts |"), std::string::npos) << md;

  const std::string xml = JUnitXml(s);
  EXPECT_NE(xml.find("<testsuites name=\"pickbench\" tests=\"4\" failures=\"1\""), std::string::npos) << xml;
  EXPECT_NE(xml.find("<testsuite name=\"pickbench.beta\" tests=\"2\" failures=\"1\""), std::string::npos) << xml;
  EXPECT_NE(xml.find("<testcase name=\"single_box\" classname=\"pickbench.beta\" time=\"5.000\">\n"
                     "      <failure message=\"success 60.0 %"),
            std::string::npos)
      << xml;
  EXPECT_EQ(std::count(xml.begin(), xml.end(), '<') - std::count(xml.begin(), xml.end(), '>'), 0);

  // Names are escaped in the XML.
  SuccessThresholds all;
  all.command_line = 1.0;
  const std::string odd = JUnitXml(Summarize(std::vector<json>{Record("a<b&\"c\"", 0, "p'q", "missed")}, all));
  EXPECT_NE(odd.find("<testcase name=\"a&lt;b&amp;&quot;c&quot;\" classname=\"pickbench.p&apos;q\""), std::string::npos) << odd;
  EXPECT_EQ(odd.find("a<b"), std::string::npos);

  const auto dir = testing::ScratchDir("results_writers");
  WriteSummaryJson(s, dir / "summary.json");
  WriteSummaryMarkdown(s, dir / "summary.md");
  EXPECT_FALSE(WriteJUnitXml(s, dir / "junit.xml"));
  std::ifstream in(dir / "summary.json");
  EXPECT_EQ(json::parse(in), j);
  try {
    WriteSummaryJson(s, dir / "no_such_dir" / "summary.json");
    FAIL() << "no error";
  } catch (const IoError& e) {  // a failed write is a run-time failure (exit 1), naming the path
    EXPECT_NE(std::string(e.what()).find("summary.json: cannot write"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pb
