// The physics budget: MuJoCo's contact and constraint buffers (sized per object in
// sim/scene.cc) keep room to spare in the largest shipped scenes, a full buffer is an error
// and not dropped contacts, and a reused mjData gives the same simulation as a fresh one.
#include <gtest/gtest.h>

#include "sim/scene.h"
#include "sim/sim_state.h"
#include "tests/test_data.h"

namespace pb {
namespace {

std::shared_ptr<const SimScene> SceneOf(const std::string& name) {
  return SimScene::Build(LoadScenario(testing::RepoPath("scenarios/" + name + ".yaml")));
}

TEST(SimBudget, BuffersKeepRoomInTheLargestScenes) {
  for (const char* name : {"clutter", "household"}) {
    auto scene = SceneOf(name);
    SimState state(scene);
    PlaceAndSettle(state, scene->scenario().seed);
    state.Step(200);
    const mjModel* m = scene->model();
    const mjData* d = state.data();
    EXPECT_GT(d->maxuse_con, 10) << name;  // the pile touches itself
    EXPECT_LT(d->maxuse_con, m->nconmax / 2) << name;
    EXPECT_LT(d->maxuse_efc, m->njmax / 2) << name;
  }
}

TEST(SimBudget, AFullContactBufferIsAnError) {
  auto scene = SceneOf("clutter");
  SimState state(scene);
  PlaceAndSettle(state, scene->scenario().seed);
  // Pretend the last collision pass overflowed, as mj_collision reports it.
  state.data()->warning[mjWARN_CONTACTFULL].number = 1;
  EXPECT_THROW(state.Step(1), SimUnstableError);
}

TEST(SimBudget, AReusedStateSimulatesLikeAFreshOne) {
  auto scene = SceneOf("clutter");
  Eigen::Isometry3d first = Eigen::Isometry3d::Identity();
  for (int run = 0; run < 2; ++run) {
    // The second SimState takes over the first one's mjData (same thread, same scene).
    SimState state(scene);
    PlaceAndSettle(state, 3);
    state.Step(50);
    if (run == 0) first = state.ObjectPose(0);
    else EXPECT_TRUE(state.ObjectPose(0).matrix() == first.matrix());  // bitwise
  }
}

}  // namespace
}  // namespace pb
