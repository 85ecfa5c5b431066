#include "sim/perception_eval.h"

#include <gtest/gtest.h>

#include <fstream>

#include "pipeline/core/check.h"
#include "tests/test_data.h"

namespace pb {
namespace {
using testing::RepoPath;
using testing::ScratchDir;

ObjectTruth Box(const std::string& name, const Eigen::Vector3d& size, const Eigen::Vector3d& at) {
  ObjectTruth t;
  t.name = name;
  t.shape = Shape::kBox;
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

namespace pb {
namespace {

TEST(PerceptionEval, TrainThenEvaluateWritesTablesAndImages) {
  auto suite = LoadPerceptionSuite(testing::RepoPath("tests/data/perception_tiny.yaml"));
  const auto dir = testing::ScratchDir("perception_train_eval");
  suite.gmm_model = dir / "gmm.json";
  suite.histogram_model = dir / "histogram.json";
  TrainOptions train;
  train.frames_per_object = 4;
  const auto report = TrainPerceptionModels(suite, train);
  ASSERT_TRUE(std::filesystem::exists(suite.gmm_model));
  ASSERT_TRUE(std::filesystem::exists(suite.histogram_model));
  EXPECT_EQ(report["objects"].size(), 2u) << report.dump();
  EXPECT_GE(report["objects"]["soap"]["frames"].get<int>(), 4);

  EvalOptions eval;
  eval.out_dir = dir / "eval";
  eval.images = 2;
  const auto summaries = EvaluatePerception(suite, eval);
  ASSERT_EQ(summaries.size(), 2u);
  EXPECT_EQ(summaries[0]["variant"], "gmm_handles");
  EXPECT_EQ(summaries[1]["variant"], "gmm_handles_nogmm");
  // Every target of every frame is a sample, in both variants.
  EXPECT_EQ(summaries[0]["samples"], summaries[1]["samples"]);
  EXPECT_GE(summaries[0]["samples"].get<int>(), 6);
  EXPECT_TRUE(std::filesystem::exists(eval.out_dir / "perception.json"));
  EXPECT_TRUE(std::filesystem::exists(eval.out_dir / "perception.md"));
  int images = 0;
  for (const auto& e : std::filesystem::directory_iterator(eval.out_dir / "images")) images += e.is_regular_file();
  EXPECT_GE(images, 2);
  // Stage latencies are reported.
  const auto& lat = summaries[0]["latency"];
  ASSERT_GE(lat.size(), 5u);
  EXPECT_EQ(lat[0]["stage"], "detector");
  EXPECT_EQ(lat.back()["stage"], "total");
}

TEST(PerceptionEval, EvaluationWithoutAModelNamesTheCommandToRun) {
  auto suite = LoadPerceptionSuite(testing::RepoPath("tests/data/perception_tiny.yaml"));
  suite.gmm_model = testing::ScratchDir("perception_no_model") / "absent.json";
  EvalOptions eval;
  eval.out_dir = testing::ScratchDir("perception_no_model") / "out";
  try {
    EvaluatePerception(suite, eval);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("run pickbench train-gmm"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pb
