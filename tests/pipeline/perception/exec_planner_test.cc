// The external planner protocol (exec:COMMAND, pickbench-planner/1): the example planner on a
// synthetic frame, and every way a program can break the protocol (tests/data/exec_planners/
// misbehaving_planner.py), each a PlannerError with the program's message, never a crash, and a
// fresh program for the next plan.
#include <gtest/gtest.h>
#include <signal.h>

#include <fstream>

#include "pipeline/core/check.h"
#include "pipeline/perception/exec_planner.h"
#include "pipeline/perception/planner_registry.h"
#include "tests/pipeline/perception/perception_synthetic_frames.h"
#include "tests/test_data.h"

namespace pb {
namespace {

// Debian's interpreter (python3-numpy, tools/setup), not one a user put first in PATH.
const std::string kPython = "/usr/bin/python3 ";

std::string Misbehaving(const std::string& mode) {
  return kPython + testing::RepoPath("tests/data/exec_planners/misbehaving_planner.py").string() + " " + mode;
}

RgbdFrame Frame() {
  testing::SyntheticObject box;
  box.rect = cv::Rect(280, 200, 60, 70);
  box.rgb = cv::Vec3b(200, 40, 40);
  RgbdFrame f = testing::MakeBinScene({box}, 3).frame;
  // The camera 0.8 m in front of the floor, looking along the base's +x (horizontal).
  f.X_BC.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  f.X_BC.translation() = Eigen::Vector3d(0.2, 0.0, 0.5);
  return f;
}

PlanResult PlanWith(const std::string& command, double timeout_s = 5.0) {
  ExecPlannerConfig cfg;
  cfg.command = command;
  cfg.timeout_s = timeout_s;
  cfg.start_timeout_s = timeout_s;
  ExecPlanner planner(cfg);
  std::mt19937_64 rng(1);
  return planner.Plan(Frame(), "red_box", GripperSpec{}, rng);
}

// The PlannerError message of a plan with `command` (fails the test when there is none).
std::string ErrorOf(const std::string& command, double timeout_s = 5.0) {
  try {
    PlanWith(command, timeout_s);
  } catch (const PlannerError& e) {
    return e.what();
  }
  ADD_FAILURE() << command << ": no PlannerError";
  return "";
}

TEST(ExecPlanner, ValidReplyGivesTheHandleAndReusesTheProgram) {
  const PlanResult r = PlanWith(Misbehaving("ok"));
  ASSERT_EQ(r.handles.size(), 1u);
  EXPECT_NEAR(r.handles[0].width, 0.05, 1e-12);
  EXPECT_NEAR((r.handles[0].position() - Eigen::Vector3d(0.5, 0, 0.4)).norm(), 0, 1e-12);
  EXPECT_NEAR(r.handles[0].approach().x(), 1.0, 1e-12);
  EXPECT_EQ(r.handles[0].shape, Shape::kBox);
  EXPECT_EQ(r.handles[0].planner, "exec:" + Misbehaving("ok"));
  EXPECT_EQ(r.handles[0].target, "red_box");
  const auto process = ExecPlanner::ProcessFor(Misbehaving("ok"));
  ASSERT_TRUE(process);
  const pid_t pid = process->pid();
  EXPECT_EQ(process->requests(), 1);
  PlanWith(Misbehaving("ok"));  // a new planner object, the same program
  EXPECT_EQ(ExecPlanner::ProcessFor(Misbehaving("ok"))->pid(), pid);
  EXPECT_EQ(ExecPlanner::ProcessFor(Misbehaving("ok"))->requests(), 2);
}

TEST(ExecPlanner, RequestNamesTheFrameFilesTargetAndGripper) {
  const auto dir = testing::ScratchDir("exec_request");
  const nlohmann::json j = ExecRequest(4, dir, Frame(), "red_box", GripperSpec{}, 99);
  EXPECT_EQ(j["protocol"], kExecProtocol);
  EXPECT_EQ(j["id"], 4);
  EXPECT_EQ(j["rgb"], (dir / "rgb.png").string());
  EXPECT_EQ(j["depth"], (dir / "depth.png").string());
  EXPECT_EQ(j["camera_info"], (dir / "camera_info.yaml").string());
  EXPECT_EQ(j["target"], "red_box");
  EXPECT_EQ(j["seed"], 99u);
  EXPECT_DOUBLE_EQ(j["gripper"]["max_opening"].get<double>(), GripperSpec{}.max_opening);
  EXPECT_DOUBLE_EQ(j["X_BC"][0][2].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(j["X_BC"][2][3].get<double>(), 0.5);
}

TEST(ExecPlanner, ErrorReplyCarriesThePlannersMessage) {
  const std::string m = ErrorOf(Misbehaving("error"));
  EXPECT_NE(m.find("reported an error: no model for target red_box"), std::string::npos) << m;
  // An error reply is a well-formed answer: the program keeps running.
  EXPECT_TRUE(ExecPlanner::ProcessFor(Misbehaving("error")));
}

TEST(ExecPlanner, TimeoutKillsTheProgramAndTheNextPlanStartsAFreshOne) {
  const std::string m = ErrorOf(Misbehaving("hang"), 0.5);
  EXPECT_NE(m.find("no reply within"), std::string::npos) << m;
  EXPECT_FALSE(ExecPlanner::ProcessFor(Misbehaving("hang")));
  // hang_then_ok hangs on the first request of each program only.
  EXPECT_NE(ErrorOf(Misbehaving("hang_then_ok"), 0.5).find("no reply within"), std::string::npos);
  const std::string cmd = "NO_HANG=1 " + Misbehaving("hang_then_ok");
  EXPECT_EQ(PlanWith(cmd).handles.size(), 1u);
}

TEST(ExecPlanner, CrashNamesTheSignalAndTheStderr) {
  const std::string m = ErrorOf(Misbehaving("crash"));
  EXPECT_NE(m.find("killed by signal " + std::to_string(SIGABRT)), std::string::npos) << m;
  EXPECT_NE(m.find("simulated failure on request 1"), std::string::npos) << m;
  const std::string e = ErrorOf(Misbehaving("exit"));
  EXPECT_NE(e.find("exited with status 1"), std::string::npos) << e;
  EXPECT_NE(e.find("giving up"), std::string::npos) << e;
  const std::string s = ErrorOf(Misbehaving("silent_exit"));
  EXPECT_NE(s.find("exited with status 3"), std::string::npos) << s;
  const std::string missing = ErrorOf("/nonexistent/planner --flag");
  EXPECT_NE(missing.find("exited with status 127"), std::string::npos) << missing;
  EXPECT_NE(missing.find("not found"), std::string::npos) << missing;
}

TEST(ExecPlanner, CrashOnOneRequestDoesNotStopTheNext) {
  const std::string cmd = Misbehaving("crash_every_other");
  EXPECT_EQ(PlanWith(cmd).handles.size(), 1u);
  EXPECT_NE(ErrorOf(cmd).find("killed by signal"), std::string::npos);
  EXPECT_EQ(PlanWith(cmd).handles.size(), 1u);  // a fresh program, its first request
}

TEST(ExecPlanner, MalformedAndOutOfRangeReplies) {
  EXPECT_NE(ErrorOf(Misbehaving("garbage")).find("malformed reply: not JSON"), std::string::npos);
  EXPECT_FALSE(ExecPlanner::ProcessFor(Misbehaving("garbage")));  // out of step: replaced
  EXPECT_NE(ErrorOf(Misbehaving("wrong_id")).find("answers another request"), std::string::npos);
  const std::string w = ErrorOf(Misbehaving("out_of_range"));
  EXPECT_NE(w.find("reply out of range: handles[0].width: 0.5"), std::string::npos) << w;
  EXPECT_NE(ErrorOf(Misbehaving("parallel")).find("parallel to the approach"), std::string::npos);
  const std::string k = ErrorOf(Misbehaving("unknown_key"));
  EXPECT_NE(k.find("unknown key 'grip_force'"), std::string::npos) << k;
}

TEST(ExecPlanner, ReplyLineLimit) {
  ExecPlannerConfig cfg;
  cfg.command = Misbehaving("long_line");
  cfg.max_reply_bytes = 100000;
  ExecPlanner planner(cfg);
  std::mt19937_64 rng(1);
  try {
    planner.Plan(Frame(), "red_box", GripperSpec{}, rng);
    FAIL() << "no error";
  } catch (const PlannerError& e) {
    EXPECT_NE(std::string(e.what()).find("longer than 100000 bytes"), std::string::npos) << e.what();
  }
}

TEST(ExecPlanner, ParseChecksEveryField) {
  const GripperSpec g;
  const ExecPlannerConfig cfg;
  auto err = [&](const std::string& line) {
    try {
      ParseExecReply(line, 1, "t", g, "exec:x", cfg);
    } catch (const PlannerError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string h = R"("position":[0.5,0,0.4],"approach":[1,0,0],"closing":[0,1,0],"width":0.05,"score":1)";
  EXPECT_EQ(ParseExecReply(R"({"id":1,"handles":[{)" + h + "}]}", 1, "t", g, "exec:x", cfg).handles.size(), 1u);
  const PlanResult none = ParseExecReply(R"({"id":1,"handles":[],"detected":false})", 1, "t", g, "exec:x", cfg);
  EXPECT_FALSE(none.target_detected);
  EXPECT_FALSE(none.reason.empty());
  EXPECT_NE(err(R"([1,2])").find("expected a JSON object"), std::string::npos);
  EXPECT_NE(err(R"({"handles":[]})").find("id: missing"), std::string::npos);
  EXPECT_NE(err(R"({"id":1})").find("handles: missing"), std::string::npos);
  EXPECT_NE(err(R"({"id":1,"handles":[{"approach":[1,0,0]}]})").find("position: missing"), std::string::npos);
  EXPECT_NE(err(R"({"id":1,"handles":[{)" + h + R"(,"shape":"torus"}]})").find("'torus'"), std::string::npos);
  EXPECT_NE(err(R"({"id":1,"handles":[{"position":[50,0,0],"approach":[1,0,0],"closing":[0,1,0],"width":0.05,"score":1}]})")
                .find("from the robot base"),
            std::string::npos);
  EXPECT_NE(err(R"({"id":1,"handles":[{"position":[0.5,0,0],"approach":[0,0,0],"closing":[0,1,0],"width":0.05,"score":1}]})")
                .find("approach: zero vector"),
            std::string::npos);
  EXPECT_NE(err(R"({"id":1,"handles":[{"position":[0.5,0,0],"approach":[1,0,0],"closing":[0,1,0],"width":"wide","score":1}]})")
                .find("width: expected a number"),
            std::string::npos);
  EXPECT_NE(err(R"({"id":1,"detected":false,"handles":[{)" + h + "}]}").find("detected is false"), std::string::npos);
  EXPECT_NE(err(R"({"id":1,"handles":"none"})").find("not an array"), std::string::npos);
}

TEST(ExecPlanner, RegistryNamesAndExamplePlanner) {
  EXPECT_NO_THROW(CheckPlannerName("exec:python3 my_planner.py", false));
  EXPECT_THROW(CheckPlannerName("exec:", false), InputError);
  PlannerContext ctx;
  ctx.detector = "histogram";
  const std::string example =
      kPython + testing::RepoPath("examples/exec_planner/nearest_blob_planner.py").string();
  const auto planner = MakePlanner("exec:" + example, ctx);
  EXPECT_EQ(planner->name(), "exec:" + example);
  // The example finds the block (the nearest region in the middle of the image): its handle
  // spans the block's 60 px across the closing axis at 0.72 m (= 82 mm at f = 525 px), give or
  // take a pixel's width, with the approach along the view.
  std::mt19937_64 rng(1);
  const PlanResult r = planner->Plan(Frame(), "red_box", GripperSpec{}, rng);
  ASSERT_EQ(r.handles.size(), 1u) << r.reason;
  const GraspHandle& g = r.handles[0];
  EXPECT_NEAR(g.approach().x(), 1.0, 1e-9);
  EXPECT_NEAR(std::abs(g.closing().y()), 1.0, 1e-9);
  EXPECT_GT(g.width, 0.06);
  EXPECT_LT(g.width, GripperSpec{}.max_opening);
  EXPECT_GT(r.stage_seconds.size(), 0u);
}

}  // namespace
}  // namespace pb
