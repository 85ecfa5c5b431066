// An example of a user's own grasp test on the campaign API: run a few seeded trials of a
// scenario in parallel and assert a success rate, as a CI gate would. Copy it, point it at
// your scenarios, and pass your planner through CampaignOptions::user_planner.
#include <gtest/gtest.h>

#include "pipeline/campaign/campaign.h"
#include "sim/sim_backend.h"
#include "tests/test_data.h"

namespace pb {
namespace {

TEST(CampaignApiExample, SingleUprightBoxesSucceedAtLeast75PercentWithTheOracle) {
  CampaignOptions options;
  options.backend = MakeSimBackend();
  options.inputs = {testing::RepoPath("scenarios/single_box.yaml")};
  options.planners = {"oracle"};  // or: options.user_planner = [](const PlannerContext& ctx) { ... };
  options.trials = 4;             // few trials for CI; ~75 per condition before rates mean much
  options.jobs = 2;
  options.out = testing::ScratchDir("campaign_api_example");  // optional: trials.jsonl, report.html
  const CampaignSummary summary = RunCampaign(options);

  const SuccessCell& boxes = summary.Cell("oracle", "single_box", "box");
  EXPECT_EQ(boxes.trials, 4);
  EXPECT_GE(boxes.rate, 0.75) << boxes.successes << " of " << boxes.trials << " succeeded, 95 % interval ["
                              << boxes.ci_low << ", " << boxes.ci_high << "]";
}

}  // namespace
}  // namespace pb
