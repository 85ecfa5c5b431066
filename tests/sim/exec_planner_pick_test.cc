// External planners in picks and campaigns: the example planner (examples/exec_planner/) over
// the protocol, and a planner that crashes on every other request, whose trials end with
// `planner_error` and the planner's message while the campaign runs all its trials.
#include <gtest/gtest.h>

#include "pipeline/campaign/campaign.h"
#include "sim/sim_backend.h"
#include "tests/test_data.h"

namespace pb {
namespace {

const std::string kPython = "/usr/bin/python3 ";  // Debian's, with python3-numpy (tools/setup)

TEST(ExecPlannerPick, CrashingPlannerGivesPlannerErrorTrialsAndTheCampaignGoesOn) {
  CampaignOptions options;
  options.backend = MakeSimBackend();
  options.inputs = {testing::RepoPath("scenarios/single_box.yaml")};
  const std::string planner =
      "exec:" + kPython + testing::RepoPath("tests/data/exec_planners/misbehaving_planner.py").string() +
      " crash_every_other";
  options.planners = {planner};
  options.trials = 4;
  options.jobs = 1;  // one worker: its program sees requests 1, 2, 1 (fresh), 2
  const CampaignSummary summary = RunCampaign(options);
  ASSERT_EQ(summary.records.size(), 4u);
  int errors = 0;
  for (const auto& r : summary.records) {
    const std::string outcome = r.at("outcome");
    if (outcome == "planner_error") {
      ++errors;
      EXPECT_NE(r.at("message").get<std::string>().find("simulated failure on request 2"), std::string::npos) << r.dump();
    } else {
      // The program's fixed handle (0.5, 0, 0.4) is nowhere near the box: anything but an error.
      EXPECT_NE(outcome, "error") << r.dump();
    }
  }
  EXPECT_EQ(errors, 2);
}

TEST(ExecPlannerPick, ExamplePlannerPicksASingleBox) {
  CampaignOptions options;
  options.backend = MakeSimBackend();
  options.inputs = {testing::RepoPath("scenarios/single_box.yaml")};
  const std::string planner =
      "exec:" + kPython + testing::RepoPath("examples/exec_planner/nearest_blob_planner.py").string();
  options.planners = {planner};
  options.trials = 3;
  options.jobs = 1;
  const CampaignSummary summary = RunCampaign(options);
  ASSERT_EQ(summary.records.size(), 3u);
  int handles = 0;
  for (const auto& r : summary.records) {
    EXPECT_NE(r.at("outcome"), "planner_error") << r.dump();
    EXPECT_NE(r.at("outcome"), "error") << r.dump();
    handles += r.at("handles_planned").get<int>() > 0;
  }
  // The example finds the box in every frame (a handle planned); whether it lifts is its own
  // method's quality, measured in the README.
  EXPECT_EQ(handles, 3);
}

}  // namespace
}  // namespace pb
