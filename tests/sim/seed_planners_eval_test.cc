// The seed planners on rendered frames: train-antipodal's training on a tiny suite, and
// eval-perception with quadric_handles, antipodal_segments and antipodal_segments+refine on it.
#include <gtest/gtest.h>

#include "pipeline/core/check.h"
#include "pipeline/perception/seed_planners.h"
#include "sim/antipodal_training.h"
#include "sim/perception_eval.h"
#include "pipeline/perception/planner_registry.h"
#include "tests/test_data.h"

namespace pb {
namespace {

TEST(SeedPlannersEval, TrainAntipodalThenEvaluateEveryPlanner) {
  const auto suite_file = testing::RepoPath("tests/data/perception_tiny.yaml");
  AntipodalTrainOptions train;
  train.frames_per_object = 4;
  train.validation_every = 0;
  nlohmann::json report;
  const auto svm = std::make_shared<const SegmentClassifier>(TrainAntipodalClassifier({suite_file}, train, &report));
  ASSERT_TRUE(svm->trained());
  EXPECT_GT(report["graspable"].get<int>(), 0) << report.dump();
  EXPECT_GT(report["ungraspable"].get<int>(), 0) << report.dump();
  // The model fits its own training segments far better than chance.
  EXPECT_GT(report["training"]["accuracy"].get<double>(), 0.8) << report.dump();

  const PerceptionSuite suite = LoadPerceptionSuite(suite_file);
  EvalOptions eval;
  eval.out_dir = testing::ScratchDir("seed_planners_eval");
  eval.images = 2;
  for (const std::string name : {"quadric_handles", "antipodal_segments", "antipodal_segments+refine"})
    eval.planners.push_back({name, [name, svm](const EvalFrame& f) {
                               SeedPlannerContext ctx;
                               ctx.detector = "truth_box";
                               ctx.detector_options.instance_ids = f.instance_ids;
                               ctx.svm = svm;
                               return MakeSeedPlanner(name, ctx);
                             }});
  const auto summaries = EvaluatePerception(suite, eval);
  ASSERT_EQ(summaries.size(), 3u);
  EXPECT_EQ(summaries[0]["variant"], "quadric_handles");
  EXPECT_EQ(summaries[1]["variant"], "antipodal_segments");
  EXPECT_EQ(summaries[2]["variant"], "antipodal_segments+refine");
  for (const auto& s : summaries) {
    EXPECT_GE(s["samples"].get<int>(), 6);
    EXPECT_EQ(s["latency"].back()["stage"], "total");
    EXPECT_TRUE(s.contains("centroid_offset_mm"));
  }
  // The refine variant times its own stage after the inner planner's.
  bool refine_stage = false;
  for (const auto& l : summaries[2]["latency"]) refine_stage |= l["stage"] == "refine";
  EXPECT_TRUE(refine_stage);
}

TEST(SeedPlannersEval, NamesAndMissingModels) {
  EXPECT_TRUE(IsSeedPlanner("quadric_handles"));
  EXPECT_TRUE(IsSeedPlanner("gmm_handles+refine"));
  EXPECT_TRUE(IsSeedPlanner("antipodal_segments+refine+refine"));
  EXPECT_FALSE(IsSeedPlanner("+refine"));
  EXPECT_FALSE(IsSeedPlanner("oracle+refine"));
  // The registry takes every perception planner with +refine, never the oracle.
  EXPECT_NO_THROW(CheckPlannerName("antipodal_segments+refine", false));
  EXPECT_NO_THROW(CheckPlannerName("gmm_handles+refine+refine", false));
  EXPECT_THROW(CheckPlannerName("oracle+refine", true), InputError);
  EXPECT_THROW(CheckPlannerName("psychic+refine", true), InputError);
  SeedPlannerContext ctx;
  ctx.detector_options.instance_ids = {{"soap", 1}};
  try {
    MakeSeedPlanner("psychic", ctx);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("quadric_handles"), std::string::npos) << e.what();
  }
  EXPECT_THROW(MakeSeedPlanner("antipodal_segments", ctx), InputError);  // no SVM
  EXPECT_THROW(MakeSeedPlanner("gmm_handles", ctx), InputError);         // no GMMs
  EXPECT_EQ(MakeSeedPlanner("quadric_handles+refine", ctx)->name(), "quadric_handles+refine");
  EXPECT_THROW(TrainAntipodalClassifier({}, AntipodalTrainOptions{}, nullptr), InputError);
}

}  // namespace
}  // namespace pb
