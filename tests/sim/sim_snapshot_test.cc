// SimSnapshot: a state restored from a settled scene's snapshot simulates bit for bit as the
// settled state itself (the sim backend settles a seed once and restores it for the other
// planners' trials of that scene), and the backend's trials give the same result either way.
#include <gtest/gtest.h>

#include <cstring>

#include "pipeline/campaign/trial.h"
#include "pipeline/core/check.h"
#include "sim/scene.h"
#include "sim/sim_backend.h"
#include "sim/sim_state.h"
#include "tests/sim/sim_test_util.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using testing::DriveArmAndGripper;
using testing::SameBits;

std::shared_ptr<const SimScene> SceneOf(const std::string& name) {
  return SimScene::Build(LoadScenario(testing::RepoPath("scenarios/" + name + ".yaml")));
}


TEST(SimSnapshot, ARestoredStateStepsBitForBitAsTheSettledOne) {
  auto scene = SceneOf("clutter");
  const mjModel* m = scene->model();
  SimState settled(scene);
  PlaceAndSettle(settled, scene->scenario().seed);
  const SimSnapshot snapshot(settled);
  // A second state, first used for something else, then restored.
  SimState restored(scene);
  DriveArmAndGripper(restored, 50);
  restored.Restore(snapshot);
  EXPECT_TRUE(SameBits(settled.data()->qpos, restored.data()->qpos, m->nq));
  DriveArmAndGripper(settled, 400);
  DriveArmAndGripper(restored, 400);
  EXPECT_TRUE(SameBits(settled.data()->qpos, restored.data()->qpos, m->nq));
  EXPECT_TRUE(SameBits(settled.data()->qvel, restored.data()->qvel, m->nv));
  EXPECT_EQ(settled.time(), restored.time());
  EXPECT_EQ(settled.data()->ncon, restored.data()->ncon);
  EXPECT_EQ(settled.gripper().Opening(settled.data()), restored.gripper().Opening(restored.data()));
  EXPECT_EQ(settled.gripper().pad_force(), restored.gripper().pad_force());
  for (int j = 0; j < 6; ++j) EXPECT_EQ(settled.arm_torque()[j], restored.arm_torque()[j]);
  // The snapshot is unchanged by what its source did after it: restoring again goes back.
  restored.Restore(snapshot);
  EXPECT_FALSE(SameBits(settled.data()->qpos, restored.data()->qpos, m->nq));
}

TEST(SimSnapshot, ASnapshotOfAnotherSceneIsRefused) {
  auto a = SceneOf("single_box");
  auto b = SceneOf("single_box");
  SimState sa(a), sb(b);
  const SimSnapshot snapshot(sa);
  EXPECT_THROW(sb.Restore(snapshot), CheckError);
}

// The backend settles a seed once: the second trial of the same seed (another planner's, in a
// campaign) restores it, and its result is the fresh trial's to the last bit; another seed in
// between settles anew.
TEST(SimSnapshot, ATrialOnARestoredSceneIsTheFreshTrial) {
  const Scenario sc = LoadScenario(testing::RepoPath("scenarios/single_box.yaml"));
  const auto backend = MakeSimBackend();
  TrialConfig cfg = TrialConfigFor(sc);
  cfg.planner = "oracle";
  auto fresh = backend->Open(sc);
  const TrialResult a = RunTrial(*fresh, sc, 11, cfg);
  const TrialResult again = RunTrial(*fresh, sc, 11, cfg);   // restored
  const TrialResult other = RunTrial(*fresh, sc, 12, cfg);   // settled
  auto reopened = backend->Open(sc);
  const TrialResult b = RunTrial(*reopened, sc, 12, cfg);
  for (const auto& [x, y] : {std::pair(&a, &again), std::pair(&other, &b)}) {
    EXPECT_EQ(x->outcome, y->outcome);
    EXPECT_EQ(x->target, y->target);
    EXPECT_EQ(x->handles, y->handles);
    EXPECT_EQ(x->handle_index, y->handle_index);
    EXPECT_EQ(x->lift_height, y->lift_height);
    EXPECT_EQ(x->final_rise, y->final_rise);
    EXPECT_EQ(x->sim_time_s, y->sim_time_s);
  }
}

}  // namespace
}  // namespace pb
