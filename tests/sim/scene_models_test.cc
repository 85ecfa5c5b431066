// The scene's two models (sim/scene.h): the physics model leaves out the geoms that are only
// seen, and neither what is simulated nor what the camera sees changes by it. Each check
// compares a scene built with the split against the same scene built whole (SceneGeoms::kAll),
// to the bit.
#include <gtest/gtest.h>

#include <cstring>
#include <opencv2/core.hpp>
#include <set>
#include <string>

#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "tests/sim/sim_test_util.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using testing::DriveArmAndGripper;
using testing::SameBits;

Scenario ScenarioOf(const std::string& name) {
  return LoadScenario(testing::RepoPath("scenarios/" + name + ".yaml"));
}


bool SameMat(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int r = 0; r < a.rows; ++r)
    if (std::memcmp(a.ptr(r), b.ptr(r), a.cols * a.elemSize()) != 0) return false;
  return true;
}


TEST(SceneModels, ThePhysicsModelLacksExactlyTheSeenOnlyGeoms) {
  for (const char* name : {"clutter", "household"}) {
    SCOPED_TRACE(name);
    const auto scene = SimScene::Build(ScenarioOf(name));
    const mjModel* m = scene->model();
    const mjModel* vm = scene->visual_model();
    ASSERT_NE(m, vm);
    EXPECT_GE(vm->ngeom - m->ngeom, 42);  // the UR10's and the RG2's visual geoms at least
    // The physics geoms are the visual model's colliding geoms, in the same order.
    std::set<std::string> kept;
    int v = 0;
    for (int g = 0; g < m->ngeom; ++g) {
      const std::string n = mj_id2name(m, mjOBJ_GEOM, g);
      kept.insert(n);
      while (v < vm->ngeom && n != mj_id2name(vm, mjOBJ_GEOM, v)) ++v;
      ASSERT_LT(v, vm->ngeom) << n << " is not in the visual model, or out of order";
      EXPECT_EQ(m->geom_contype[g], vm->geom_contype[v]) << n;
      EXPECT_EQ(m->geom_bodyid[g], vm->geom_bodyid[v]) << n;
      EXPECT_EQ(scene->geom_instance()[g], scene->visual_geom_instance()[v]) << n;
    }
    for (int g = 0; g < vm->ngeom; ++g) {
      const std::string n = mj_id2name(vm, mjOBJ_GEOM, g);
      if (kept.count(n)) continue;
      EXPECT_EQ(vm->geom_contype[g], 0) << n;
      EXPECT_EQ(vm->geom_conaffinity[g], 0) << n;
    }
    EXPECT_EQ(m->nbody, vm->nbody);
    EXPECT_EQ(m->ncam, vm->ncam);
    EXPECT_EQ(m->npair, vm->npair);
  }
}

TEST(SceneModels, TheSplitSceneSimulatesBitForBitAsTheWholeOne) {
  const Scenario sc = ScenarioOf("clutter");
  const auto split = SimScene::Build(sc);
  const auto whole = SimScene::Build(sc, SceneGeoms::kAll);
  ASSERT_EQ(whole->model(), whole->visual_model());
  SimState a(split), b(whole);
  PlaceAndSettle(a, 7);
  PlaceAndSettle(b, 7);
  const int nq = split->model()->nq, nv = split->model()->nv;
  EXPECT_TRUE(SameBits(a.data()->qpos, b.data()->qpos, nq));
  EXPECT_EQ(a.time(), b.time());
  DriveArmAndGripper(a, 600);
  DriveArmAndGripper(b, 600);
  EXPECT_TRUE(SameBits(a.data()->qpos, b.data()->qpos, nq));
  EXPECT_TRUE(SameBits(a.data()->qvel, b.data()->qvel, nv));
  EXPECT_EQ(a.data()->ncon, b.data()->ncon);
  EXPECT_EQ(a.gripper().Opening(a.data()), b.gripper().Opening(b.data()));
  for (int j = 0; j < 6; ++j) EXPECT_EQ(a.arm_torque()[j], b.arm_torque()[j]);
}

TEST(SceneModels, TheSplitScenesFramesAreTheWholeOnesToThePixel) {
  const Scenario sc = ScenarioOf("clutter");
  const auto split = SimScene::Build(sc);
  const auto whole = SimScene::Build(sc, SceneGeoms::kAll);
  SimState a(split), b(whole);
  PlaceAndSettle(a, 8);
  PlaceAndSettle(b, 8);
  DriveArmAndGripper(a, 300);  // the arm part-way through a motion: bodies off their rest poses
  DriveArmAndGripper(b, 300);
  Renderer ra(*split), rb(*whole);
  std::mt19937_64 rng(3);
  const auto lights = VaryLights(sc, rng);
  const RgbdFrame fa = ra.Render(a, split->wrist_camera_id(), lights);
  const RgbdFrame fb = rb.Render(b, whole->wrist_camera_id(), lights);
  EXPECT_TRUE(SameMat(fa.rgb, fb.rgb));
  EXPECT_TRUE(SameMat(fa.depth, fb.depth));  // NaN where nothing was hit: compared as bits
  EXPECT_TRUE(SameMat(fa.instance_mask, fb.instance_mask));
  EXPECT_GT(cv::countNonZero(fa.instance_mask), 1000);  // objects are in view
  EXPECT_TRUE(fa.X_BC.isApprox(fb.X_BC, 0.0));
  // The grasp strip's camera, which sees the arm and the gripper.
  const cv::Mat ca = ra.RenderColour(a, split->record_camera_id(), lights, 320, 240);
  const cv::Mat cb = rb.RenderColour(b, whole->record_camera_id(), lights, 320, 240);
  EXPECT_TRUE(SameMat(ca, cb));
  EXPECT_TRUE(SameMat(ra.RenderInstanceMask(a, split->record_camera_id()).instance_mask,
                      rb.RenderInstanceMask(b, whole->record_camera_id()).instance_mask));
}

// A renderer draws the scene it was made for: a state of another scene is refused.
TEST(SceneModels, ARendererRefusesAStateOfAnotherScene) {
  const Scenario sc = ScenarioOf("single_box");
  const auto one = SimScene::Build(sc);
  const auto other = SimScene::Build(sc);
  SimState s(other);
  Renderer r(*one);
  EXPECT_THROW(r.Render(s, other->wrist_camera_id(), {}), CheckError);
}

}  // namespace
}  // namespace pb
