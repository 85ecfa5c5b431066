// The simulated UR10 servo keeps the whole joint torque (P, D and feed-forward) within the
// UR10's limits through a fast motion and under a payload, carries the payload the arm is
// rated for at full reach, cannot carry twice that, and treats an object held in the hand
// as payload rather than as an obstacle.
//
// The file name sorts after campaign_*_test.cc on purpose: its last test renders (OSMesa starts
// llvmpipe threads), and a campaign that forks its workers after that deadlocks them inside
// OSMesa, so the campaign tests must run before any test that renders.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "sim/scene.h"
#include "sim/sim_state.h"
#include "pipeline/campaign/trial.h"
#include "sim/sim_backend.h"
#include "tests/test_data.h"

namespace pb {
namespace {

constexpr std::array<double, 6> kUr10TorqueLimit = {330, 330, 150, 56, 56, 56};  // N m

std::shared_ptr<const SimScene> UprightBoxScene() {
  return SimScene::Build(LoadScenario(testing::RepoPath("scenarios/upright_box.yaml")));
}

// The torque MuJoCo applied to arm joint j in the step just taken: actuator + applied +
// passive damping (at the step's start velocity, as the servo computed it).
double AppliedTorque(const SimState& s, int j) {
  const int v = s.scene().arm_dof_adr()[j];
  return s.data()->qfrc_actuator[v] + s.data()->qfrc_applied[v] + s.data()->qfrc_passive[v];
}

struct TorqueLog {
  std::array<double, 6> max_torque{}, max_demand{}, max_applied{}, max_applied_implicit{};
  void Add(const SimState& s, const Ur10Joints& qd_before) {
    for (int j = 0; j < 6; ++j) {
      const int v = s.scene().arm_dof_adr()[j];
      max_torque[j] = std::max(max_torque[j], std::abs(s.arm_torque()[j]));
      max_demand[j] = std::max(max_demand[j], std::abs(s.arm_torque_demand()[j]));
      max_applied[j] = std::max(max_applied[j], std::abs(AppliedTorque(s, j)));
      // MuJoCo's Euler integrates the damping implicitly: over the step it acts at the end
      // velocity, b (qd_before - qd_after) less (or more) than the explicit figure.
      const double implicit = AppliedTorque(s, j) + s.model()->dof_damping[v] *
                                                        (qd_before[j] - s.ArmVelocities()[j]);
      max_applied_implicit[j] = std::max(max_applied_implicit[j], std::abs(implicit));
    }
  }
};

void StepAndLog(SimState& s, double seconds, TorqueLog& log) {
  const int steps = static_cast<int>(std::round(seconds / s.model()->opt.timestep));
  for (int i = 0; i < steps; ++i) {
    const Ur10Joints qd = s.ArmVelocities();
    s.Step(1);
    log.Add(s, qd);
  }
}

TEST(ArmDynamics, LimitsComeFromTheModel) {
  auto scene = UprightBoxScene();
  SimState s(scene);
  for (int j = 0; j < 6; ++j) EXPECT_DOUBLE_EQ(s.arm_torque_limit()[j], kUr10TorqueLimit[j]) << j;
}

// A set-point jump of 0.4 rad on every joint, then a fast swing (0.5 rad at 4 rad/s: up to
// 2 rad/s and 8 rad/s^2, beyond what the wrists' 56 N m can follow): the servo asks for far
// more than the limits, MuJoCo applies no more than the limits, and the arm still comes to
// rest on its target.
TEST(ArmDynamics, FastMotionStaysWithinTorqueLimits) {
  auto scene = UprightBoxScene();
  SimState s(scene);
  PlaceAndSettle(s, 1);
  const Ur10Joints q0 = scene->observe_q();
  TorqueLog log;
  s.SetArmTarget(q0 + Ur10Joints::Constant(0.4));
  StepAndLog(s, 1.5, log);
  const double settle_error = (s.ArmPositions() - (q0 + Ur10Joints::Constant(0.4))).cwiseAbs().maxCoeff();
  const double dt = s.model()->opt.timestep;
  for (int i = 0; i < static_cast<int>(2.0 / dt); ++i) {
    const double t = i * dt;
    s.SetArmTarget(q0 + Ur10Joints::Constant(0.4 + 0.5 * std::sin(4 * t)),
                   Ur10Joints::Constant(2.0 * std::cos(4 * t)));
    const Ur10Joints qd = s.ArmVelocities();
    s.Step(1);
    log.Add(s, qd);
  }
  for (int j = 0; j < 6; ++j) {
    std::printf("[arm] joint %d: demand up to %8.1f N m, servo %6.1f, MuJoCo applied %6.1f "
                "(%6.1f with the implicit damping), limit %3.0f\n",
                j, log.max_demand[j], log.max_torque[j], log.max_applied[j],
                log.max_applied_implicit[j], kUr10TorqueLimit[j]);
    EXPECT_GT(log.max_demand[j], 1.5 * kUr10TorqueLimit[j]) << "joint " << j << " never saturated";
    EXPECT_LE(log.max_torque[j], kUr10TorqueLimit[j] + 1e-9) << j;
    EXPECT_LE(log.max_applied[j], kUr10TorqueLimit[j] + 1e-6) << j;
    // The implicit damping only ever takes off torque while the servo is saturated, up to a
    // few percent of the limit when it is not.
    EXPECT_LE(log.max_applied_implicit[j], 1.05 * kUr10TorqueLimit[j]) << j;
  }
  std::printf("[arm] after the 0.4 rad jump: %.2e rad from the target after 1.5 s\n", settle_error);
  EXPECT_LT(settle_error, 1e-3);
}

// The arm stretched out horizontally (q = 0: along -x of the base, away from the rack) with a
// payload hung on the flange that the feed-forward does not know of: 10 kg, the UR10's rating,
// is held within the limits (measured: shoulder 245 N m, flange 10 mm lower); 20 kg needs more
// than 330 N m at the shoulder, so the clamped arm cannot hold it and sinks (259 mm in 1.5 s).
TEST(ArmDynamics, CarriesItsRatedPayloadAtFullReachButNotTwice) {
  auto scene = UprightBoxScene();
  const int wrist_3 = mj_name2id(scene->model(), mjOBJ_BODY, "wrist_3_link");
  const int flange_site = mj_name2id(scene->model(), mjOBJ_SITE, "flange_site");
  ASSERT_GE(wrist_3, 0);
  ASSERT_GE(flange_site, 0);
  for (double payload : {10.0, 20.0}) {
    SCOPED_TRACE(payload);
    SimState s(scene);
    PlaceAndSettle(s, 1);
    const Ur10Joints q = Ur10Joints::Zero();
    s.TeleportArm(q);
    s.Step(50);
    const Eigen::Vector3d p0(s.data()->site_xpos + 3 * flange_site);
    s.data()->xfrc_applied[6 * wrist_3 + 2] = -payload * 9.81;
    TorqueLog log;
    StepAndLog(s, 1.5, log);
    const Eigen::Vector3d p1(s.data()->site_xpos + 3 * flange_site);
    const double sag = p0.z() - p1.z();
    std::printf("[arm] %4.1f kg at full reach: shoulder torque %.1f N m (demand %.1f), flange "
                "sag %.1f mm\n",
                payload, std::abs(s.arm_torque()[1]), std::abs(s.arm_torque_demand()[1]), sag * 1e3);
    for (int j = 0; j < 6; ++j) {
      EXPECT_LE(log.max_torque[j], kUr10TorqueLimit[j] + 1e-9) << j;
      EXPECT_LE(log.max_applied[j], kUr10TorqueLimit[j] + 1e-6) << j;
    }
    if (payload == 10.0) {
      EXPECT_GT(std::abs(s.arm_torque()[1]), 200.0);
      EXPECT_LT(std::abs(s.arm_torque_demand()[1]), kUr10TorqueLimit[1]);
      // The P servo alone carries this payload (it is not declared): 5.8 mrad at the shoulder
      // and 5.6 at the elbow, about 10 mm at the flange.
      EXPECT_LT(sag, 0.02);
    } else {
      EXPECT_DOUBLE_EQ(std::abs(s.arm_torque()[1]), kUr10TorqueLimit[1]);
      EXPECT_GT(sag, 0.05);
    }
  }
}

// An object held between the pads is payload: a 1.5 kg box gripped at 40 N (the friction
// limit 2 x 40 x 0.245 = 19.6 N against its 14.7 N) is lifted and held; before, the arm sagged
// under it, never settled within 2 mrad and stopped with "blocked by obj_red_box". With the
// RG2's real friction the 2 kg box at 10 N (limit 4.9 N against 19.6 N) slips. The
// handle is the oracle's first (pads across the box's vertical edges, above its centre of
// mass): the pick cycle's clearance ranking would take a handle slid 5 cm off the centre of
// mass, about which the 1.5 kg box pivots in the pads and rises only 2.6 cm (lift_short).
TEST(ArmDynamics, HeldObjectIsPayloadNotObstacle) {
  struct Case {
    double mass, force;
    const char* outcome;
  };
  for (const Case& c : {Case{1.5, 40.0, "success"}, Case{2.0, 10.0, "slipped"}}) {
    SCOPED_TRACE(c.mass);
    Scenario sc = LoadScenario(testing::RepoPath("scenarios/upright_box.yaml"));
    sc.objects[0].mass = c.mass;
    auto instance = MakeSimBackend()->Open(sc);
    TrialConfig cfg = TrialConfigFor(sc);
    cfg.pick.grip_force = c.force;
    cfg.pick.max_handles = 1;
    const TrialResult r = RunTrial(*instance, sc, 2, cfg);
    std::printf("[arm] %.1f kg box at %.0f N: %s at %s (%s), lift %.3f m\n", c.mass, c.force,
                r.outcome.c_str(), r.stage.c_str(), r.message.c_str(), r.lift_height);
    EXPECT_EQ(r.outcome, c.outcome) << r.stage << ": " << r.message;
    if (std::string(c.outcome) == "success") {
      EXPECT_GT(r.lift_height, 0.05);
    }
  }
}

}  // namespace
}  // namespace pb
