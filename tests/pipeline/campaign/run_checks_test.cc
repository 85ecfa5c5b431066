// What resume and merge read back is checked against the run (issue 13): run.json's keys, and
// each record's scenario, planner, trial, seed, shard and image path; paths stay inside their
// folder.
#include <gtest/gtest.h>

#include "pipeline/campaign/records.h"
#include "pipeline/campaign/run_checks.h"
#include "pipeline/campaign/suite.h"
#include "pipeline/core/check.h"

namespace pb {
namespace {

nlohmann::json KnownRun() {
  return nlohmann::json::parse(R"({
    "seed": 7, "planners": ["oracle", "gmm_handles"], "tasks_all_shards": 12, "backend": "sim",
    "scenarios": [{"name": "box", "file": "box.yaml", "trials": 4, "declutter": false, "min_success": 0.5},
                  {"name": "clear", "file": "clear.yaml", "trials": 2, "declutter": true, "min_success": null}],
    "shard": {"index": 1, "count": 1}})");
}

nlohmann::json Record(const std::string& scenario, const std::string& planner, int trial) {
  return {{"scenario", scenario}, {"planner", planner}, {"trial", trial}, {"seed", TrialSeed(7, scenario, trial)},
          {"target_shape", "box"}, {"outcome", "success"}, {"clutter", false}, {"declutter", scenario == "clear"},
          {"image", TrialImagePath(scenario, planner, trial, 0, scenario == "clear")}};
}

std::string Error(const nlohmann::json& record, const nlohmann::json& run = KnownRun()) {
  try {
    CheckRecordAgainstRun(record, run, "trials.jsonl:3");
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string RunError(const nlohmann::json& run) {
  try {
    CheckRunJson(run, "run.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(RunChecks, ARecordOfTheRunPasses) {
  EXPECT_EQ(Error(Record("box", "oracle", 3)), "(no error)");
  EXPECT_EQ(Error(Record("clear", "gmm_handles", 1)), "(no error)");
}

// Before: such records merged silently into a wrong result, an unknown scenario ended in
// std::map::at (exit 1), and an image path like ../../x.jpg made merge write outside --out.
TEST(RunChecks, ARecordThatIsNotATaskOfTheRunIsBadInput) {
  EXPECT_EQ(Error(Record("ghost", "oracle", 0)),
            "trials.jsonl:3: key 'scenario': unknown scenario 'ghost' (this run has: box, clear)");
  EXPECT_EQ(Error(Record("box", "psychic", 0)),
            "trials.jsonl:3: key 'planner': 'psychic' is not a planner of this run ([\"oracle\",\"gmm_handles\"])");
  EXPECT_EQ(Error(Record("box", "oracle", 4)),
            "trials.jsonl:3: key 'trial': 4 is not a trial of scenario 'box' (it has 4: 0 to 3)");
  nlohmann::json foreign = Record("box", "oracle", 2);
  foreign["seed"] = 12345;
  EXPECT_EQ(Error(foreign), "trials.jsonl:3: key 'seed': 12345 is not the seed this run gives trial 2 of 'box' (" +
                                std::to_string(TrialSeed(7, "box", 2)) + ")");
  nlohmann::json plain_pick = Record("box", "oracle", 2);
  plain_pick["pick"] = 1;
  EXPECT_EQ(Error(plain_pick), "trials.jsonl:3: key 'pick': a plain trial has only pick 0");
  nlohmann::json escape = Record("box", "oracle", 1);
  escape["image"] = "../../x.jpg";
  EXPECT_EQ(Error(escape), "trials.jsonl:3: key 'image': '../../x.jpg' is not this trial's image path 'trials/box/oracle/1.jpg'");
  nlohmann::json declutter = Record("box", "oracle", 1);
  declutter["declutter"] = true;
  EXPECT_NE(Error(declutter).find("key 'declutter'"), std::string::npos);
  EXPECT_NE(Error(nlohmann::json{{"scenario", "box"}}).find("key 'planner': missing"), std::string::npos);
}

TEST(RunChecks, AShardHoldsOnlyItsOwnTasks) {
  nlohmann::json run = KnownRun();
  run["shard"] = {{"index", 2}, {"count", 3}};
  // Canonical order: box/oracle 0-3 are tasks 0-3, box/gmm_handles 4-7, clear/oracle 8-9, ...
  EXPECT_EQ(Error(Record("box", "oracle", 1), run), "(no error)");  // task 1: shard 2 of 3
  EXPECT_EQ(Error(Record("box", "gmm_handles", 0), run), "(no error)");  // task 4: shard 2 of 3
  EXPECT_EQ(Error(Record("box", "oracle", 2), run),
            "trials.jsonl:3: key 'trial': trial 2 of 'box' / 'oracle' belongs to shard 3/3, not to this folder's "
            "shard 2/3");
}

TEST(RunChecks, RunJsonNeedsEveryKeyOfTheRunsIdentity) {
  EXPECT_EQ(RunError(KnownRun()), "(no error)");
  nlohmann::json r = KnownRun();
  r.erase("planners");
  EXPECT_EQ(RunError(r), "run.json: key 'planners': missing");
  r = KnownRun();
  r["scenarios"][1]["trials"] = "two";
  EXPECT_EQ(RunError(r), "run.json: key 'scenarios[1].trials': expected an integer, got \"two\"");
  r = KnownRun();
  r["tasks_all_shards"] = 11;
  EXPECT_EQ(RunError(r), "run.json: key 'tasks_all_shards': 11 does not agree with the scenarios' trials times the planners (12)");
  r = KnownRun();
  r["shard"] = {{"index", 3}, {"count", 2}};
  EXPECT_EQ(RunError(r), "run.json: key 'shard.index': must be in [1, 2], got 3");
  r = KnownRun();
  r["scenarios"][0]["min_success"] = 2;
  EXPECT_NE(RunError(r).find("key 'scenarios[0].min_success'"), std::string::npos);
  EXPECT_EQ(RunError(nlohmann::json::array()), "run.json: expected a JSON object (a pickbench run.json)");
}

TEST(RunChecks, ConfinedPathsStayInTheirFolder) {
  EXPECT_EQ(ConfinedPath("/out", "trials/a/oracle/1.jpg", "w"), std::filesystem::path("/out/trials/a/oracle/1.jpg"));
  for (const char* bad : {"../x.jpg", "trials/../../x.jpg", "/etc/passwd", "", "trials//x", "./x", "trials/"})
    EXPECT_THROW(ConfinedPath("/out", bad, "w"), InputError) << bad;
}

}  // namespace
}  // namespace pb
