// What a recorded trial shows: the close is the gripper's command below the smallest object,
// not the pre-shaping to a handle's opening before the approach (so the poses "when the fingers
// closed" that the push check compares are those after the approach, and the strip's tiles are
// where their labels say), and a recorded oracle pick of the upright box has its strip
// (approach, close, lift, hold), the frame after the lift and the motion of the 3D view, with the
// box rising in it by the lift.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "pipeline/campaign/trial.h"
#include "sim/scene.h"
#include "sim/sim_backend.h"
#include "sim/sim_robot.h"
#include "sim/sim_state.h"
#include "tests/test_data.h"

namespace pb {
namespace {

TEST(TrialRecording, PreShapingIsNoCloseAndTheCloseIsNamed) {
  const Scenario s = LoadScenario(testing::RepoPath("scenarios/upright_box.yaml"));
  auto scene = SimScene::Build(s);
  SimState state(scene);
  PlaceAndSettle(state, 1);
  SimWorld world(state, 0);
  std::vector<std::string> events;
  world.observer = [&](const char* e) {
    if (e) events.push_back(e);
  };
  SimGripper gripper(world);
  ASSERT_TRUE(gripper.Move(0.11, 20, 5).ok());
  ASSERT_TRUE(gripper.Move(0.08, 20, 5).ok());  // pre-shape for a 55 mm object
  EXPECT_FALSE(world.at_close.has_value()) << "pre-shaping taken for the close";
  ASSERT_TRUE(gripper.Move(0.0, 20, 5).ok());
  EXPECT_TRUE(world.at_close.has_value());
  EXPECT_EQ(events, (std::vector<std::string>{"gripper", "gripper", "close"}));
}

TEST(TrialRecording, ARecordedPickHasItsStripAfterFrameAndMotion) {
  const Scenario s = LoadScenario(testing::RepoPath("scenarios/upright_box.yaml"));
  TrialConfig cfg = TrialConfigFor(s);
  cfg.record = true;
  cfg.pick.hold_time = 0.3;
  auto instance = MakeSimBackend()->Open(s);
  const TrialResult r = RunTrial(*instance, s, 1, cfg);
  ASSERT_EQ(r.outcome, "success") << r.stage << " " << r.message;
  std::vector<std::string> labels;
  for (const auto& [label, img] : r.strip) {
    labels.push_back(label);
    EXPECT_EQ(img.cols, 320);
    EXPECT_EQ(img.rows, 240);
  }
  EXPECT_EQ(labels, (std::vector<std::string>{"approach", "close", "lift", "hold"}));
  ASSERT_EQ(r.strip.size(), 4u);
  // The approach ends with the fingers around the box and the close only moves the fingers:
  // their tiles are near alike; the lift moves arm and box: its tile differs more.
  auto diff = [](const cv::Mat& a, const cv::Mat& b) {
    cv::Mat d;
    cv::absdiff(a, b, d);
    const cv::Scalar m = cv::mean(d);
    return m[0] + m[1] + m[2];
  };
  EXPECT_LT(diff(r.strip[0].second, r.strip[1].second), diff(r.strip[1].second, r.strip[2].second));
  EXPECT_FALSE(r.after_lift.empty());
  // The 3D view: the box (body of the target) rises by about the lift over the frames.
  ASSERT_TRUE(r.view.contains("frames"));
  const auto& frames = r.view["frames"];
  ASSERT_GT(frames.size(), 20u);
  const auto& moving = r.view["geometry"]["moving"];
  const int body = r.view["info"]["target_body"].get<int>();
  int k = -1;
  for (std::size_t i = 0; i < moving.size(); ++i)
    if (moving[i].get<int>() == body) k = static_cast<int>(i);
  ASSERT_GE(k, 0);
  const double z0 = frames.front()["p"][7 * k + 2].get<double>(), z1 = frames.back()["p"][7 * k + 2].get<double>();
  EXPECT_NEAR(z1 - z0, r.final_rise, 0.005);
  EXPECT_GE(z1 - z0, cfg.pick.min_lift);
  EXPECT_GE(r.max_rise, r.lift_height);
  EXPECT_GT(r.lift_height, 0.0);
}

}  // namespace
}  // namespace pb
