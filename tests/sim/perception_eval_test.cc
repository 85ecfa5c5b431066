#include "sim/perception_eval.h"

#include <gtest/gtest.h>

#include <fstream>

#include "pipeline/check.h"
#include "tests/test_data.h"

namespace pb {
namespace {
using testing::RepoPath;
using testing::ScratchDir;

ObjectTruth Box(const std::string& name, const Eigen::Vector3d& size, const Eigen::Vector3d& at) {
  ObjectTruth t;
  t.name = name;
  t.shape = ShapeType::kBox;
  t.size = size;
  t.X_BO = Eigen::Isometry3d::Identity();
  t.X_BO.translation() = at;
  return t;
}

GraspHandle Handle(const Eigen::Vector3d& p, const Eigen::Vector3d& approach,
                   const Eigen::Vector3d& closing) {
  GraspHandle h;
  h.X_BT = ToolFrame(p, approach, closing);
  return h;
}

TEST(PerceptionEval, ValidHandleOnABoxPasses) {
  const std::vector<ObjectTruth> truth = {Box("t", {0.06, 0.05, 0.10}, {1, 0, 0})};
  const auto r = CheckHandleAgainstTruth(Handle({1, 0, 0}, {1, 0, 0}, {0, 1, 0}), "t", truth,
                                         GripperSpec{});
  EXPECT_FALSE(r.has_value()) << *r;
}

TEST(PerceptionEval, HandleAcrossTheLongSideIsTooWide) {
  const std::vector<ObjectTruth> truth = {Box("t", {0.06, 0.16, 0.04}, {1, 0, 0})};
  const auto r = CheckHandleAgainstTruth(Handle({1, 0, 0}, {0, 0, -1}, {0, 1, 0}), "t", truth,
                                         GripperSpec{});
  ASSERT_TRUE(r.has_value());
  EXPECT_NE(r->find("spans 0.160"), std::string::npos) << *r;
}

TEST(PerceptionEval, HandleAwayFromTheTargetIsOutside) {
  const std::vector<ObjectTruth> truth = {Box("t", {0.06, 0.05, 0.10}, {1, 0, 0})};
  const auto r = CheckHandleAgainstTruth(Handle({0.9, 0, 0}, {1, 0, 0}, {0, 1, 0}), "t", truth,
                                         GripperSpec{});
  ASSERT_TRUE(r.has_value());
  EXPECT_NE(r->find("outside the target"), std::string::npos) << *r;
}

TEST(PerceptionEval, FingerIntoANeighbourIsInvalid) {
  // The neighbour sits 1 cm beside the target's side: the open finger (2.5 cm of play
  // beyond the 5 cm span) lands in it.
  const std::vector<ObjectTruth> truth = {Box("t", {0.06, 0.05, 0.10}, {1, 0, 0}),
                                          Box("n", {0.06, 0.05, 0.10}, {1, 0.06, 0})};
  const auto r = CheckHandleAgainstTruth(Handle({1, 0, 0}, {1, 0, 0}, {0, 1, 0}), "t", truth,
                                         GripperSpec{});
  ASSERT_TRUE(r.has_value());
  EXPECT_NE(r->find("reaches into n"), std::string::npos) << *r;
  // Closing the other way round (over the top and bottom) is clear of it.
  const auto ok = CheckHandleAgainstTruth(Handle({1, 0, 0}, {1, 0, 0}, {0, 0, 1}), "t",
                                          {Box("t", {0.06, 0.05, 0.08}, {1, 0, 0}), truth[1]},
                                          GripperSpec{});
  EXPECT_FALSE(ok.has_value()) << *ok;
}

TEST(PerceptionEval, PercentileInterpolates) {
  EXPECT_DOUBLE_EQ(Percentile({4, 1, 3, 2}, 50), 2.5);
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4, 5}, 95), 4.8);
  EXPECT_TRUE(std::isnan(Percentile({}, 50)));
}

TEST(PerceptionEval, SuiteLoadsAndRejectsUnknownKeys) {
  const auto s = LoadPerceptionSuite(RepoPath("scenarios/perception_suite.yaml"));
  EXPECT_EQ(s.single_poses, 6);
  EXPECT_TRUE(std::filesystem::exists(s.library));
  const auto bad = ScratchDir("perception_suite_bad") / "bad.yaml";
  std::ofstream(bad) << "library: x.yaml\ngmm_model: m.json\nposes: 3\n";
  try {
    LoadPerceptionSuite(bad);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml:3: poses: unknown key"), std::string::npos)
        << e.what();
  }
}

TEST(PerceptionEval, FramesAreDeterministicAndCarryTheTruth) {
  const auto suite = LoadPerceptionSuite(RepoPath("tests/data/perception_tiny.yaml"));
  std::vector<EvalFrame> a, b;
  ForEachSuiteFrame(suite, FramePurpose::kEvaluate, 0, [&](const EvalFrame& f) { a.push_back(f); });
  ForEachSuiteFrame(suite, FramePurpose::kEvaluate, 0, [&](const EvalFrame& f) { b.push_back(f); });
  ASSERT_EQ(a.size(), 6u);  // 2 objects x 2 poses + 2 cluttered frames
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].seed, b[i].seed);
    EXPECT_EQ(cv::norm(a[i].frame.rgb, b[i].frame.rgb, cv::NORM_INF), 0.0);
  }
  EXPECT_EQ(a[0].kind, "single");
  EXPECT_EQ(a[0].pose, "upright");
  EXPECT_EQ(a[1].pose, "lying");
  EXPECT_EQ(a[4].kind, "clutter");
  for (const auto& f : a) {
    ASSERT_FALSE(f.targets.empty()) << f.kind << " " << f.index;
    for (const auto& t : f.targets) {
      const int n = cv::countNonZero(f.frame.instance_mask == t.instance_id);
      EXPECT_EQ(n, t.visible_pixels);
    }
  }
  // Training frames come from another seed stream.
  std::vector<std::uint64_t> train;
  ForEachSuiteFrame(suite, FramePurpose::kTrain, 4, [&](const EvalFrame& f) { train.push_back(f.seed); });
  EXPECT_GE(train.size(), 4u);
  for (auto s : train)
    for (const auto& f : a) EXPECT_NE(s, f.seed);
}

}  // namespace
}  // namespace pb
