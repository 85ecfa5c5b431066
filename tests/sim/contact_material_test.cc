// Contact materials: the friction a scenario gives an object reaches the compiled scene's pad
// contacts by the documented rule (min of the RG2 datasheet coefficient and the object's), bad
// materials name file, line and key, and MuJoCo 2.2.2 combines contact parameters the way
// sim/contact_material.h says it does.
#include "sim/contact_material.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cstring>
#include <memory>
#include <string>

#include "pipeline/core/check.h"
#include "pipeline/campaign/scenario.h"
#include "sim/scene.h"

namespace pb {
namespace {

std::string OneBox(const std::string& extra) {
  return "name: t\nobjects:\n  - name: a\n    shape: box\n    size: [0.05, 0.05, 0.05]\n" + extra +
         "    pose: {xyz: [0, 0, 0.025]}\n";
}

// The friction of the explicit pair of pad `pad` and geom `geom`; -1 if there is none.
double PairFriction(const mjModel* m, const char* pad, const char* geom) {
  const int p = mj_name2id(m, mjOBJ_GEOM, pad), g = mj_name2id(m, mjOBJ_GEOM, geom);
  for (int i = 0; i < m->npair; ++i) {
    const int a = m->pair_geom1[i], b = m->pair_geom2[i];
    if ((a == p && b == g) || (a == g && b == p)) return m->pair_friction[5 * i];
  }
  return -1;
}

TEST(ContactMaterial, DatasheetCoefficient) {
  // 2 kg * 9.81 / (2 pads * 40 N).
  EXPECT_NEAR(Rg2DatasheetFriction(), 0.24525, 1e-12);
  EXPECT_EQ(ContactMaterialNames(), "cardboard, plastic, glass, metal, rubber");
  const auto f = PadPairFriction(0.3);
  EXPECT_DOUBLE_EQ(f[0], 0.3);
  EXPECT_DOUBLE_EQ(f[1], 0.3);
  EXPECT_NEAR(f[2], 0.3 * 0.0083, 1e-12);
}

TEST(ContactMaterial, ScenarioFrictionReachesThePadContacts) {
  struct Case {
    const char* yaml;
    double geom, pad;
  };
  const double rg2 = Rg2DatasheetFriction();
  for (const Case& c : {Case{"", 0.8, rg2},  // the default friction 0.8: the datasheet caps it
                        Case{"    friction: 0.15\n", 0.15, 0.15},  // slippery: its own value
                        Case{"    material: metal\n", 0.6, rg2},
                        Case{"    material: plastic\n", 0.35, rg2}}) {
    SCOPED_TRACE(c.yaml);
    const auto scene = SimScene::Build(ParseScenario(OneBox(c.yaml), "test.yaml"));
    const mjModel* m = scene->model();
    const int g = mj_name2id(m, mjOBJ_GEOM, "obj_a");
    ASSERT_GE(g, 0);
    EXPECT_NEAR(m->geom_friction[3 * g], c.geom, 1e-9);
    EXPECT_EQ(m->npair, 2);
    for (const char* pad : kRg2PadGeoms) EXPECT_NEAR(PairFriction(m, pad, "obj_a"), c.pad, 1e-9);
  }
}

TEST(ContactMaterial, BadMaterialNamesFileLineAndKey) {
  auto error = [](const std::string& extra) {
    try {
      SimScene::Build(ParseScenario(OneBox(extra), "test.yaml"));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error("    material: wood\n"),
            "test.yaml:6: objects[0].material: unknown material 'wood' (valid: cardboard, plastic, "
            "glass, metal, rubber; or leave it out and give friction)");
  EXPECT_NE(error("    material: glass\n    friction: 0.3\n")
                .find("test.yaml:6: objects[0].material: give either material or friction"),
            std::string::npos)
      << error("    material: glass\n    friction: 0.3\n");
  EXPECT_NE(error("    material: [1, 2]\n").find("test.yaml:6: objects[0].material: expected a string"),
            std::string::npos)
      << error("    material: [1, 2]\n");
}

// What MuJoCo 2.2.2 does with two geoms' parameters, which sim/contact_material.h builds on:
// equal priority takes the larger friction whatever solmix says, higher priority imposes its
// own, and an explicit pair replaces the dynamic contact of its two geoms.
TEST(ContactMaterial, MujocoCombinationRules) {
  auto contacts = [](const std::string& geoms, const std::string& contact) {
    const std::string xml = "<mujoco><worldbody><geom name='a' type='box' size='.1 .1 .1' " +
                            geoms + "</worldbody>" + contact + "</mujoco>";
    auto vfs = std::make_unique<mjVFS>();
    mj_defaultVFS(vfs.get());
    EXPECT_EQ(mj_makeEmptyFileVFS(vfs.get(), "m.xml", static_cast<int>(xml.size())), 0);
    std::memcpy(vfs->filedata[mj_findFileVFS(vfs.get(), "m.xml")], xml.data(), xml.size());
    char err[500] = "";
    mjModel* m = mj_loadXML("m.xml", vfs.get(), err, sizeof err);
    mj_deleteVFS(vfs.get());
    EXPECT_NE(m, nullptr) << err;
    mjData* d = mj_makeData(m);
    mj_forward(m, d);
    std::vector<double> friction;
    for (int i = 0; i < d->ncon; ++i) friction.push_back(d->contact[i].friction[0]);
    mj_deleteData(d);
    mj_deleteModel(m);
    return friction;
  };
  const std::string b = "<body pos='0 0 0.199'><freejoint/><geom name='b' type='box' size='.1 .1 .1' ";
  // solmix 1 : 100 does not move friction off the maximum.
  for (double f : contacts("friction='1.3 0.01 0.0001' solmix='1'/>" + b +
                               "friction='0.3 0.002 0.0001' solmix='100'/></body>",
                           ""))
    EXPECT_DOUBLE_EQ(f, 1.3);
  // The higher priority imposes its lower friction.
  for (double f : contacts("friction='1.3 0.01 0.0001'/>" + b +
                               "friction='0.3 0.002 0.0001' priority='2'/></body>",
                           ""))
    EXPECT_DOUBLE_EQ(f, 0.3);
  // An explicit pair: its own friction, and no second (dynamic) contact set.
  const auto dynamic = contacts("priority='1' friction='1.3 0.01 0.0001'/>" + b + "/></body>", "");
  const auto paired = contacts("priority='1' friction='1.3 0.01 0.0001'/>" + b + "/></body>",
                               "<contact><pair geom1='a' geom2='b' friction='0.55 0.55 0.01 "
                               "0.0001 0.0001'/></contact>");
  ASSERT_FALSE(dynamic.empty());
  EXPECT_EQ(paired.size(), dynamic.size());
  for (double f : paired) EXPECT_DOUBLE_EQ(f, 0.55);
}

}  // namespace
}  // namespace pb
