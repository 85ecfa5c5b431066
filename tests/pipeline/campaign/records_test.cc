// The one record writer: what `pick`, `run` and `merge` write parses as a record with every
// field the summaries need, for every outcome there is.
#include <gtest/gtest.h>

#include "pipeline/campaign/records.h"
#include "pipeline/core/check.h"
#include "pipeline/core/outcome.h"
#include "pipeline/results/results.h"

namespace pb {
namespace {

TrialResult Example(const std::string& outcome) {
  TrialResult r;
  r.scenario = "single_box";
  r.trial = 4;
  r.seed = 77;
  r.planner = "oracle";
  r.backend = "sim";
  r.target = "box_1";
  r.target_shape = "box";
  r.outcome = outcome;
  r.message = "dropped at 0.05 m";
  r.lift_height = 0.05;
  r.total_wall_s = 0.8;
  return r;
}

TEST(Records, ATrialRecordParsesForEveryOutcome) {
  RecordContext ctx;
  ctx.scenario_file = "scenarios/single_box.yaml";
  ctx.clutter = true;
  ctx.versions = {{"mujoco_version", "2.2.2"}};
  for (const char* outcome : kOutcomes) {
    const nlohmann::json j = MakeTrialRecord(Example(outcome), ctx);
    const TrialRecord rec = ParseTrialRecord(j, "trial");
    EXPECT_EQ(rec.outcome, outcome);
    EXPECT_TRUE(rec.clutter);
    EXPECT_EQ(rec.seed, 77u);
    EXPECT_DOUBLE_EQ(rec.lift_height_m, 0.05);
    EXPECT_DOUBLE_EQ(rec.timings.at("total_wall_s"), 0.8);
    EXPECT_EQ(j.at("mujoco_version"), "2.2.2");
    EXPECT_EQ(j.at("backend"), "sim");
    EXPECT_EQ(j.at("scenario_file"), "scenarios/single_box.yaml");
    const Summary s = Summarize(std::vector<nlohmann::json>{j}, {});
    EXPECT_EQ(s.by_planner.at("oracle").outcomes.at(outcome), 1) << outcome;
  }
}

TEST(Records, AnUnknownOutcomeIsRejected) {
  const nlohmann::json j = MakeTrialRecord(Example("vanished"), {});
  EXPECT_THROW(ParseTrialRecord(j, "trial"), InputError);
}

TEST(Records, ImagePathsStayInsideTheResultsFolder) {
  EXPECT_EQ(TrialImagePath("../../etc", "a/b", 3, 1, true), "trials/.._.._etc/a_b/3_1.jpg");
  EXPECT_EQ(TrialImagePath("..", ".", 0, 0, false), "trials/_../_./0.jpg");
  EXPECT_EQ(SafeFileName(""), "_");
}

}  // namespace
}  // namespace pb
