// pipeline/validation: the reachability map and its causes, the safety envelope, the camera
// pose fit, the go/no-go table, and the `validation:` section of cell files.
#include <gtest/gtest.h>

#include <random>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/validation/validation.h"
#include "tests/test_data.h"

namespace pb {
namespace {

// The default cell with a coarse grid, so that a map takes a fraction of a second.
CellConfig CoarseCell() {
  CellConfig c = LoadCell(DefaultCellPath());
  c.validation.grid_step = 0.08;
  c.validation.headings = 2;
  return c;
}

const ValidationObject& Object(const CellConfig& c, const std::string& name) {
  for (const auto& o : c.validation.objects)
    if (o.name == name) return o;
  throw std::runtime_error("no test object " + name);
}

TEST(ValidateReach, CauseNamesTheRobotPartAndTheRackPart) {
  EXPECT_EQ(CauseOf("approach: wrist_camera_housing reaches rack_shelf2 (clearance -3.1 mm) at 40 %"),
            "wrist_camera_housing vs rack_shelf2");
  EXPECT_EQ(CauseOf("grasp pose has no IK solution"), "grasp pose has no IK solution");
  EXPECT_EQ(CauseOf("width 120 mm outside the gripper's 0-110 mm"), "width # mm outside the gripper's #-# mm");
  EXPECT_EQ(CauseOf("to pre-grasp: no lift fits"), "to pre-grasp: no lift fits");
}

TEST(ValidateReach, RestingPosesStandOnTheFloor) {
  ValidationObject box;
  box.size = {0.06, 0.04, 0.10};
  const Eigen::Isometry3d up = RestingPose(box, "standing", {0.1, -0.05, 0.3});
  EXPECT_NEAR(up.translation().z(), 0.05, 1e-12);
  EXPECT_NEAR(up.translation().x(), 0.1, 1e-12);
  const Eigen::Isometry3d side = RestingPose(box, "lying", {0, 0, 0});
  EXPECT_NEAR(side.translation().z(), 0.02, 1e-12);
  // Lying: the object's z axis is horizontal (along N's y at heading 0).
  EXPECT_NEAR(std::abs(side.linear().col(2).y()), 1.0, 1e-12);
  EXPECT_THROW(RestingPose(box, "upside", {}), CheckError);
}

TEST(ValidateReach, DefaultCellPicksMostOfTheFloorAndThreadsDoNotChangeTheMap) {
  const CellConfig c = CoarseCell();
  const PickCell pc = MakePickCell(c);
  const ReachMap one = MakeReachMap(pc, c, Object(c, "box"), "standing", 1);
  const ReachMap two = MakeReachMap(pc, c, Object(c, "box"), "standing", 2);
  ASSERT_EQ(one.samples.size(), two.samples.size());
  ASSERT_GT(one.samples.size(), 8u);
  for (std::size_t i = 0; i < one.samples.size(); ++i) {
    EXPECT_EQ(one.samples[i].feasible, two.samples[i].feasible) << i;
    EXPECT_EQ(one.samples[i].cause, two.samples[i].cause) << i;
    EXPECT_EQ(one.samples[i].handle_index, two.samples[i].handle_index) << i;
  }
  EXPECT_GE(one.PickableFraction(), 0.5);
  // A feasible sample carries the motions the pick cycle would run.
  for (const auto& s : one.samples)
    if (s.feasible) {
      EXPECT_FALSE(s.plan.approach.empty());
      EXPECT_FALSE(s.plan.lift.empty());
      EXPECT_TRUE(s.plan.reason.empty());
    } else {
      EXPECT_FALSE(s.cause.empty());
    }
}

// The test: a camera mount moved 5 cm and a lower bin. Coverage must drop and the cause
// must name the camera housing against a part of the rack.
TEST(ValidateReach, MovedCameraAndLowerBinLoseCoverageToTheCameraHousing) {
  const CellConfig base = CoarseCell();
  CellConfig moved = base;
  moved.camera.mount.xyz.y() -= 0.05;  // 5 cm further out beside the gripper
  moved.rack.bin_height = 0.30;        // the shelf above 10 cm lower
  const PickCell pb = MakePickCell(base), pm = MakePickCell(moved);
  for (const char* pose : {"standing", "lying"}) {
    const ReachMap a = MakeReachMap(pb, base, Object(base, "box"), pose, 2);
    const ReachMap b = MakeReachMap(pm, moved, Object(moved, "box"), pose, 2);
    // Measured: standing 87.5 % -> 75 %, lying 43.8 % -> 37.5 % of the samples.
    EXPECT_LT(b.PickableFraction(), a.PickableFraction() - 0.05) << pose;
    const auto causes = b.Causes();
    ASSERT_FALSE(causes.empty()) << pose;
    if (std::string(pose) == "lying") {
      // Lying objects are taken from above: the housing, 5 cm further out, meets the lip.
      EXPECT_NE(causes.front().first.find("wrist_camera_housing vs rack_"), std::string::npos)
          << pose << ": " << causes.front().first;
      bool before = false;
      for (const auto& [c, n] : a.Causes()) before |= c.find("wrist_camera_housing") != std::string::npos && n >= causes.front().second;
      EXPECT_FALSE(before) << "the default cell already loses as many samples to the housing";
    }
  }
}

TEST(ValidateSafety, PlannedMotionsStayInsideTheLimitsAndATighterLimitIsCaught) {
  const CellConfig c = CoarseCell();
  PickCell pc = MakePickCell(c);
  const ReachMap m = MakeReachMap(pc, c, Object(c, "cylinder"), "standing", 2);
  std::vector<PlannedPick> picks;
  for (const auto& s : m.samples)
    if (s.feasible) picks.push_back({&s.plan, s.handle_width});
  ASSERT_FALSE(picks.empty());
  const SafetyEnvelope e = MeasureSafetyEnvelope(picks, pc, c.pick, 0.02);
  EXPECT_TRUE(e.violations.empty()) << e.violations.front();
  EXPECT_GE(e.min_clearance, c.pick.collision_margin - 1e-4);
  EXPECT_LT(e.min_clearance, 0.2);
  EXPECT_NE(e.closest.find(" vs "), std::string::npos);
  for (int j = 0; j < 6; ++j) EXPECT_LE(e.max_speed[j], e.speed_limit[j] * (1 + 1e-6));
  EXPECT_GT(e.max_speed.maxCoeff(), 0.01);
  // A wrist-3 range narrower than the motions use.
  pc.safety.joint_upper[5] = e.q_max[5] - 0.05;
  const SafetyEnvelope t = MeasureSafetyEnvelope(picks, pc, c.pick, 0.02);
  ASSERT_FALSE(t.violations.empty());
  EXPECT_NE(t.violations.front().find("joint 6"), std::string::npos) << t.violations.front();
}

Eigen::Isometry3d ObserveCamera(const PickCell& pc) { return Ur10Fk(pc.observe_q, pc.robot.dh) * pc.X_FC; }

TEST(ValidateCamera, RecoversAKnownCameraPoseError) {
  const CellConfig c = LoadCell(DefaultCellPath());
  const PickCell pc = MakePickCell(c);
  const CameraIntrinsics K;
  const Eigen::Isometry3d X_BC = ObserveCamera(pc);
  Eigen::Isometry3d err = Eigen::Isometry3d::Identity();
  err.translation() = Eigen::Vector3d(0.012, -0.008, 0.015);
  err.linear() = Eigen::AngleAxisd(0.02, Eigen::Vector3d(0.3, 1, -0.2).normalized()).toRotationMatrix();
  cv::Mat depth = RenderCellDepth(pc.geometry, K, X_BC * err, 4.0, 1).depth.clone();
  // Depth noise (1.5 mm) and an object standing in the bin that the model does not know.
  std::mt19937_64 rng(7);
  std::normal_distribution<float> noise(0.f, 0.0015f);
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      float& z = depth.at<float>(y, x);
      if (std::isnan(z)) continue;
      z += noise(rng);
      if (x > 280 && x < 380 && y > 260 && y < 380) z -= 0.08f;
    }
  const CameraCheck nominal = CheckCameraAgainstCell(depth, K, X_BC, pc.geometry);
  EXPECT_GT(nominal.median_abs, 0.004);
  EXPECT_LT(nominal.median_abs_after, 0.003);
  EXPECT_NEAR((nominal.X_CC.translation() - err.translation()).norm(), 0.0, 0.002);
  EXPECT_NEAR(Eigen::AngleAxisd(nominal.X_CC.linear().transpose() * err.linear()).angle(), 0.0, 0.002);
  // The right pose: nothing to correct.
  const CameraCheck right = CheckCameraAgainstCell(depth, K, X_BC * err, pc.geometry);
  EXPECT_LT(right.translation_error, 0.002);
  EXPECT_LT(right.median_abs, 0.0025);
}

TEST(ValidateCamera, AViewWithoutTheRackIsBadInput) {
  const PickCell pc = MakePickCell(LoadCell(DefaultCellPath()));
  const CameraIntrinsics K;
  const cv::Mat depth(K.height, K.width, CV_32FC1, cv::Scalar(1.0f));
  Eigen::Isometry3d X_BC = Eigen::Isometry3d::Identity();
  X_BC.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();  // looking away, up
  X_BC.translation() = Eigen::Vector3d(-2, 0, 0.5);
  EXPECT_THROW(CheckCameraAgainstCell(depth, K, X_BC, pc.geometry), InputError);
  EXPECT_THROW(CheckCameraAgainstCell(cv::Mat(10, 10, CV_32FC1), K, ObserveCamera(pc), pc.geometry), CheckError);
}

TEST(ValidateConfig, CellFilesReadTheValidationSection) {
  const auto dir = testing::ScratchDir("validate_config");
  std::string base = ReadInputFile(DefaultCellPath(), "cell");
  base = base.substr(0, base.find("\nvalidation:"));  // the default cell's own section
  WriteFile(dir / "ok.yaml", base + "\nvalidation:\n  grid_step: 0.05\n  objects:\n    - {name: can, shape: cylinder, radius: 0.04, height: 0.12}\n");
  const CellConfig c = LoadCell(dir / "ok.yaml");
  ASSERT_EQ(c.validation.objects.size(), 1u);
  EXPECT_EQ(c.validation.objects[0].name, "can");
  EXPECT_DOUBLE_EQ(c.validation.grid_step, 0.05);
  WriteFile(dir / "bad.yaml", base + "\nvalidation:\n  objects:\n    - {name: ball, shape: sphere, poses: [standing, lying]}\n");
  try {
    LoadCell(dir / "bad.yaml");
    FAIL() << "a sphere with two poses was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("poses"), std::string::npos) << e.what();
  }
  WriteFile(dir / "typo.yaml", base + "\nvalidation:\n  grid_stp: 0.05\n");
  EXPECT_THROW(LoadCell(dir / "typo.yaml"), InputError);
}

TEST(ValidateReport, TableAndMapFollowTheResults) {
  const CellConfig c = CoarseCell();
  const PickCell pc = MakePickCell(c);
  ValidationResult r;
  r.cell_name = "default";
  r.maps.push_back(MakeReachMap(pc, c, Object(c, "sphere"), "standing", 2));
  r.safety.picks = 0;
  r.table = MakeGoTable(r, c);
  // No planned picks means the safety rows cannot pass; calibration and suite did not run.
  EXPECT_FALSE(r.Go());
  int not_run = 0;
  for (const auto& g : r.table) not_run += g.status == "not run";
  EXPECT_GE(not_run, 3);
  const cv::Mat img = DrawReachMap(r.maps[0], pc, {});
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.type(), CV_8UC3);
  // Some green (a pickable cell) in the picture.
  int green = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      green += p[1] > 180 && p[2] < 100 && p[0] < 100;
    }
  EXPECT_GT(green, 100);
}

}  // namespace
}  // namespace pb
