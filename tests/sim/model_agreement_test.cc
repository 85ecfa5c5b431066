// The MuJoCo UR10 model and the DH table must agree: MuJoCo's forward kinematics of every
// link frame equals Ur10FrameChain for random joint configurations.
#include <gtest/gtest.h>

#include <random>

#include "pipeline/robot/ur10_kinematics.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "tests/test_data.h"

namespace pb {
namespace {

TEST(ModelAgreement, MujocoForwardKinematicsMatchesDh) {
  const Scenario s = LoadScenario(testing::RepoPath("scenarios/single_box.yaml"));
  auto scene = SimScene::Build(s);
  SimState state(scene);
  const mjModel* m = scene->model();
  const char* bodies[7] = {"ur10_base", "shoulder_link", "upper_arm_link", "forearm_link",
                           "wrist_1_link", "wrist_2_link", "wrist_3_link"};
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-M_PI, M_PI);
  for (int trial = 0; trial < 200; ++trial) {
    Ur10Joints q;
    for (int j = 0; j < 6; ++j) q[j] = u(rng);
    state.TeleportArm(q);
    const auto chain = Ur10FrameChain(q);
    // Body i + 1 of the chain carries joint i + 1 and sits at DH frame i rotated by q_{i+1}.
    for (int i = 0; i < 6; ++i) {
      const int b = mj_name2id(m, mjOBJ_BODY, bodies[i + 1]);
      ASSERT_GE(b, 0) << bodies[i + 1];
      const mjtNum* p = state.data()->xpos + 3 * b;
      const Eigen::Vector3d p_B = scene->X_WB().inverse() * Eigen::Vector3d(p[0], p[1], p[2]);
      EXPECT_NEAR((p_B - chain[i].translation()).norm(), 0, 1e-9) << bodies[i + 1];
    }
    const int f = scene->flange_body_id();
    const mjtNum* p = state.data()->xpos + 3 * f;
    const mjtNum* R = state.data()->xmat + 9 * f;
    Eigen::Matrix3d R_WF;
    for (int a = 0; a < 3; ++a)
      for (int c = 0; c < 3; ++c) R_WF(a, c) = R[3 * a + c];
    const Eigen::Isometry3d X_BF = Ur10Fk(q);
    const Eigen::Vector3d p_BF = scene->X_WB().inverse() * Eigen::Vector3d(p[0], p[1], p[2]);
    EXPECT_NEAR((p_BF - X_BF.translation()).norm(), 0, 1e-9);
    const Eigen::Matrix3d R_BF = scene->X_WB().linear().transpose() * R_WF;
    EXPECT_NEAR((R_BF - X_BF.linear()).norm(), 0, 1e-9);
  }
}

TEST(ModelAgreement, ObserveConfigurationPointsTheCameraAtTheBin) {
  const Scenario s = LoadScenario(testing::RepoPath("scenarios/default.yaml"));
  auto scene = SimScene::Build(s);
  SimState state(scene);
  // The wrist camera's optical axis passes through camera.observe.look_at.
  const int c = scene->wrist_camera_id();
  const mjtNum* p = state.data()->cam_xpos + 3 * c;
  const mjtNum* R = state.data()->cam_xmat + 9 * c;
  const Eigen::Vector3d p_WC(p[0], p[1], p[2]);
  const Eigen::Vector3d forward_W(-R[2], -R[5], -R[8]);  // MuJoCo cameras look along -z
  const Eigen::Vector3d look_W = scene->bin().X_WN * s.cell.camera.observe.look_at;
  EXPECT_NEAR((look_W - p_WC).norm(), s.cell.camera.observe.distance, 1e-6);
  EXPECT_NEAR((look_W - p_WC).normalized().dot(forward_W), 1.0, 1e-9);
}

}  // namespace
}  // namespace pb
