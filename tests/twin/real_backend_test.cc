// The real backend without the simulator: its cell file section (no default address, limits
// like every key), the safety bounds that refuse a motion before it is sent (against the
// kinematic UR emulator), the place check after the retreat, and the live fakenect writer.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>

#include "drivers/camera/fakenect_recording.h"
#include "drivers/camera/fakenect_stream.h"
#include "drivers/emulators/ur_emulator.h"
#include "drivers/real_backend.h"
#include "pipeline/campaign/scenario.h"
#include "pipeline/core/check.h"
#include "pipeline/core/config.h"
#include "pipeline/core/file_io.h"
#include "pipeline/pick/cell_file.h"
#include "pipeline/robot/trajectory.h"
#include "tests/drivers/process_util.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using testing::RepoPath;
using testing::ScopedScratchDir;

std::string InputErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(RealCell, WithoutAnAddressTheRealBackendIsBadInputNamingTheKey) {
  const Scenario sc = LoadScenario(RepoPath("scenarios/single_box.yaml"));  // the default cell: no real section
  const std::string e = InputErrorOf([&] { CheckRealCell(sc); });
  EXPECT_NE(e.find("real.controller.host"), std::string::npos) << e;
  EXPECT_NE(e.find("no default address"), std::string::npos) << e;
  EXPECT_NE(e.find("default.yaml"), std::string::npos) << e;
  // Opening the backend says the same before it connects to anything.
  const std::string e2 = InputErrorOf([&] { MakeRealBackend()->Open(sc); });
  EXPECT_NE(e2.find("real.controller.host"), std::string::npos) << e2;
  // With a controller but no gripper address, the gripper's key.
  ScopedScratchDir dir("real_cell_gripper");
  WriteFile(dir / "cell.yaml", "real:\n  controller: {host: 127.0.0.1}\n");
  const Scenario sc2 = LoadScenario(RepoPath("scenarios/single_box.yaml"), dir / "cell.yaml");
  const std::string e3 = InputErrorOf([&] { CheckRealCell(sc2); });
  EXPECT_NE(e3.find("real.gripper.host"), std::string::npos) << e3;
}

TEST(RealCell, TheRealSectionIsReadLikeEveryKey) {
  ScopedScratchDir dir("real_cell_keys");
  WriteFile(dir / "bad_port.yaml", "real:\n  controller: {host: 127.0.0.1, rtde_port: 70000}\n");
  std::string e = InputErrorOf([&] { LoadCell(dir / "bad_port.yaml"); });
  EXPECT_NE(e.find("bad_port.yaml:2: real.controller.rtde_port: must be"), std::string::npos) << e;
  WriteFile(dir / "bad_source.yaml", "real:\n  camera:\n    source: realsense\n");
  e = InputErrorOf([&] { LoadCell(dir / "bad_source.yaml"); });
  EXPECT_NE(e.find("bad_source.yaml:3: real.camera.source: unknown value 'realsense'"), std::string::npos) << e;
  WriteFile(dir / "typo.yaml", "real:\n  gripper: {hots: 1.2.3.4}\n");
  e = InputErrorOf([&] { LoadCell(dir / "typo.yaml"); });
  EXPECT_NE(e.find("real.gripper.hots: unknown key"), std::string::npos) << e;
  // A frame camera needs its folder (without a twin to provide one).
  WriteFile(dir / "frames.yaml",
                   "real:\n  controller: {host: 127.0.0.1}\n  gripper: {host: 127.0.0.1}\n  camera: {source: frames}\n");
  const Scenario sc = LoadScenario(RepoPath("scenarios/single_box.yaml"), dir / "frames.yaml");
  e = InputErrorOf([&] { CheckRealCell(sc); });
  EXPECT_NE(e.find("real.camera.folder"), std::string::npos) << e;
  // Declutter rounds need a place motion the real backend does not have.
  const Scenario dc = LoadScenario(RepoPath("scenarios/clutter_declutter.yaml"), RepoPath("models/cells/twin.yaml"));
  e = InputErrorOf([&] { CheckRealCell(dc); });
  EXPECT_NE(e.find("campaign.declutter"), std::string::npos) << e;
}

TEST(RealCell, TheTwinCellIsTheDefaultCellPlusItsServers) {
  const CellConfig d = LoadCell(RepoPath("models/cells/default.yaml"));
  const CellConfig t = LoadCell(RepoPath("models/cells/twin.yaml"));
  EXPECT_EQ(ConfigToJson(d.rack), ConfigToJson(t.rack));
  EXPECT_EQ(ConfigToJson(d.robot), ConfigToJson(t.robot));
  EXPECT_EQ(ConfigToJson(d.camera), ConfigToJson(t.camera));
  EXPECT_EQ(ConfigToJson(d.gripper), ConfigToJson(t.gripper));
  EXPECT_EQ(ConfigToJson(d.pick), ConfigToJson(t.pick));
  EXPECT_EQ(d.safety.workspace_min, t.safety.workspace_min);
  EXPECT_EQ(d.safety.workspace_max, t.safety.workspace_max);
  EXPECT_TRUE(d.real.controller.host.empty());  // no default address
  EXPECT_EQ(t.real.controller.host, "127.0.0.1");
  EXPECT_EQ(t.real.gripper.host, "127.0.0.1");
  ASSERT_TRUE(t.real.twin.has_value());
  EXPECT_EQ(t.real.twin->host, "127.0.0.1");
}

TEST(RealArmSafety, LimitsAndWorkspaceAreCheckedAlongTheWholeTrajectory) {
  const Scenario sc = LoadScenario(RepoPath("scenarios/single_box.yaml"), RepoPath("models/cells/twin.yaml"));
  PickCell cell = MakePickCell(sc.cell);
  const Ur10Joints q0 = cell.observe_q;
  Ur10Joints q1 = q0;
  q1[0] += 0.5;
  const JointTrajectory traj = PlanJointMove(q0, q1, TrajectoryLimits{});
  EXPECT_EQ(CheckMotionAgainstCell(traj, cell), "");
  // A joint limit crossed in the middle of the motion.
  PickCell narrow = cell;
  narrow.safety.joint_upper[0] = q0[0] + 0.25;
  const std::string j = CheckMotionAgainstCell(traj, narrow);
  EXPECT_NE(j.find("joint 1"), std::string::npos) << j;
  EXPECT_NE(j.find("safety.joint_lower / joint_upper"), std::string::npos) << j;
  // The flange leaves the workspace box.
  PickCell boxed = cell;
  const Eigen::Vector3d p0 = Ur10Fk(q0, cell.robot.dh).translation();
  boxed.safety.workspace_min = p0 - Eigen::Vector3d::Constant(0.02);
  boxed.safety.workspace_max = p0 + Eigen::Vector3d::Constant(0.02);
  const std::string w = CheckMotionAgainstCell(traj, boxed);
  EXPECT_NE(w.find("outside the cell's workspace box"), std::string::npos) << w;
}

TEST(RealArmSafety, AMotionOutsideTheWorkspaceIsRefusedBeforeAnythingIsSent) {
  const Scenario sc = LoadScenario(RepoPath("scenarios/single_box.yaml"), RepoPath("models/cells/twin.yaml"));
  PickCell cell = MakePickCell(sc.cell);
  UrEmulatorOptions eo;
  eo.initial_q = cell.observe_q;
  UrEmulator emu(eo);
  RealControllerConfig c;
  c.host = "127.0.0.1";
  c.rtde_port = emu.rtde_port();
  c.script_port = emu.secondary_port();
  c.dashboard_port = emu.dashboard_port();
  const Eigen::Vector3d p0 = Ur10Fk(cell.observe_q, cell.robot.dh).translation();
  cell.safety.workspace_min = p0 - Eigen::Vector3d::Constant(0.05);
  cell.safety.workspace_max = p0 + Eigen::Vector3d::Constant(0.05);
  cell.safety.speed_fraction = 0.3;
  RealArm arm(cell, c, std::nullopt, false);
  EXPECT_DOUBLE_EQ(arm.speed_slider(), 0.3);  // the cell's speed fraction is the slider
  Ur10Joints q1 = cell.observe_q;
  q1[0] += 0.6;  // swings the flange far out of the 10 cm box
  const MotionResult r = arm.Execute(PlanJointMove(cell.observe_q, q1, TrajectoryLimits{}), 10.0);
  EXPECT_EQ(r.status, MotionStatus::kStopped);
  EXPECT_EQ(r.cause, StopCause::kSafetyLimit);
  EXPECT_EQ(r.message.rfind("refused before sending", 0), 0u) << r.message;
  EXPECT_NE(OperatorMessage(r).find("REFUSED"), std::string::npos);
  emu.WaitSteps(20);
  const UrEmulatorStatus s = emu.Status();
  EXPECT_EQ(s.servo_steps, 0u);  // the controller never servoed
  EXPECT_LT((s.q - cell.observe_q).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(s.programs_started, 1u);  // the program started once, and that is all
  // A motion inside the box runs.
  Ur10Joints q2 = cell.observe_q;
  q2[5] += 0.2;  // the last wrist joint turns the tool in place
  const MotionResult ok = arm.Execute(PlanJointMove(cell.observe_q, q2, TrajectoryLimits{}), 10.0);
  EXPECT_TRUE(ok.ok()) << ok.message;
  EXPECT_GT(emu.Status().servo_steps, 0u);
}

RgbdFrame Flat(double z, const Eigen::Isometry3d& X_BC) {
  RgbdFrame f;
  f.depth = cv::Mat(480, 640, CV_32FC1, cv::Scalar(static_cast<float>(z)));
  f.rgb = cv::Mat(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  f.X_BC = X_BC;
  return f;
}

TEST(PlaceCheck, EmptyOccupiedHiddenAndOutOfView) {
  const Eigen::Isometry3d X_BC = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d place(0.0, 0.0, 0.6);  // 0.6 m in front of the camera
  EXPECT_EQ(CheckPlaceEmpty(Flat(0.8, X_BC), place).verdict, "empty");      // the bin floor behind it
  EXPECT_EQ(CheckPlaceEmpty(Flat(0.57, X_BC), place).verdict, "occupied");  // a surface at it
  const PlaceCheck hidden = CheckPlaceEmpty(Flat(0.25, X_BC), place);       // the held object in front
  EXPECT_EQ(hidden.verdict, "inconclusive");
  EXPECT_NE(hidden.message.find("hidden"), std::string::npos) << hidden.message;
  EXPECT_EQ(CheckPlaceEmpty(Flat(0.8, X_BC), Eigen::Vector3d(0, 0, -0.5)).verdict, "inconclusive");  // behind
  EXPECT_EQ(CheckPlaceEmpty(Flat(0.8, X_BC), Eigen::Vector3d(2.0, 0, 0.6)).verdict, "inconclusive");  // off image
  RgbdFrame none = Flat(0.8, X_BC);
  none.depth.setTo(std::nanf(""));
  EXPECT_EQ(CheckPlaceEmpty(none, place).verdict, "inconclusive");
}

TEST(FakenectLive, ListsTheNewestFrameAtEveryTickAndDropsOldOnes) {
  ScopedScratchDir dir("fakenect_live");
  FakenectLiveWriter w(dir / "rec", KinectCalibration{}, 0.5);
  EXPECT_FALSE(w.Tick(1.0));  // nothing to list yet
  RgbdFrame f = Flat(1.0, Eigen::Isometry3d::Identity());
  w.SetFrame(f);
  for (int k = 0; k < 5; ++k) EXPECT_TRUE(w.Tick(2.0 + 0.1 * k));
  // INDEX.txt is a pipe: KinectCamera's check leaves its lines to the player.
  EXPECT_TRUE(std::filesystem::is_fifo(dir / "rec" / "INDEX.txt"));
  EXPECT_EQ(ValidateFakenectRecording(dir / "rec").depth_frames, 0u);
  // The lines, as fakenect reads them: d then r per tick, recorded times 1 ms apart, each
  // naming a complete file.
  const int fd = ::open((dir / "rec" / "INDEX.txt").c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(fd, 0);
  std::string text(4096, '\0');
  const ssize_t got = ::read(fd, text.data(), text.size());
  ASSERT_GT(got, 0);
  text.resize(static_cast<std::size_t>(got));
  std::vector<std::string> lines;
  for (std::size_t a = 0, b; (b = text.find('\n', a)) != std::string::npos; a = b + 1) lines.push_back(text.substr(a, b - a));
  ASSERT_EQ(lines.size(), 10u) << text;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    char type = 0;
    double t = 0;
    unsigned ts = 0;
    ASSERT_EQ(std::sscanf(lines[i].c_str(), "%c-%lf-%u", &type, &t, &ts), 3) << lines[i];
    EXPECT_EQ(type, i % 2 == 0 ? 'd' : 'r');
    EXPECT_NEAR(t, 1.0 + 1e-3 * static_cast<double>(i / 2), 1e-6);
    EXPECT_TRUE(std::filesystem::exists(dir / "rec" / lines[i])) << lines[i];
  }
  f.depth.setTo(2.0f);
  w.SetFrame(f);
  EXPECT_TRUE(w.Tick(3.0));  // the first five are older than 0.5 s now: removed
  std::size_t listed = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir / "rec"))
    listed += e.path().filename().string()[0] == 'd';
  EXPECT_EQ(listed, 1u);
  // The newest depth file holds the new frame's depth, converted to raw disparity.
  for (const auto& e : std::filesystem::directory_iterator(dir / "rec")) {
    if (e.path().filename().string()[0] != 'd') continue;
    const cv::Mat raw = ReadFakenectDepth(e.path());
    EXPECT_NEAR(KinectDisparityToDepth(KinectCalibration{}, raw.at<uint16_t>(240, 320)), 2.0, 0.05);
  }
  // A reader far behind gets no new line until it catches up: the backlog is bounded.
  std::size_t listed_now = 0;
  for (int k = 0; k < 40; ++k) listed_now += w.Tick(3.1 + 0.01 * k);
  EXPECT_LE(listed_now, 12u);
  EXPECT_GE(w.skipped(), 28u);
  while (::read(fd, text.data(), text.size()) > 0) {
  }
  EXPECT_TRUE(w.Tick(3.6));  // caught up: listed again
  w.Close();
  EXPECT_FALSE(w.Tick(3.7));
  while (::read(fd, text.data(), text.size()) > 0) {
  }
  ::close(fd);
  EXPECT_THROW(FakenectLiveWriter(dir / "rec"), InputError);  // a live recording needs a new folder
}

}  // namespace
}  // namespace pb
