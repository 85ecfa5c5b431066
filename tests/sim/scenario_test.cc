// Scenario files: the shipped ones load; every kind of bad input names file, line and key.
#include "pipeline/campaign/scenario.h"

#include <gtest/gtest.h>

#include <fstream>

#include "pipeline/core/check.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "tests/test_data.h"

namespace pb {
namespace {

const char* kOneBox = R"(name: t
objects:
  - name: a
    shape: box
    size: [0.05, 0.05, 0.05]
    pose: {xyz: [0, 0, 0.025]}
)";

// The InputError message of parsing `text`, or "" when it parsed.
std::string ParseError(const std::string& text) {
  try {
    ParseScenario(text, "test.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Scenario, ShippedScenariosLoad) {
  for (const char* name : {"default", "single_box", "single_cylinder", "single_sphere", "clutter", "upright_can", "upright_box", "centred_ball"}) {
    const Scenario s = LoadScenario(testing::RepoPath(std::string("scenarios/") + name + ".yaml"));
    EXPECT_FALSE(s.objects.empty()) << name;
  }
  const Scenario c = LoadScenario(testing::RepoPath("scenarios/clutter.yaml"));
  EXPECT_GE(c.objects.size(), 6u);
  EXPECT_LE(c.objects.size(), 10u);
  EXPECT_EQ(c.placement.mode, PlacementMode::kDrop);
}

TEST(Scenario, DefaultsApply) {
  const Scenario s = ParseScenario(kOneBox, "test.yaml");
  EXPECT_DOUBLE_EQ(s.cell.rack.bin_width, 0.40);
  EXPECT_EQ(s.cell.camera.width, 640);
  EXPECT_EQ(s.target.name, "random");
  EXPECT_EQ(s.objects[0].shape, Shape::kBox);
}

TEST(Scenario, UnknownKeysNameFileLineAndKey) {
  EXPECT_EQ(ParseError(std::string(kOneBox) + "colour: 3\n"),
            "test.yaml:7: colour: unknown key (allowed: camera, campaign, cell, description, gripper, "
            "light_variation, lights, name, objects, physics, pick, placement, rack, robot, safety, scoring, "
            "seed, seed_name, target)");
  const std::string nested = std::string("rack: {bin_widht: 0.3}\n") + kOneBox;
  EXPECT_NE(ParseError(nested).find("test.yaml:1: rack.bin_widht: unknown key"), std::string::npos)
      << ParseError(nested);
  const std::string in_object = "objects:\n  - {name: a, shape: box, size: [0.05, 0.05, 0.05], "
                                "pose: {xyz: [0, 0, 0.03]}, colr: [1, 0, 0]}\n";
  EXPECT_NE(ParseError(in_object).find("test.yaml:2: objects[0].colr: unknown key"), std::string::npos)
      << ParseError(in_object);
}

TEST(Scenario, WrongTypes) {
  EXPECT_NE(ParseError(std::string("seed: many\n") + kOneBox).find("test.yaml:1: seed: expected"),
            std::string::npos);
  EXPECT_NE(ParseError(std::string("camera: {width: 64.5}\n") + kOneBox)
                .find("test.yaml:1: camera.width: expected an integer"),
            std::string::npos);
  const std::string bad_list = "objects:\n  - name: a\n    shape: box\n    size: [0.05, 0.05]\n";
  EXPECT_NE(ParseError(bad_list).find("test.yaml:4: objects[0].size: expected a list of 3 numbers"),
            std::string::npos)
      << ParseError(bad_list);
}

TEST(Scenario, NegativeAndOutOfRangeValues) {
  const std::string neg = "objects:\n  - name: a\n    shape: sphere\n    radius: -0.02\n"
                          "    pose: {xyz: [0, 0, 0.03]}\n";
  EXPECT_NE(ParseError(neg).find("test.yaml:4: objects[0].radius: must be > 0"), std::string::npos)
      << ParseError(neg);
  const std::string box = "objects:\n  - name: a\n    shape: box\n    size: [0.05, -1, 0.05]\n";
  EXPECT_NE(ParseError(box).find("test.yaml:4: objects[0].size: every component must be > 0, got -1"),
            std::string::npos);
  EXPECT_NE(ParseError(std::string("physics: {timestep: 0.5}\n") + kOneBox)
                .find("test.yaml:1: physics.timestep: must be in"),
            std::string::npos);
  EXPECT_NE(ParseError(std::string("physics: {integrator: implicitfast}\n") + kOneBox)
                .find("physics.integrator: unknown value 'implicitfast' (valid: Euler, RK4, implicit)"),
            std::string::npos);
  EXPECT_NE(ParseError(std::string("camera: {noise: kinect_v2}\n") + kOneBox)
                .find("test.yaml:1: camera.noise: unknown value 'kinect_v2' (valid: ideal, kinect_v1, realsense_d435)"),
            std::string::npos);
}

TEST(Scenario, MissingMesh) {
  const std::string text = "objects:\n  - name: m\n    shape: mesh\n    mesh: no_such_file.obj\n"
                           "    pose: {xyz: [0, 0, 0.05]}\n";
  EXPECT_NE(ParseError(text).find("test.yaml:4: objects[0].mesh: mesh file not found"),
            std::string::npos)
      << ParseError(text);
}

TEST(Scenario, ObjectThatDoesNotFit) {
  const std::string big = "objects:\n  - name: plank\n    shape: box\n    size: [0.05, 0.6, 0.05]\n"
                          "    pose: {xyz: [0, 0, 0.025]}\n";
  EXPECT_NE(ParseError(big).find("test.yaml:5: objects[0].pose: object 'plank' does not fit"),
            std::string::npos)
      << ParseError(big);
  const std::string drop = "placement: {mode: drop}\nobjects:\n  - name: ball\n    shape: sphere\n"
                           "    radius: 0.2\n";
  EXPECT_NE(ParseError(drop).find("test.yaml:3: objects[0]: object 'ball'"), std::string::npos)
      << ParseError(drop);
}

TEST(Scenario, OtherMistakes) {
  EXPECT_NE(ParseError("objects:\n  - {name: a, shape: box, size: [0.05, 0.05, 0.05]}\n")
                .find("objects[0].pose: required when placement.mode is explicit"),
            std::string::npos);
  EXPECT_NE(ParseError(std::string(kOneBox) + "  - {name: a, shape: sphere, radius: 0.02, pose: {xyz: [0.1, 0, 0.02]}}\n")
                .find("duplicate object name 'a'"),
            std::string::npos);
  EXPECT_NE(ParseError(std::string(kOneBox) + "target: b\n").find("test.yaml:7: target: no object named 'b'"),
            std::string::npos);
  EXPECT_NE(ParseError("objects: [\n").find("test.yaml:"), std::string::npos);
  EXPECT_NE(ParseError("").find("the file is empty"), std::string::npos);
  EXPECT_NE(ParseError("name: x\n").find("objects: a scenario needs at least one object"), std::string::npos);
  EXPECT_NE(ParseError("objects:\n  - {name: a, shape: cone, radius: 1}\n").find("objects[0].shape: unknown value 'cone' (valid: box, cylinder, sphere, mesh)"),
            std::string::npos);
  EXPECT_NE(ParseError("objects:\n  - {name: a, shape: sphere, radius: 0.02, size: [1, 1, 1], pose: {}}\n")
                .find("objects[0].size: not used by shape 'sphere'"),
            std::string::npos);
}

TEST(Scenario, MissingFile) {
  EXPECT_THROW(LoadScenario("/nonexistent/scenario.yaml"), InputError);
}

// Errors found only when the scene is built or settled still name file, line and key.
TEST(Scenario, SettleThatDoesNotComeToRest) {
  const std::string text = "placement: {mode: drop, settle_time: 0.02}\n"
                           "objects:\n  - {name: ball, shape: sphere, radius: 0.03}\n";
  const Scenario s = ParseScenario(text, "test.yaml");
  auto scene = SimScene::Build(s);
  SimState state(scene);
  // Not bad input: a seeded scene that does not settle is that trial's outcome (unsettled).
  try {
    PlaceAndSettle(state, 1);
    FAIL() << "expected a SceneNotSettledError";
  } catch (const SceneNotSettledError& e) {
    EXPECT_NE(std::string(e.what()).find("test.yaml:1: placement.settle_time: the scene did not come to rest"),
              std::string::npos)
        << e.what();
  }
}

TEST(Scenario, ExplicitInterpenetrationIsRejected) {
  const std::string text = "objects:\n"
                           "  - {name: a, shape: box, size: [0.1, 0.1, 0.1], pose: {xyz: [0, 0, 0.05]}}\n"
                           "  - {name: b, shape: box, size: [0.1, 0.1, 0.1], pose: {xyz: [0.05, 0, 0.05]}}\n";
  const Scenario s = ParseScenario(text, "test.yaml");
  auto scene = SimScene::Build(s);
  SimState state(scene);
  try {
    PlaceAndSettle(state, 1);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("interpenetrate"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("test.yaml:"), std::string::npos) << e.what();
  }
}

// Meshes in OBJ, STL and PLY load through assimp with their scale, and settle in the bin.
TEST(Scenario, MeshObjectsInThreeFormats) {
  const auto dir = testing::ScratchDir("mesh_formats");
  // A unit cube, 8 vertices and 12 triangles, written in each format by hand.
  const double v[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const int f[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                        {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
  {
    std::ofstream obj(dir / "cube.obj");
    for (auto& p : v) obj << "v " << p[0] << " " << p[1] << " " << p[2] << "\n";
    for (auto& t : f) obj << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
    std::ofstream ply(dir / "cube.ply");
    ply << "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
           "property float z\nelement face 12\nproperty list uchar int vertex_indices\nend_header\n";
    for (auto& p : v) ply << p[0] << " " << p[1] << " " << p[2] << "\n";
    for (auto& t : f) ply << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
    std::ofstream stl(dir / "cube.stl");
    stl << "solid cube\n";
    for (auto& t : f) {
      stl << " facet normal 0 0 0\n  outer loop\n";
      for (int k : t) stl << "   vertex " << v[k][0] << " " << v[k][1] << " " << v[k][2] << "\n";
      stl << "  endloop\n endfacet\n";
    }
    stl << "endsolid cube\n";
  }
  std::ofstream sc(dir / "meshes.yaml");
  sc << "objects:\n"
        "  - {name: o, shape: mesh, mesh: cube.obj, scale: 0.05, pose: {xyz: [-0.1, 0, 0.026]}}\n"
        "  - {name: s, shape: mesh, mesh: cube.stl, scale: [0.04, 0.06, 0.05], pose: {xyz: [0, 0.1, 0.026]}}\n"
        "  - {name: p, shape: mesh, mesh: cube.ply, scale: 0.07, pose: {xyz: [0.1, -0.1, 0.036]}}\n";
  sc.close();
  const Scenario s = LoadScenario(dir / "meshes.yaml");
  auto scene = SimScene::Build(s);
  ASSERT_EQ(scene->objects().size(), 3u);
  EXPECT_NEAR(scene->objects()[0].size.x(), 0.05, 1e-6);
  EXPECT_NEAR(scene->objects()[1].size.y(), 0.06, 1e-6);
  EXPECT_NEAR(scene->objects()[2].size.z(), 0.07, 1e-6);
  SimState state(scene);
  PlaceAndSettle(state, 3);
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d p_N = scene->bin().X_WN.inverse() * state.ObjectPose(i).translation();
    EXPECT_NEAR(p_N.z(), scene->objects()[i].size.z() / 2, 2e-3) << scene->objects()[i].name;
  }
}

TEST(Scenario, UnreadableMesh) {
  const auto dir = testing::ScratchDir("bad_mesh");
  std::ofstream(dir / "junk.obj") << "this is not a mesh\n";
  std::ofstream(dir / "s.yaml") << "objects:\n  - {name: j, shape: mesh, mesh: junk.obj, pose: {xyz: [0, 0, 0.05]}}\n";
  const Scenario s = LoadScenario(dir / "s.yaml");
  try {
    SimScene::Build(s);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("s.yaml:2: objects[0].mesh"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pb

namespace pb {
namespace {

// Packed placement stands every object upright (its z up) inside the bin, from the seed.
TEST(Scenario, PackedPlacementStandsObjectsUpright) {
  const Scenario s = ParseScenario(
      "placement: {mode: packed}\nobjects:\n"
      "  - {name: a, shape: box, size: [0.05, 0.04, 0.12]}\n"
      "  - {name: b, shape: cylinder, radius: 0.03, height: 0.1}\n",
      "packed.yaml");
  auto scene = SimScene::Build(s);
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    SimState state(scene);
    PlaceAndSettle(state, seed);
    for (int i = 0; i < 2; ++i) {
      const Eigen::Isometry3d X_NO = scene->bin().X_WN.inverse() * state.ObjectPose(i);
      EXPECT_GT(X_NO.linear()(2, 2), 0.999) << "object " << i << " seed " << seed;
      EXPECT_NEAR(X_NO.translation().z(), scene->objects()[i].size.z() / 2, 2e-3);
    }
  }
}

}  // namespace
}  // namespace pb

namespace pb {
namespace {

TEST(Scenario, PickAndScoringSections) {
  const Scenario s = ParseScenario(std::string("pick: {hold_time: 1.5, grip_force: 12}\nscoring: {min_lift: 0.04}\n") + kOneBox,
                                   "test.yaml");
  EXPECT_DOUBLE_EQ(s.cell.pick.hold_time, 1.5);
  EXPECT_DOUBLE_EQ(s.cell.pick.grip_force, 12);
  EXPECT_DOUBLE_EQ(s.scoring.min_lift, 0.04);
  EXPECT_NE(ParseError(std::string("pick: {grip_force: 50}\n") + kOneBox).find("test.yaml:1: pick.grip_force: must be in [3, 40]"),
            std::string::npos);
  EXPECT_NE(ParseError(std::string("pick: {hold: 2}\n") + kOneBox).find("pick.hold: unknown key"), std::string::npos);
}

}  // namespace
}  // namespace pb
