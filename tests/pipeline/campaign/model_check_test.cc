// Models that follow the objects: every target of the shipped default suite has a model trained
// on that very object; a model of the same name trained on another object is not used and the
// check names every such object at once; a folder beside the scenario and --models folders are
// searched before the shipped models.
#include <gtest/gtest.h>

#include <fstream>

#include "pipeline/campaign/model_check.h"
#include "pipeline/campaign/suite.h"
#include "pipeline/core/check.h"
#include "pipeline/perception/planner_registry.h"
#include "tests/test_data.h"

namespace pb {
namespace {

TEST(ModelCheck, EveryTargetOfTheDefaultSuiteHasAModelOfItsOwn) {
  const Suite suite = LoadSuite(testing::RepoPath("scenarios/default_suite.yaml"));
  std::vector<Scenario> scenarios;
  for (const auto& e : suite.scenarios) scenarios.push_back(LoadScenario(e.file));
  const auto missing = FindMissingModels(scenarios, {}, {});
  EXPECT_TRUE(missing.empty()) << DescribeMissingModels(missing, "gmm_handles");
}

TEST(ModelCheck, TheShippedModelsRecordTheObjectsTheyWereTrainedOn) {
  const auto files = GmmModelFiles({ShippedModelsDir()});
  for (const char* scenario : {"scenarios/household.yaml", "scenarios/clutter.yaml"}) {
    const Scenario sc = LoadScenario(testing::RepoPath(scenario));
    for (const auto& o : sc.objects) {
      const GmmModelChoice c = ChooseGmmModel(files, o.name, o.appearance);
      EXPECT_NE(c.model, nullptr) << scenario << ": " << o.name << " " << o.appearance;
    }
  }
}

TEST(ModelCheck, ASameNamedObjectOfAnotherLookIsNotServedAndAllAreNamed) {
  const auto dir = testing::ScratchDir("model_check_mismatch");
  // A blue "red_box" and a new "widget": the shipped red_box model is another object's.
  std::ofstream(dir / "s.yaml") << "name: s\nplacement: {mode: drop}\nobjects:\n"
                                   "  - {name: red_box, shape: box, size: [0.05, 0.09, 0.13], color: [0.1, 0.2, 0.9]}\n"
                                   "  - {name: widget, shape: sphere, radius: 0.03}\n";
  const Scenario sc = LoadScenario(dir / "s.yaml");
  const auto missing = FindMissingModels({sc}, {}, {});
  ASSERT_EQ(missing.size(), 2u);
  const std::string text = DescribeMissingModels(missing, "gmm_handles");
  EXPECT_NE(text.find("red_box (box): the model of that name in"), std::string::npos) << text;
  EXPECT_NE(text.find("trained on another object"), std::string::npos) << text;
  EXPECT_NE(text.find("widget (sphere): no model of that name"), std::string::npos) << text;
  EXPECT_NE(text.find("pickbench train-gmm " + (dir / "s.yaml").string()), std::string::npos) << text;
  // The planner's merged set does not hand the blue box the red one's model either.
  const auto set = LoadGmmModels(ModelDirsFor(sc, {}, {}), {{"red_box", sc.objects[0].appearance}});
  EXPECT_FALSE(set->Contains("red_box"));
}

TEST(ModelCheck, ModelFoldersComeInTheirOrder) {
  const auto dir = testing::ScratchDir("model_check_order");
  std::ofstream(dir / "s.yaml") << "objects: [{name: x, shape: sphere, radius: 0.03, pose: {xyz: [0, 0, 0.03]}}]\n";
  const Scenario sc = LoadScenario(dir / "s.yaml");
  const auto dirs = ModelDirsFor(sc, {dir / "trained"}, {dir / "user"});
  ASSERT_EQ(dirs.size(), 4u);
  EXPECT_EQ(dirs[0], dir / "trained");
  EXPECT_EQ(dirs[1], dir / "user");
  EXPECT_EQ(dirs[2], (dir / "models").lexically_normal());
  EXPECT_EQ(dirs[3], ShippedModelsDir());
}

}  // namespace
}  // namespace pb
