// Object libraries: scenarios that draw from the shipped household library get seeded,
// distinct, in-range objects; the same seed gives the same objects, another seed others; bad
// draws and bad library entries are errors naming the file, line and key; a variant keeps its
// campaign seeds with seed_name; a model's appearance tells two objects of one name apart.
#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "pipeline/campaign/object_library.h"
#include "pipeline/campaign/suite.h"
#include "pipeline/core/check.h"
#include "tests/test_data.h"

namespace pb {
namespace {

Scenario Parse(const std::string& yaml, const std::filesystem::path& dir) {
  return ParseScenario(yaml, dir / "s.yaml");
}

std::string ErrorOf(const std::string& yaml, const std::filesystem::path& dir) {
  try {
    Parse(yaml, dir);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ObjectLibrary, TheShippedHouseholdLibraryHasThePapersNineAndThirtyThreeMore) {
  const auto lib = LoadObjectLibrary(ShippedLibrariesDir() / "household.yaml");
  ASSERT_EQ(lib->objects.size(), 42u);
  for (const char* n : {"toothpaste", "soap", "tissues", "bulb", "creamer", "coffee", "glue", "black_ball",
                        "red_green_ball", "mug", "tape_roll"})
    EXPECT_NE(lib->Find(n), nullptr) << n;
  // The paper's nine are those of scenarios/household.yaml: same appearance, so the shipped
  // household models serve them.
  const Scenario household = LoadScenario(testing::RepoPath("scenarios/household.yaml"));
  for (const auto& o : household.objects) {
    const LibraryEntry* e = lib->Find(o.name);
    ASSERT_NE(e, nullptr) << o.name;
    EXPECT_EQ(e->object.appearance, o.appearance) << o.name;
  }
}

TEST(ObjectLibrary, DrawsAreSeededDistinctAndInRange) {
  const auto dir = testing::ScratchDir("object_library_draws");
  const Scenario s = Parse("placement: {mode: drop}\nobjects: {from: household, count: [6, 10], pick: random}\n", dir);
  ASSERT_TRUE(s.object_list.HasDraws());
  const auto lib = LoadObjectLibrary(ShippedLibrariesDir() / "household.yaml");
  std::set<std::string> sets;
  for (std::uint64_t seed = 0; seed < 12; ++seed) {
    const std::vector<ObjectConfig> a = ResolveObjects(s, seed), b = ResolveObjects(s, seed);
    ASSERT_GE(a.size(), 6u);
    ASSERT_LE(a.size(), 10u);
    ASSERT_EQ(a.size(), b.size());
    std::set<std::string> names;
    std::string key;
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(ConfigToJson(a[i]), ConfigToJson(b[i])) << "seed " << seed;
      EXPECT_TRUE(names.insert(a[i].name).second) << "drawn twice: " << a[i].name;
      const LibraryEntry* e = lib->Find(a[i].name);
      ASSERT_NE(e, nullptr);
      EXPECT_EQ(a[i].appearance, e->object.appearance);  // a draw serves the entry's model
      if (e->object.shape == Shape::kBox) {
        for (int k = 0; k < 3; ++k) {
          EXPECT_GE(a[i].size[k], e->object.size[k] * e->size_scale.lo * (1 - e->size_jitter) - 1e-12);
          EXPECT_LE(a[i].size[k], e->object.size[k] * e->size_scale.hi * (1 + e->size_jitter) + 1e-12);
        }
      }
      if (e->mass_range) {
        EXPECT_GE(a[i].mass, e->mass_range->lo);
        EXPECT_LE(a[i].mass, e->mass_range->hi);
      }
      EXPECT_GE(a[i].color.minCoeff(), 0.0);
      EXPECT_LE(a[i].color.maxCoeff(), 1.0);
      key += a[i].name + ",";
    }
    sets.insert(key);
  }
  EXPECT_GE(sets.size(), 10u) << "12 seeds should give (nearly) 12 different bins";
  // The scenario's own objects are those of its own seed.
  EXPECT_EQ(ConfigToJson(s.objects.front()), ConfigToJson(ResolveObjects(s, s.seed).front()));
}

TEST(ObjectLibrary, ExplicitObjectsAndDrawsMix) {
  const auto dir = testing::ScratchDir("object_library_mix");
  const Scenario s = Parse(R"(placement: {mode: drop}
objects:
  - {name: soda_can, shape: cylinder, radius: 0.03, height: 0.1}
  - {from: household, count: 3, names: [soda_can, mug, orange, tea_box]}
target: soda_can
)", dir);
  for (std::uint64_t seed = 0; seed < 6; ++seed) {
    const auto objects = ResolveObjects(s, seed);
    ASSERT_EQ(objects.size(), 4u);
    EXPECT_EQ(objects[0].name, "soda_can");
    EXPECT_DOUBLE_EQ(objects[0].radius, 0.03);  // the explicit one; the library's is not drawn again
    std::set<std::string> rest;
    for (std::size_t i = 1; i < objects.size(); ++i) rest.insert(objects[i].name);
    EXPECT_EQ(rest, (std::set<std::string>{"mug", "orange", "tea_box"}));
  }
  EXPECT_EQ(CandidateObjects(s).size(), 4u);
}

TEST(ObjectLibrary, BadDrawsNameTheFileLineAndKey) {
  const auto dir = testing::ScratchDir("object_library_bad");
  EXPECT_NE(ErrorOf("placement: {mode: drop}\nobjects: {from: household, count: 50}\n", dir).find("s.yaml:2: objects.count"),
            std::string::npos)
      << ErrorOf("placement: {mode: drop}\nobjects: {from: household, count: 50}\n", dir);
  EXPECT_NE(ErrorOf("placement: {mode: drop}\nobjects: {from: household, names: [nope]}\n", dir).find("no entry 'nope'"),
            std::string::npos);
  EXPECT_NE(ErrorOf("objects: {from: household}\n", dir).find("placement.mode drop or packed"), std::string::npos);
  EXPECT_NE(ErrorOf("placement: {mode: drop}\nobjects: {from: no_such_library}\n", dir).find("cannot use the library"),
            std::string::npos);
  EXPECT_NE(ErrorOf("placement: {mode: drop}\nobjects: {from: household, count: 2, colour: 1}\n", dir).find("unknown key"),
            std::string::npos);
  // A bad entry in a library names the library file, its line and the key.
  std::ofstream(dir / "lib.yaml") << "objects:\n  - {name: a, shape: box, size: [0.05, 0.05, 0.05]}\n"
                                     "  - {name: b, shape: sphere, radius: 0.03, size_jitter: 0.9}\n";
  const std::string e = ErrorOf("placement: {mode: drop}\nobjects: {from: lib.yaml}\n", dir);
  EXPECT_NE(e.find("lib.yaml:3: objects[1].size_jitter"), std::string::npos) << e;
  std::ofstream(dir / "dup.yaml") << "objects:\n  - {name: a, shape: box, size: [0.05, 0.05, 0.05]}\n"
                                     "  - {name: a, shape: sphere, radius: 0.03}\n";
  EXPECT_NE(ErrorOf("placement: {mode: drop}\nobjects: {from: dup.yaml}\n", dir).find("duplicate object name 'a'"),
            std::string::npos);
}

TEST(ObjectLibrary, SeedNameSetsTheCampaignSeedsApartFromTheName) {
  const auto dir = testing::ScratchDir("object_library_seed_name");
  const Scenario a = Parse("name: bin_a\nobjects: [{name: x, shape: sphere, radius: 0.03, pose: {xyz: [0, 0, 0.03]}}]\n", dir);
  const Scenario b = Parse("name: bin_b\nseed_name: bin_a\nobjects: [{name: x, shape: sphere, radius: 0.03, pose: {xyz: [0, 0, 0.03]}}]\n", dir);
  const Scenario c = Parse("name: bin_a\nseed_name: fresh\nobjects: [{name: x, shape: sphere, radius: 0.03, pose: {xyz: [0, 0, 0.03]}}]\n", dir);
  EXPECT_EQ(TrialSeed(1, a.SeedName(), 3), TrialSeed(1, b.SeedName(), 3));
  EXPECT_NE(TrialSeed(1, a.SeedName(), 3), TrialSeed(1, c.SeedName(), 3));
}

TEST(ObjectLibrary, AppearanceTellsObjectsOfOneNameApart) {
  const auto dir = testing::ScratchDir("object_library_appearance");
  const Scenario red = Parse("objects: [{name: red_box, shape: box, size: [0.05, 0.09, 0.13], color: [0.8, 0.15, 0.12], "
                             "pose: {xyz: [0, 0, 0.07]}}]\n", dir);
  const Scenario blue = Parse("objects: [{name: red_box, shape: box, size: [0.05, 0.09, 0.13], color: [0.1, 0.2, 0.9], "
                              "pose: {xyz: [0, 0, 0.07]}}]\n", dir);
  const Scenario heavy = Parse("objects: [{name: red_box, shape: box, size: [0.05, 0.09, 0.13], color: [0.8, 0.15, 0.12], "
                               "mass: 1.0, material: metal, pose: {xyz: [0, 0, 0.07]}}]\n", dir);
  EXPECT_NE(red.objects[0].appearance, blue.objects[0].appearance);
  EXPECT_EQ(red.objects[0].appearance, heavy.objects[0].appearance);  // mass and friction do not change the look
}

}  // namespace
}  // namespace pb
