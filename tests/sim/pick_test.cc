// The pick cycle in the simulator through the backend seam: the oracle picks each primitive,
// the RG2 holds a 0.5 kg box through the lift and the hold, an unreachable handle is rejected
// without moving, a blow-up ends the trial as sim_unstable, and a scene that does not settle
// is the trial's outcome.
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/campaign/trial.h"
#include "pipeline/perception/oracle_planner.h"
#include "pipeline/core/pose.h"
#include "pipeline/pick/cell_file.h"
#include "sim/scene.h"
#include "sim/sim_backend.h"
#include "tests/test_data.h"

namespace pb {
namespace {

Scenario ScenarioOf(const std::string& name) {
  return LoadScenario(testing::RepoPath("scenarios/" + name + ".yaml"));
}

TrialResult RunOnce(const Scenario& s, std::uint64_t seed, const TrialConfig& cfg) {
  auto instance = MakeSimBackend()->Open(s);
  return RunTrial(*instance, s, seed, cfg);
}

class FixedTruth : public Truth {
 public:
  explicit FixedTruth(std::vector<TrueObject> objects) : objects_(std::move(objects)) {}
  std::vector<TrueObject> Objects() const override { return objects_; }

 private:
  std::vector<TrueObject> objects_;
};

// The oracle's closing axis passes near the centre of mass: before, a lying can was taken
// 4.2 cm from its centre first (the slide towards an end), and it pivoted between the pads
// (slipped or lift_short in 3 of 3 such trials). The lever of the weight about the closing axis
// stays within 0.05 N m / (m g), and at least 1 cm for heavy objects.
TEST(Pick, OracleKeepsTheClosingAxisNearTheCentreOfMass) {
  const PickCell cell = MakePickCell(LoadCell(testing::RepoPath("models/cells/default.yaml")));
  const Eigen::Vector3d up_B = cell.X_BN.linear().col(2);
  for (const double mass : {0.35, 1.5}) {
    SCOPED_TRACE(mass);
    TrueObject can;
    can.name = "can";
    can.shape = Shape::kCylinder;
    can.radius = 0.033;
    can.height = 0.14;
    can.size = Eigen::Vector3d(0.066, 0.066, 0.14);
    can.mass = mass;
    // Lying across the bin (its axis along the bin's y), in the middle of the floor (N: origin at
    // the floor's centre).
    can.X_BO = cell.X_BN * MakeIsometry(Eigen::Vector3d(0.0, 0.0, 0.033),
                                        Eigen::Matrix3d(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX())));
    const FixedTruth truth({can});
    OraclePlanner oracle(truth, cell);
    std::mt19937_64 rng(1);
    const PlanResult plan = oracle.Plan(RgbdFrame{}, "can", GripperSpec{}, rng);
    ASSERT_FALSE(plan.handles.empty()) << plan.reason;
    const double max_arm = std::max(0.01, 0.05 / (mass * 9.81));
    double nearest = 1.0;
    for (const GraspHandle& h : plan.handles) {
      const Eigen::Vector3d c = h.X_BT.linear().col(1);  // the closing axis
      const Eigen::Vector3d r = can.X_BO.translation() - h.X_BT.translation();
      const double arm = std::abs(c.dot(r.cross(up_B)));
      EXPECT_LE(arm, max_arm + 1e-9);
      nearest = std::min(nearest, arm);
    }
    EXPECT_LT(nearest, 1e-6);  // grasps through the centre are among them
  }
}

// One seeded trial per shape, each object placed where the arm can reach it.
TEST(Pick, OracleSucceedsOnEachPrimitive) {
  for (const char* name : {"upright_box", "upright_can", "centred_ball"}) {
    const Scenario s = ScenarioOf(name);
    const TrialConfig cfg = TrialConfigFor(s);
    const TrialResult r = RunOnce(s, 1, cfg);
    EXPECT_EQ(r.outcome, "success") << name << ": " << r.stage << " " << r.message
                                    << (r.rejections.empty() ? "" : " / " + r.rejections.front());
    EXPECT_GE(r.final_rise, 0.05) << name;
    EXPECT_TRUE(r.target_out_of_bin) << name;
    ASSERT_TRUE(r.handle.has_value()) << name;
    // The motions took at least the lift at its speed and the hold.
    EXPECT_GE(r.execution_sim_s, cfg.pick.hold_time + cfg.pick.min_lift / cfg.pick.lift_speed) << name;
    EXPECT_EQ(r.stage, "done") << name;
  }
}

// The perception planner sees only the rendered frame (and the degraded truth box): it picks
// each fixed primitive with the shipped GMMs.
TEST(Pick, GmmHandlesFromTheFrameSucceedsOnEachPrimitive) {
  for (const char* name : {"upright_box", "upright_can", "centred_ball"}) {
    Scenario s = ScenarioOf(name);
    // A compact camera body (70 x 40 x 60 mm): this test is about perception. With the Kinect's
    // 279 mm bar the upright box's grasps bring the bar against the shelf above
    // (scenarios/default_suite.yaml).
    s.cell.camera.housing = CameraHousing{};
    TrialConfig cfg = TrialConfigFor(s);
    cfg.planner = "gmm_handles";
    cfg.pick.hold_time = 0.5;
    const TrialResult r = RunOnce(s, 1, cfg);
    EXPECT_EQ(r.outcome, "success") << name << ": " << r.stage << " " << r.message
                                    << (r.rejections.empty() ? "" : " / " + r.rejections.front());
    EXPECT_EQ(r.detected_shape, r.target_shape) << name;
    ASSERT_TRUE(r.handle.has_value()) << name;
    EXPECT_EQ(r.handle->planner, "gmm_handles");
  }
}

TEST(Pick, GmmHandlesWithoutAModelForTheTargetIsBadInput) {
  Scenario s = ScenarioOf("upright_box");
  s.objects[0].name = "never_trained";
  s.target.name = "never_trained";
  TrialConfig cfg = TrialConfigFor(s);
  cfg.planner = "gmm_handles";
  EXPECT_THROW(RunOnce(s, 1, cfg), InputError);
}

TEST(Pick, Rg2HoldsHalfKiloBoxThroughLiftAndHold) {
  Scenario s = ScenarioOf("upright_box");
  s.objects[0].mass = 0.5;
  TrialConfig cfg = TrialConfigFor(s);
  cfg.pick.hold_time = 2.0;
  // At the RG2's friction (mu 0.245, torsional lever 8.3 mm) 20 N lets a 0.5 kg box gripped
  // away from its centre of mass turn in the pads; 40 N holds it.
  cfg.pick.grip_force = 40.0;
  const TrialResult r = RunOnce(s, 2, cfg);
  EXPECT_EQ(r.outcome, "success") << r.stage << " " << r.message;
  EXPECT_TRUE(r.held_at_end);
  // Held the whole time: the final rise is the highest rise (no sliding down).
  EXPECT_NEAR(r.final_rise, r.lift_height, 0.003);
}

// A planner whose only handle is far out of reach.
class FarAwayPlanner : public GraspPlanner {
 public:
  std::string name() const override { return "far_away"; }
  PlanResult Plan(const RgbdFrame&, const std::string& target, const GripperSpec&, std::mt19937_64&) override {
    PlanResult r;
    GraspHandle h;
    h.X_BT = ToolFrame({2.5, 0.0, 0.3}, {1, 0, 0}, {0, 1, 0});
    h.width = 0.05;
    h.target = target;
    h.planner = name();
    r.handles.push_back(h);
    return r;
  }
};

TEST(Pick, UnreachableHandleIsRejectedWithoutMoving) {
  const Scenario s = ScenarioOf("upright_box");
  TrialConfig cfg = TrialConfigFor(s);
  cfg.make_planner = [](const PlannerContext&) { return std::make_unique<FarAwayPlanner>(); };
  const TrialResult r = RunOnce(s, 1, cfg);
  EXPECT_EQ(r.outcome, "unreachable") << r.message;
  EXPECT_EQ(r.stage, "select");
  ASSERT_EQ(r.rejections.size(), 1u);
  EXPECT_NE(r.rejections[0].find("no IK"), std::string::npos) << r.rejections[0];
  // Nothing moved after the observe pose: the box is where it settled.
  for (const auto& [name, d] : r.displacement) EXPECT_LT(d, 1e-4) << name;
  EXPECT_LT(r.final_rise, 1e-4);
}

// The oracle, but it plants a NaN in the simulation, as a broken model or controller would.
class NanPlanter : public GraspPlanner {
 public:
  explicit NanPlanter(const PlannerContext& ctx)
      : state_(const_cast<SimState&>(dynamic_cast<const SimTruth&>(*ctx.truth).state())),
        oracle_(*ctx.truth, *ctx.cell) {}
  std::string name() const override { return "nan_planter"; }
  PlanResult Plan(const RgbdFrame& f, const std::string& target, const GripperSpec& g, std::mt19937_64& rng) override {
    PlanResult r = oracle_.Plan(f, target, g, rng);
    const auto& o = state_.scene().objects()[state_.scene().ObjectIndex(target)];
    state_.data()->qvel[o.dof_adr] = std::nan("");
    return r;
  }

 private:
  SimState& state_;
  OraclePlanner oracle_;
};

TEST(Pick, PlantedNanEndsAsSimUnstable) {
  const Scenario s = ScenarioOf("upright_box");
  auto instance = MakeSimBackend()->Open(s);
  TrialConfig cfg = TrialConfigFor(s);
  cfg.make_planner = [](const PlannerContext& ctx) { return std::make_unique<NanPlanter>(ctx); };
  const int warnings = MujocoWarningCount();
  const TrialResult r = RunTrial(*instance, s, 1, cfg);
  // MuJoCo warns about the NaN it found; that warning is expected here.
  EXPECT_GT(MujocoWarningCount(), warnings);
  ResetMujocoWarningCountForTest(warnings);
  EXPECT_EQ(r.outcome, "sim_unstable") << r.message;
  EXPECT_FALSE(r.message.empty());
  // And the next trial on the same scene runs normally.
  const TrialResult next = RunTrial(*instance, s, 1, TrialConfigFor(s));
  EXPECT_EQ(next.outcome, "success") << next.message;
}

// A scene that cannot come to rest in its settle time is that trial's outcome, naming the
// object and the key, not bad input that would end a campaign.
TEST(Pick, SceneThatDoesNotSettleIsTheTrialsOutcome) {
  Scenario s = ScenarioOf("single_sphere");
  s.placement.settle_time = 0.02;  // far too short for a dropped ball
  const TrialResult r = RunOnce(s, 3, TrialConfigFor(s));
  EXPECT_EQ(r.outcome, "unsettled") << r.message;
  EXPECT_EQ(r.stage, "settle");
  EXPECT_NE(r.message.find("placement.settle_time"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("orange_ball"), std::string::npos) << r.message;
}

// Same scenario, seed and build: the same trial, to the last bit of the physics.
TEST(Pick, SameSeedSameTrial) {
  const Scenario s = ScenarioOf("single_cylinder");
  auto instance = MakeSimBackend()->Open(s);
  const TrialResult a = RunTrial(*instance, s, 4, TrialConfigFor(s));
  const TrialResult b = RunTrial(*instance, s, 4, TrialConfigFor(s));
  EXPECT_EQ(a.outcome, b.outcome);
  EXPECT_EQ(a.final_rise, b.final_rise);  // bitwise
  EXPECT_EQ(a.sim_time_s, b.sim_time_s);
  ASSERT_TRUE(a.handle && b.handle);
  EXPECT_TRUE(a.handle->X_BT.matrix() == b.handle->X_BT.matrix());
  const TrialResult c = RunTrial(*instance, s, 5, TrialConfigFor(s));
  EXPECT_NE(a.handle->X_BT.translation(), c.handle->X_BT.translation());
}

}  // namespace
}  // namespace pb
