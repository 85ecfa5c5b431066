// Perturbed draws: parsed through the config reader's limits, a function of (seed, draw) only,
// within their half-widths, and summarised as robust success beside the nominal one.
#include <gtest/gtest.h>

#include "pipeline/campaign/object_library.h"
#include "pipeline/campaign/perturbation.h"
#include "pipeline/campaign/records.h"
#include "pipeline/core/check.h"
#include "pipeline/results/results.h"
#include "tests/test_data.h"

namespace pb {
namespace {

TEST(Perturbation, ParsesWithLimitsAndNamesTheKey) {
  const PerturbationConfig c = ParsePerturbation("friction=0.2,mass=0.1,mount=0.01,noise=0.3", 5);
  EXPECT_DOUBLE_EQ(c.friction, 0.2);
  EXPECT_DOUBLE_EQ(c.mass, 0.1);
  EXPECT_DOUBLE_EQ(c.mount, 0.01);
  EXPECT_DOUBLE_EQ(c.noise, 0.3);
  EXPECT_EQ(c.draws, 5);
  auto error = [](const std::string& text, int draws = 8) {
    try {
      ParsePerturbation(text, draws);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(error("friction=2"), "--perturb: friction: must be in [0, 0.9], got 2");
  EXPECT_EQ(error("frcition=0.2"), "--perturb: frcition: unknown key (allowed: draws, friction, mass, mount, mount_angle, noise, size)");
  EXPECT_EQ(error("friction"), "--perturb: 'friction': expected NAME=VALUE (friction, mass, size, mount, mount_angle, noise)");
  EXPECT_EQ(error("mass=nan"), "--perturb: mass: must be finite, got 'nan'");
  EXPECT_EQ(error("mass=0.1", 0), "--perturb: draws: must be in [1, 1000], got 0");
  EXPECT_NE(error("friction=0").find("nothing to perturb"), std::string::npos);
}

TEST(Perturbation, DrawsAreSeededAndWithinTheirHalfWidths) {
  const Scenario s = LoadScenario(testing::RepoPath("scenarios/clutter.yaml"));
  const PerturbationConfig c = ParsePerturbation("friction=0.2,mass=0.3,size=0.05,mount=0.01,mount_angle=0.02,noise=0.3", 4);
  const Scenario a = PerturbScenario(s, c, 11, 1), b = PerturbScenario(s, c, 11, 1), d = PerturbScenario(s, c, 11, 2);
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    EXPECT_EQ(a.objects[i].mass, b.objects[i].mass);  // bitwise: a function of (seed, draw)
    EXPECT_NE(a.objects[i].mass, d.objects[i].mass);
    EXPECT_LE(std::abs(a.objects[i].mass / s.objects[i].mass - 1), 0.3 + 1e-12);
    EXPECT_LE(std::abs(a.objects[i].friction_scale - 1), 0.2 + 1e-12);
    EXPECT_LE(std::abs(a.objects[i].size.x() / s.objects[i].size.x() - 1), 0.05 + 1e-12);
  }
  EXPECT_LE((a.cell.camera.mount.xyz - s.cell.camera.mount.xyz).cwiseAbs().maxCoeff(), 0.01 + 1e-12);
  EXPECT_LE((a.cell.camera.mount.rpy - s.cell.camera.mount.rpy).cwiseAbs().maxCoeff(), 0.02 + 1e-12);
  EXPECT_LE(std::abs(a.cell.camera.noise_scale - 1), 0.3 + 1e-12);
  // Turning friction off does not change the mass draws.
  const PerturbationConfig no_friction = ParsePerturbation("mass=0.3,size=0.05,mount=0.01,mount_angle=0.02,noise=0.3", 4);
  EXPECT_EQ(PerturbScenario(s, no_friction, 11, 1).objects[2].mass, a.objects[2].mass);
  EXPECT_EQ(PerturbScenario(s, no_friction, 11, 1).objects[2].friction_scale, 1.0);
}

// Objects drawn from a library are perturbed too: the trial (RunTrial) resolves the scene's
// objects with ScenarioForSeed, which must not draw the perturbed objects again.
TEST(Perturbation, ReachesObjectsDrawnFromALibrary) {
  const Scenario s = LoadScenario(testing::RepoPath("scenarios/duck_and_household.yaml"));
  ASSERT_TRUE(s.object_list.HasDraws());
  const PerturbationConfig c = ParsePerturbation("mass=0.3,size=0.05", 2);
  for (const std::uint64_t seed : {11u, 12u}) {
    const std::vector<ObjectConfig> nominal = ScenarioForSeed(s, seed).objects;
    const Scenario p = PerturbScenario(s, c, seed, 1);
    EXPECT_FALSE(p.object_list.HasDraws());
    const std::vector<ObjectConfig> trial = ScenarioForSeed(p, seed).objects;  // as RunTrial sees them
    ASSERT_EQ(trial.size(), nominal.size());
    ASSERT_GE(nominal.size(), 5u);  // the duck and 4-6 household objects
    int changed = 0;
    for (std::size_t i = 0; i < nominal.size(); ++i) {
      EXPECT_EQ(trial[i].name, nominal[i].name);
      EXPECT_LE(std::abs(trial[i].mass / nominal[i].mass - 1), 0.3 + 1e-12);
      changed += trial[i].mass != nominal[i].mass;
      EXPECT_NE(ObjectAppearance(trial[i]), ObjectAppearance(nominal[i])) << trial[i].name;  // the size too
    }
    EXPECT_EQ(changed, static_cast<int>(nominal.size()));
    // Deterministic: the same (seed, draw) gives the same perturbed draws, bit for bit.
    const std::vector<ObjectConfig> again = ScenarioForSeed(PerturbScenario(s, c, seed, 1), seed).objects;
    for (std::size_t i = 0; i < trial.size(); ++i) {
      EXPECT_EQ(again[i].mass, trial[i].mass);
      EXPECT_EQ(again[i].size, trial[i].size);
      EXPECT_EQ(again[i].radius, trial[i].radius);
    }
  }
}

TEST(Perturbation, TheSummaryShowsRobustSuccessAndFragileGrasps) {
  std::vector<nlohmann::json> records;
  // Trial 0: nominal success, 1 of 4 draws; trial 1: success in every draw; trial 2: failed, 2 of 4.
  const std::vector<std::pair<std::string, std::vector<std::string>>> trials = {
      {"success", {"success", "slipped", "slipped", "missed"}},
      {"success", {"success", "success", "success", "success"}},
      {"slipped", {"success", "success", "slipped", "slipped"}}};
  for (std::size_t t = 0; t < trials.size(); ++t) {
    TrialResult r;
    r.scenario = "single_box";
    r.trial = static_cast<int>(t);
    r.seed = 100 + t;
    r.planner = "oracle";
    r.target_shape = "box";
    r.outcome = trials[t].first;
    nlohmann::json j = MakeTrialRecord(r, {});
    j["perturbation"] = PerturbationRecord(trials[t].second);
    records.push_back(j);
  }
  const Summary s = Summarize(records, {});
  ASSERT_EQ(s.robustness.size(), 2u);  // all, single_box
  const RobustnessSummary& all = s.robustness.front();
  EXPECT_EQ(all.scenario, "all");
  EXPECT_EQ(all.trials, 3);
  EXPECT_EQ(all.draws, 12);
  EXPECT_NEAR(all.nominal.rate, 2.0 / 3, 1e-12);
  EXPECT_NEAR(all.robust, (0.25 + 1.0 + 0.5) / 3, 1e-12);
  EXPECT_EQ(all.all_draws.successes, 1);
  EXPECT_EQ(all.nominal_only, 1);
  EXPECT_NE(SummaryMarkdown(s).find("Robustness under perturbation"), std::string::npos);
  EXPECT_EQ(SummaryToJson(s).at("robustness").at(0).at("nominal_only"), 1);
}

}  // namespace
}  // namespace pb
