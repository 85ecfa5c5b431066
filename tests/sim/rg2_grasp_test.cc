// The arm and gripper models: models/ur10.xml follows the DH table and its servos track;
// models/rg2.xml matches the closed-form geometry of sim/rg2_model.h, and the simulated RG2
// lifts and holds objects without slip or jitter.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>
#include <tinyxml2.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "pipeline/core/check.h"
#include "sim/contact_material.h"
#include "sim/rg2_model.h"
#include "tests/test_data.h"

namespace pb {
namespace {

// --- MuJoCo plumbing -------------------------------------------------------------------

void FailOnWarning(const char* msg) { ADD_FAILURE() << "MuJoCo warning: " << msg; }
void FailOnError(const char* msg) {
  ADD_FAILURE() << "MuJoCo error: " << msg;
  throw std::runtime_error(msg);
}

// Every test here fails on any MuJoCo warning (mju_user_warning) or error.
class MujocoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    old_warning_ = mju_user_warning;
    old_error_ = mju_user_error;
    mju_user_warning = FailOnWarning;
    mju_user_error = FailOnError;
  }
  void TearDown() override {
    mju_user_warning = old_warning_;
    mju_user_error = old_error_;
  }

 private:
  void (*old_warning_)(const char*) = nullptr;
  void (*old_error_)(const char*) = nullptr;
};

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Loads a file; a compiler message (error or warning) fails the test.
ModelPtr LoadFile(const std::string& path) {
  char error[1000] = "";
  ModelPtr m(mj_loadXML(path.c_str(), nullptr, error, sizeof error));
  EXPECT_TRUE(m) << path << ": " << error;
  EXPECT_STREQ(error, "") << path;
  return m;
}

// Loads MJCF text through MuJoCo's virtual file system.
ModelPtr LoadString(const std::string& xml) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "scene.xml";
  EXPECT_EQ(mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())), 0);
  const int i = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[i], xml.data(), xml.size());
  char error[1000] = "";
  ModelPtr m(mj_loadXML(name, vfs.get(), error, sizeof error));
  mj_deleteVFS(vfs.get());
  EXPECT_TRUE(m) << error << "\n" << xml;
  EXPECT_STREQ(error, "");
  return m;
}

// Splices models/rg2.xml into `scene` the way the scene builder does it: its top body into
// `parent`, its <default>, <asset>, <equality> and <actuator> sections to the top level, its
// <compiler> and <option> dropped (the scene has its own).
void SpliceRg2(tinyxml2::XMLDocument& scene, tinyxml2::XMLElement* parent) {
  tinyxml2::XMLDocument rg2;
  const std::string path = testing::RepoPath("models/rg2.xml").string();
  ASSERT_EQ(rg2.LoadFile(path.c_str()), tinyxml2::XML_SUCCESS) << path;
  for (const tinyxml2::XMLElement* e = rg2.RootElement()->FirstChildElement(); e != nullptr;
       e = e->NextSiblingElement()) {
    const std::string tag = e->Name();
    if (tag == "compiler" || tag == "option" || tag == "size") continue;
    if (tag == "worldbody") {
      for (const tinyxml2::XMLElement* b = e->FirstChildElement(); b != nullptr;
           b = b->NextSiblingElement()) {
        parent->InsertEndChild(b->DeepClone(&scene));
      }
    } else {
      scene.RootElement()->InsertEndChild(e->DeepClone(&scene));
    }
  }
}

std::string Print(const tinyxml2::XMLDocument& doc) {
  tinyxml2::XMLPrinter printer;
  doc.Print(&printer);
  return printer.CStr();
}

// The body element with this name attribute, depth first; nullptr if none.
tinyxml2::XMLElement* FindBody(tinyxml2::XMLElement* e, const std::string& name) {
  for (tinyxml2::XMLElement* c = e->FirstChildElement(); c != nullptr;
       c = c->NextSiblingElement()) {
    const char* n = c->Attribute("name");
    if (std::string(c->Name()) == "body" && n != nullptr && name == n) return c;
    if (tinyxml2::XMLElement* found = FindBody(c, name)) return found;
  }
  return nullptr;
}

// A scene with the RG2 under a body "mount" whose z points down (approach from above), a table
// whose top is z = 0, and `objects` (MJCF body elements). The mount is driven kinematically on
// a vertical slide joint (world z = its qpos) rather than as a mocap body: a mocap body is
// teleported and carries no velocity into the contact solver, so pads on it would slide up
// the object instead of lifting it by friction. A heavy armature keeps contact forces from
// moving the mount between the steps that set its position and velocity.
std::string Rg2Scene(const std::string& objects, double timestep) {
  const std::string head =
      "<mujoco model=\"rg2_test\">\n"
      "  <compiler angle=\"radian\"/>\n"
      "  <option timestep=\"" + std::to_string(timestep) +
      "\" integrator=\"Euler\" cone=\"elliptic\" impratio=\"10\"/>\n"
      "  <worldbody>\n"
      "    <geom name=\"table\" type=\"box\" pos=\"0 0 -0.02\" size=\"0.3 0.3 0.02\"\n"
      "          contype=\"2\" conaffinity=\"3\" rgba=\"0.5 0.4 0.3 1\"/>\n"
      "    <body name=\"mount\" quat=\"0 1 0 0\">\n"
      "      <joint name=\"mount_lift\" type=\"slide\" axis=\"0 0 -1\" armature=\"1000\"/>\n"
      "    </body>\n" +
      objects +
      "  </worldbody>\n"
      "</mujoco>\n";
  tinyxml2::XMLDocument scene;
  EXPECT_EQ(scene.Parse(head.c_str()), tinyxml2::XML_SUCCESS) << head;
  SpliceRg2(scene, FindBody(scene.RootElement(), "mount"));
  return Print(scene);
}

int Id(const mjModel* m, mjtObj type, const char* name) {
  const int id = mj_name2id(m, type, name);
  PB_CHECK(id >= 0, "no object named " << name);
  return id;
}

Eigen::Vector3d Vec(const mjtNum* p) { return Eigen::Vector3d(p[0], p[1], p[2]); }
Eigen::Matrix3d Mat(const mjtNum* r) {
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r);
}

// Gripper-side view of a running RG2 scene: the mount frame G and the pad sites.
struct Rg2Probe {
  explicit Rg2Probe(const mjModel* m)
      : mount_body(Id(m, mjOBJ_BODY, "mount")),
        lift_qpos(m->jnt_qposadr[Id(m, mjOBJ_JOINT, "mount_lift")]),
        lift_dof(m->jnt_dofadr[Id(m, mjOBJ_JOINT, "mount_lift")]),
        left_site(Id(m, mjOBJ_SITE, "rg2_left_pad")),
        right_site(Id(m, mjOBJ_SITE, "rg2_right_pad")) {}
  Eigen::Vector3d p_WG(const mjData* d) const { return Vec(d->xpos + 3 * mount_body); }
  Eigen::Matrix3d R_WG(const mjData* d) const { return Mat(d->xmat + 9 * mount_body); }
  // Pad-site midpoint (the TCP) in G.
  Eigen::Vector3d p_GT(const mjData* d) const {
    const Eigen::Vector3d mid =
        0.5 * (Vec(d->site_xpos + 3 * left_site) + Vec(d->site_xpos + 3 * right_site));
    return R_WG(d).transpose() * (mid - p_WG(d));
  }
  // Distance between the pad faces along G's y.
  double SiteOpening(const mjData* d) const {
    const Eigen::Vector3d delta =
        Vec(d->site_xpos + 3 * left_site) - Vec(d->site_xpos + 3 * right_site);
    return (R_WG(d).transpose() * delta).y();
  }
  // Puts the mount at height z (m) moving at z_rate (m/s).
  void SetMount(mjData* d, double z, double z_rate) const {
    d->qpos[lift_qpos] = z;
    d->qvel[lift_dof] = z_rate;
  }
  int mount_body, lift_qpos, lift_dof, left_site, right_site;
};

// Steps the scene with the gripper controller for `seconds`; the mount follows mount_z(t) (m,
// t from the call), and after_step() runs after each step.
template <typename MountZ, typename AfterStep>
void Simulate(const mjModel* m, mjData* d, Rg2Controller& rg2, const Rg2Probe& probe,
              double seconds, MountZ mount_z, AfterStep after_step) {
  const double dt = m->opt.timestep;
  const int steps = static_cast<int>(std::round(seconds / dt));
  for (int i = 0; i < steps; ++i) {
    const double t = i * dt;
    probe.SetMount(d, mount_z(t), (mount_z(t + dt) - mount_z(t)) / dt);
    rg2.Step(m, d);
    mj_step(m, d);
    after_step();
  }
}
template <typename MountZ>
void Simulate(const mjModel* m, mjData* d, Rg2Controller& rg2, const Rg2Probe& probe,
              double seconds, MountZ mount_z) {
  Simulate(m, d, rg2, probe, seconds, mount_z, [] {});
}

// --- Standalone models -----------------------------------------------------------------

class ArmGripperModels : public MujocoTest {};

TEST_F(ArmGripperModels, Ur10AndRg2LoadStandaloneWithoutWarnings) {
  for (const char* file : {"models/ur10.xml", "models/rg2.xml"}) {
    SCOPED_TRACE(file);
    ModelPtr m = LoadFile(testing::RepoPath(file).string());
    ASSERT_TRUE(m);
    DataPtr d(mj_makeData(m.get()));
    for (int i = 0; i < 500; ++i) mj_step(m.get(), d.get());
    for (int i = 0; i < mjNWARNING; ++i) EXPECT_EQ(d->warning[i].number, 0) << "warning " << i;
  }
  ModelPtr ur10 = LoadFile(testing::RepoPath("models/ur10.xml").string());
  ASSERT_TRUE(ur10);
  for (const char* body : {"ur10_base", "shoulder_link", "upper_arm_link", "forearm_link",
                           "wrist_1_link", "wrist_2_link", "wrist_3_link", "flange"}) {
    EXPECT_GE(mj_name2id(ur10.get(), mjOBJ_BODY, body), 0) << body;
  }
  EXPECT_GE(mj_name2id(ur10.get(), mjOBJ_SITE, "flange_site"), 0);
  EXPECT_EQ(ur10->nu, 6);
  // UR's published link masses (DH parameters article, UR10) and the arm's 28.9 kg in all.
  const std::array<std::pair<const char*, double>, 6> link_mass = {
      {{"shoulder_link", 7.1}, {"upper_arm_link", 12.7}, {"forearm_link", 4.27},
       {"wrist_1_link", 2.0}, {"wrist_2_link", 2.0}, {"wrist_3_link", 0.365}}};
  for (const auto& [body, mass] : link_mass)
    EXPECT_DOUBLE_EQ(ur10->body_mass[Id(ur10.get(), mjOBJ_BODY, body)], mass) << body;
  EXPECT_NEAR(mj_getTotalmass(ur10.get()), 28.9, 1e-9);
  // The RG2 controller refuses a model without the gripper.
  EXPECT_THROW(Rg2Controller{ur10.get()}, InputError);
  ModelPtr rg2 = LoadFile(testing::RepoPath("models/rg2.xml").string());
  ASSERT_TRUE(rg2);
  EXPECT_NO_THROW(Rg2Controller{rg2.get()});
}

// The flange site follows the product of the DH link transforms exactly.
TEST_F(ArmGripperModels, Ur10FlangeFollowsTheDhTable) {
  ModelPtr m = LoadFile(testing::RepoPath("models/ur10.xml").string());
  ASSERT_TRUE(m);
  DataPtr d(mj_makeData(m.get()));
  const double pi = 3.14159265358979323846;
  const std::array<double, 6> dh_d = {0.1273, 0, 0, 0.163941, 0.1157, 0.0922};
  const std::array<double, 6> dh_a = {0, -0.612, -0.5723, 0, 0, 0};
  const std::array<double, 6> dh_alpha = {pi / 2, 0, 0, pi / 2, -pi / 2, 0};
  const int site = Id(m.get(), mjOBJ_SITE, "flange_site");
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> angle(-pi, pi);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Isometry3d X_BF = Eigen::Isometry3d::Identity();
    for (int i = 0; i < 6; ++i) {
      const double q = trial == 0 ? 0.0 : angle(rng);
      d->qpos[m->jnt_qposadr[i]] = q;
      X_BF = X_BF * Eigen::AngleAxisd(q, Eigen::Vector3d::UnitZ()) *
             Eigen::Translation3d(dh_a[i], 0, dh_d[i]) *
             Eigen::AngleAxisd(dh_alpha[i], Eigen::Vector3d::UnitX());
    }
    mj_kinematics(m.get(), d.get());
    EXPECT_LT((Vec(d->site_xpos + 3 * site) - X_BF.translation()).norm(), 1e-9) << trial;
    EXPECT_LT((Mat(d->site_xmat + 9 * site) - X_BF.rotation()).norm(), 1e-9) << trial;
  }
}

// With the feed-forward the model's header asks for (bias + damping * qd_ref + M qdd_ref), the
// position servos hold a pose, track a brisk motion tightly, and stay stiff against a payload
// the feed-forward does not know about.
TEST_F(ArmGripperModels, Ur10ServosTrackWithFeedForward) {
  ModelPtr m = LoadFile(testing::RepoPath("models/ur10.xml").string());
  ASSERT_TRUE(m);
  m->opt.timestep = 0.002;
  DataPtr d(mj_makeData(m.get()));
  const int n = m->nv;
  ASSERT_EQ(n, 6);
  const std::array<double, 6> q0 = {0.3, -1.2, 1.6, -1.9, -1.57, 0.4};
  for (int i = 0; i < n; ++i) d->qpos[i] = q0[i];
  std::vector<mjtNum> qdd(n), mqdd(n);
  // Runs `seconds` along q0 + offset(t), returning the largest joint error.
  const auto run = [&](double seconds, auto offset, auto rate, auto accel) {
    double max_error = 0;
    const double t0 = d->time;
    while (d->time - t0 < seconds) {
      const double t = d->time - t0;
      mj_step1(m.get(), d.get());
      std::fill(qdd.begin(), qdd.end(), accel(t));
      mj_mulM(m.get(), d.get(), mqdd.data(), qdd.data());
      for (int i = 0; i < n; ++i) {
        max_error = std::max(max_error, std::abs(d->qpos[i] - (q0[i] + offset(t))));
        d->ctrl[i] = q0[i] + offset(t);
        d->qfrc_applied[i] = d->qfrc_bias[i] + m->dof_damping[i] * rate(t) + mqdd[i];
      }
      mj_step2(m.get(), d.get());
    }
    return max_error;
  };
  const auto zero = [](double) { return 0.0; };
  const double hold_error = run(1.0, zero, zero, zero);
  // q_ref = q0 + A (1 - cos w t) on every joint: peak 0.9 rad/s and 2.7 rad/s^2.
  const double a = 0.3, w = 3.0;
  const double track_error = run(
      2 * 3.14159265358979 / w, [&](double t) { return a * (1 - std::cos(w * t)); },
      [&](double t) { return a * w * std::sin(w * t); },
      [&](double t) { return a * w * w * std::cos(w * t); });
  run(0.5, zero, zero, zero);
  // 0.5 kg hanging on the flange that the feed-forward ignores.
  const int site = Id(m.get(), mjOBJ_SITE, "flange_site");
  const Eigen::Vector3d p_before = Vec(d->site_xpos + 3 * site);
  d->xfrc_applied[6 * Id(m.get(), mjOBJ_BODY, "wrist_3_link") + 2] = -0.5 * 9.81;
  run(1.0, zero, zero, zero);
  const double sag = (Vec(d->site_xpos + 3 * site) - p_before).norm();
  std::printf("[ur10] max joint error: holding %.2e rad, tracking 0.9 rad/s %.2e rad; "
              "flange sag under an unmodelled 0.5 kg %.3f mm\n",
              hold_error, track_error, sag * 1e3);
  EXPECT_LT(hold_error, 1e-4);
  EXPECT_LT(track_error, 2e-3);
  EXPECT_LT(sag, 0.001);
  for (int i = 0; i < mjNWARNING; ++i) EXPECT_EQ(d->warning[i].number, 0) << "warning " << i;
}

// The gripper spliced into the arm's flange: the files merge without name clashes, the TCP
// lies Rg2TcpDepth along the flange's z, robot parts never touch each other whatever the pose
// (the collision bits), only the world; and the arm holds a pose while the gripper moves.
TEST_F(ArmGripperModels, Ur10WithRg2MergesAndNeverSelfCollides) {
  tinyxml2::XMLDocument doc;
  const std::string path = testing::RepoPath("models/ur10.xml").string();
  ASSERT_EQ(doc.LoadFile(path.c_str()), tinyxml2::XML_SUCCESS);
  tinyxml2::XMLElement* flange = FindBody(doc.RootElement(), "flange");
  ASSERT_NE(flange, nullptr);
  SpliceRg2(doc, flange);
  tinyxml2::XMLElement* floor = doc.NewElement("geom");
  floor->SetAttribute("name", "floor");
  floor->SetAttribute("type", "plane");
  floor->SetAttribute("size", "3 3 0.1");
  floor->SetAttribute("pos", "0 0 -0.3");
  floor->SetAttribute("contype", 2);
  floor->SetAttribute("conaffinity", 3);
  doc.RootElement()->FirstChildElement("worldbody")->InsertFirstChild(floor);
  ModelPtr m = LoadString(Print(doc));
  ASSERT_TRUE(m);
  DataPtr d(mj_makeData(m.get()));
  const int floor_id = Id(m.get(), mjOBJ_GEOM, "floor");
  const int flange_site = Id(m.get(), mjOBJ_SITE, "flange_site");
  const int left = Id(m.get(), mjOBJ_SITE, "rg2_left_pad");
  const int right = Id(m.get(), mjOBJ_SITE, "rg2_right_pad");

  mj_forward(m.get(), d.get());
  const Eigen::Vector3d mid = 0.5 * (Vec(d->site_xpos + 3 * left) + Vec(d->site_xpos + 3 * right));
  const Eigen::Vector3d p_FT = Mat(d->site_xmat + 9 * flange_site).transpose() *
                               (mid - Vec(d->site_xpos + 3 * flange_site));
  EXPECT_LT((p_FT - Eigen::Vector3d(0, 0, Rg2TcpDepth(0.055))).norm(), 1e-9);

  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> angle(-3.14159, 3.14159);
  int floor_contacts = 0;
  for (int trial = 0; trial < 300; ++trial) {
    for (int i = 0; i < 6; ++i) d->qpos[i] = angle(rng);
    mj_forward(m.get(), d.get());
    for (int k = 0; k < d->ncon; ++k) {
      const bool with_floor = d->contact[k].geom1 == floor_id || d->contact[k].geom2 == floor_id;
      EXPECT_TRUE(with_floor) << mj_id2name(m.get(), mjOBJ_GEOM, d->contact[k].geom1) << " - "
                              << mj_id2name(m.get(), mjOBJ_GEOM, d->contact[k].geom2);
      floor_contacts += with_floor;
    }
  }
  EXPECT_GT(floor_contacts, 0) << "the robot should touch the world";

  // Hold a pose (gravity feed-forward on the arm) while the gripper opens.
  mj_resetData(m.get(), d.get());
  const std::array<double, 6> q0 = {0.3, -1.2, 1.6, -1.9, -1.57, 0.4};
  for (int i = 0; i < 6; ++i) d->qpos[i] = d->ctrl[i] = q0[i];
  Rg2Controller rg2(m.get());
  rg2.Command(0.08, 20);
  double error = 0;
  while (d->time < 1.0) {
    mj_step1(m.get(), d.get());
    for (int i = 0; i < 6; ++i) d->qfrc_applied[i] = d->qfrc_bias[i];
    rg2.Step(m.get(), d.get());
    mj_step2(m.get(), d.get());
    for (int i = 0; i < 6; ++i) error = std::max(error, std::abs(d->qpos[i] - q0[i]));
  }
  std::printf("[ur10 + rg2] max joint error holding a pose while the gripper moves: %.2e rad\n",
              error);
  EXPECT_LT(error, 1e-3);
  EXPECT_NEAR(rg2.Opening(d.get()), 0.08, 0.001);
  EXPECT_FALSE(rg2.Busy());
}

// --- RG2 geometry ------------------------------------------------------------------------

class Rg2Gripper : public MujocoTest {};

TEST_F(Rg2Gripper, ClosedFormGeometry) {
  EXPECT_NEAR(Rg2OpeningFromAngle(-kRg2MaxHingeAngle), 0.0, 1e-12);
  EXPECT_NEAR(Rg2OpeningFromAngle(kRg2MaxHingeAngle), kRg2MaxOpening, 1e-12);
  for (double o : {0.0, 0.01, 0.055, 0.08, 0.11}) {
    EXPECT_NEAR(Rg2OpeningFromAngle(Rg2AngleFromOpening(o)), o, 1e-12);
  }
  EXPECT_NEAR(Rg2TcpDepth(0.055), kRg2PivotDepth + kRg2LinkLength + kRg2PadBelowLinkEnd, 1e-12);
  EXPECT_NEAR(Rg2TcpDepth(0.0), Rg2TcpDepth(kRg2MaxOpening), 1e-12);
  EXPECT_LT(Rg2TcpDepth(0.0), Rg2TcpDepth(0.055) - 0.007);  // the arc: 7.4 mm of depth
  EXPECT_THROW(Rg2TcpDepth(0.12), CheckError);
  EXPECT_THROW(Rg2AngleFromOpening(-0.01), CheckError);
}

// Full stroke in simulation, the closed-form TCP depth against the pad sites, and no grip
// detected when closing on nothing.
TEST_F(Rg2Gripper, StrokeAndTcpDepthMatchTheModel) {
  ModelPtr m = LoadString(Rg2Scene("", 0.002));
  ASSERT_TRUE(m);
  DataPtr d(mj_makeData(m.get()));
  Rg2Controller rg2(m.get());
  const Rg2Probe probe(m.get());
  const auto still = [](double) { return 0.5; };

  rg2.Command(kRg2MaxOpening, 20);
  Simulate(m.get(), d.get(), rg2, probe, 1.5, still);
  std::printf("[rg2] fully open: %.3f mm between the pad sites\n",
              probe.SiteOpening(d.get()) * 1e3);
  EXPECT_FALSE(rg2.Busy());
  EXPECT_NEAR(probe.SiteOpening(d.get()), 0.110, 0.001);
  EXPECT_NEAR(rg2.Opening(d.get()), 0.110, 0.001);

  rg2.Command(0.0, 20);
  Simulate(m.get(), d.get(), rg2, probe, 0.05, still);
  EXPECT_TRUE(rg2.Busy());
  Simulate(m.get(), d.get(), rg2, probe, 1.5, still);
  std::printf("[rg2] closed on nothing: %.3f mm between the pad sites, grip detected %d\n",
              probe.SiteOpening(d.get()) * 1e3, rg2.GripDetected());
  EXPECT_NEAR(probe.SiteOpening(d.get()), 0.0, 0.001);
  EXPECT_FALSE(rg2.GripDetected()) << "closed on nothing";
  EXPECT_FALSE(rg2.Busy());

  for (double opening : {0.02, 0.055, 0.09}) {
    rg2.Command(opening, 20);
    Simulate(m.get(), d.get(), rg2, probe, 1.0, still);
    const double site_opening = probe.SiteOpening(d.get());
    const Eigen::Vector3d p_GT = probe.p_GT(d.get());
    std::printf("[rg2] commanded %.4f m: site opening %.5f, joint opening %.5f, TCP depth %.5f "
                "(closed form %.5f)\n",
                opening, site_opening, rg2.Opening(d.get()), p_GT.z(), Rg2TcpDepth(site_opening));
    EXPECT_NEAR(site_opening, opening, 0.001);
    EXPECT_NEAR(rg2.Opening(d.get()), site_opening, 0.0005);
    EXPECT_NEAR(p_GT.z(), Rg2TcpDepth(site_opening), 0.001);
    EXPECT_NEAR(p_GT.x(), 0.0, 0.0005);
    EXPECT_NEAR(p_GT.y(), 0.0, 0.0005);
    EXPECT_FALSE(rg2.GripDetected());
    EXPECT_FALSE(rg2.Busy());
  }
}

// --- RG2 grasps ----------------------------------------------------------------------------

struct GraspCase {
  const char* name;
  const char* geom;   // MJCF geom attributes of the object (type, size, mass)
  double width;       // m, across the grasp (G's y)
  double height;      // m
  double force;       // N, commanded grip force
  double timestep;    // s
};

struct GraspResult {
  bool grip_detected = false;
  double grip_time = 0;          // s from the close command
  double opening = 0;            // m, at rest after the grip (from the hinge angles)
  double site_opening = 0;       // m, at rest after the grip (pad sites)
  double slip_hold = 0;          // m, max object motion in G during the 2 s hold
  double slip_total = 0;         // m, max object motion in G from the grip to the end
  double jitter_rms = 0;         // m/s, RMS object speed in G during the hold
  double rise = 0;               // m, object rise
  double mount_rise = 0;         // m, gripper rise
  double pad_force = 0;          // N, mean normal force per pad during the hold
  double tilt_deg = 0;           // object rotation during the hold
  double creep = 0;              // m/s, object drift in G over the last second of the hold
  bool grip_at_end = false;      // GripDetected() at the end of the hold
};

GraspResult Grasp(const GraspCase& c) {
  const std::string object = std::string("    <body name=\"object\" pos=\"0 0 ") +
                             std::to_string(c.height / 2 + 1e-4) +
                             "\">\n      <freejoint/>\n      <geom name=\"object_geom\" " + c.geom +
                             " contype=\"2\" conaffinity=\"3\" rgba=\"0.2 0.6 0.9 1\"/>\n"
                             "    </body>\n";
  ModelPtr m = LoadString(Rg2Scene(object, c.timestep));
  PB_CHECK(m, "scene did not load");
  DataPtr d(mj_makeData(m.get()));
  Rg2Controller rg2(m.get());
  const Rg2Probe probe(m.get());
  const int body = Id(m.get(), mjOBJ_BODY, "object");
  const int object_geom = Id(m.get(), mjOBJ_GEOM, "object_geom");
  const int left_pad = Id(m.get(), mjOBJ_GEOM, "rg2_left_pad_col");
  const int right_pad = Id(m.get(), mjOBJ_GEOM, "rg2_right_pad_col");
  const double dt = m->opt.timestep;

  // Pads centred 2 cm below the object's top once closed on it.
  const double z_grasp = c.height - 0.02 + Rg2TcpDepth(c.width);
  const double z_pre = z_grasp + 0.10;
  GraspResult r;

  rg2.Command(kRg2MaxOpening, c.force);
  Simulate(m.get(), d.get(), rg2, probe, 0.6, [&](double) { return z_pre; });
  Simulate(m.get(), d.get(), rg2, probe, 1.0, [&](double t) { return z_pre - 0.10 * t; });
  const double object_z0 = d->xpos[3 * body + 2];

  rg2.Command(0.0, c.force);
  const double t_close = d->time;
  while (!rg2.GripDetected() && d->time - t_close < 2.0) {
    Simulate(m.get(), d.get(), rg2, probe, dt, [&](double) { return z_grasp; });
  }
  r.grip_detected = rg2.GripDetected();
  r.grip_time = d->time - t_close;
  Simulate(m.get(), d.get(), rg2, probe, 0.3, [&](double) { return z_grasp; });
  r.opening = rg2.Opening(d.get());
  r.site_opening = probe.SiteOpening(d.get());

  // Object position and orientation in G.
  const auto p_GO = [&] {
    return Eigen::Vector3d(probe.R_WG(d.get()).transpose() *
                           (Vec(d->xpos + 3 * body) - probe.p_WG(d.get())));
  };
  const auto R_GO = [&] {
    return Eigen::Matrix3d(probe.R_WG(d.get()).transpose() * Mat(d->xmat + 9 * body));
  };
  const Eigen::Vector3d p_grip = p_GO();
  const double mount_z0 = probe.p_WG(d.get()).z();

  // Lift 0.15 m at 0.1 m/s, starting and stopping at 2 m/s^2 as an arm would (an instant stop
  // shows up as a one-step 50 mm/s blip in the relative speed, not as jitter).
  const double lift = 0.15, speed = 0.10, accel = 2.0;
  const double ramp = speed / accel, lift_time = lift / speed + ramp;
  const auto lift_z = [&](double t) {
    t = std::clamp(t, 0.0, lift_time);
    if (t < ramp) return z_grasp + 0.5 * accel * t * t;
    if (t < lift_time - ramp) return z_grasp + 0.5 * accel * ramp * ramp + speed * (t - ramp);
    return z_grasp + lift - 0.5 * accel * (lift_time - t) * (lift_time - t);
  };
  Simulate(m.get(), d.get(), rg2, probe, lift_time, lift_z,
           [&] { r.slip_total = std::max(r.slip_total, (p_GO() - p_grip).norm()); });

  // Hold 2 s.
  const Eigen::Vector3d p_hold = p_GO();
  const Eigen::Matrix3d R_hold = R_GO();
  const double z_top = z_grasp + lift;
  double speed2 = 0, force_sum = 0;
  const int hold_steps = static_cast<int>(std::round(2.0 / dt));
  Eigen::Vector3d p_prev = p_hold, p_mid = p_hold;
  int hold_step = 0;
  Simulate(m.get(), d.get(), rg2, probe, 2.0, [&](double) { return z_top; }, [&] {
    const Eigen::Vector3d p = p_GO();
    r.slip_hold = std::max(r.slip_hold, (p - p_hold).norm());
    r.slip_total = std::max(r.slip_total, (p - p_grip).norm());
    speed2 += ((p - p_prev) / dt).squaredNorm();
    p_prev = p;
    if (++hold_step == hold_steps / 2) p_mid = p;
    for (int k = 0; k < d->ncon; ++k) {
      const mjContact& con = d->contact[k];
      const bool pad = con.geom1 == left_pad || con.geom1 == right_pad ||
                       con.geom2 == left_pad || con.geom2 == right_pad;
      if (!pad || (con.geom1 != object_geom && con.geom2 != object_geom)) continue;
      mjtNum f[6];
      mj_contactForce(m.get(), d.get(), k, f);
      force_sum += f[0];
    }
  });
  r.jitter_rms = std::sqrt(speed2 / hold_steps);
  r.creep = (p_GO() - p_mid).norm() / 1.0;
  r.grip_at_end = rg2.GripDetected();
  r.pad_force = force_sum / hold_steps / 2;
  const Eigen::AngleAxisd turn(R_hold.transpose() * R_GO());
  r.tilt_deg = turn.angle() * 180 / 3.14159265358979323846;
  r.rise = d->xpos[3 * body + 2] - object_z0;
  r.mount_rise = probe.p_WG(d.get()).z() - mount_z0;
  for (int i = 0; i < mjNWARNING; ++i) EXPECT_EQ(d->warning[i].number, 0) << "warning " << i;
  return r;
}

class Rg2Grasp : public MujocoTest, public ::testing::WithParamInterface<GraspCase> {};

TEST_P(Rg2Grasp, LiftsAndHoldsWithoutSlip) {
  const GraspCase& c = GetParam();
  const GraspResult r = Grasp(c);
  std::printf("[rg2 grasp] %-14s %4.0f N dt %.0f ms: grip %d after %.3f s, opening %.2f mm "
              "(sites %.2f, width %.1f), slip hold %.3f mm, total %.3f mm, jitter %.3f mm/s, "
              "creep %.3f mm/s, rise %.2f / %.2f mm, pad force %.1f N, tilt %.4f deg\n",
              c.name, c.force, c.timestep * 1e3, r.grip_detected, r.grip_time, r.opening * 1e3,
              r.site_opening * 1e3, c.width * 1e3, r.slip_hold * 1e3, r.slip_total * 1e3,
              r.jitter_rms * 1e3, r.creep * 1e3, r.rise * 1e3, r.mount_rise * 1e3, r.pad_force,
              r.tilt_deg);
  EXPECT_TRUE(r.grip_detected);
  EXPECT_TRUE(r.grip_at_end);
  EXPECT_NEAR(r.opening, c.width, 0.002);
  EXPECT_NEAR(r.site_opening, c.width, 0.002);
  EXPECT_NEAR(r.mount_rise, 0.15, 1e-6);
  EXPECT_NEAR(r.rise, r.mount_rise, 0.005);
  EXPECT_LT(r.slip_hold, 0.003);
  EXPECT_LT(r.slip_total, 0.005);
  EXPECT_LT(r.jitter_rms, 0.005);
  EXPECT_NEAR(r.pad_force, c.force, 0.1 * c.force);
}

// Each case within the RG2's friction limit (mu 0.245 from the datasheet, see
// sim/contact_material.h) with a margin: 0.5 kg at 20 N uses 50 % of it, 0.2 kg at 5 N 80 %.
INSTANTIATE_TEST_SUITE_P(
    Objects, Rg2Grasp,
    ::testing::Values(
        GraspCase{"box_500g", "type=\"box\" size=\"0.03 0.03 0.05\" mass=\"0.5\"", 0.06, 0.10,
                  20, 0.002},
        // 5 N holds at most 2 x 5 N x 0.245 = 2.45 N (0.25 kg): a 150 g box, not 500 g.
        GraspCase{"box_150g", "type=\"box\" size=\"0.03 0.03 0.05\" mass=\"0.15\"", 0.06, 0.10,
                  5, 0.002},
        GraspCase{"box_500g_1ms", "type=\"box\" size=\"0.03 0.03 0.05\" mass=\"0.5\"", 0.06,
                  0.10, 20, 0.001},
        GraspCase{"box_50g", "type=\"box\" size=\"0.02 0.02 0.03\" mass=\"0.05\"", 0.04, 0.06,
                  20, 0.002},
        GraspCase{"box_50g", "type=\"box\" size=\"0.02 0.02 0.03\" mass=\"0.05\"", 0.04, 0.06,
                  5, 0.002},
        GraspCase{"cylinder_200g", "type=\"cylinder\" size=\"0.03 0.05\" mass=\"0.2\"", 0.06,
                  0.10, 20, 0.002},
        GraspCase{"cylinder_200g", "type=\"cylinder\" size=\"0.03 0.05\" mass=\"0.2\"", 0.06,
                  0.10, 5, 0.002}),
    [](const ::testing::TestParamInfo<GraspCase>& info) {
      return std::string(info.param.name) + "_" +
             std::to_string(static_cast<int>(info.param.force)) + "N";
    });

// The friction is real: 2 x 3 N x 0.245 cannot carry a 2 kg box, which slides out of the pads,
// and the gripper then reports no grip.
TEST_F(Rg2Gripper, TooWeakGripLosesAHeavyBox) {
  const GraspResult r =
      Grasp({"box_2kg", "type=\"box\" size=\"0.03 0.03 0.05\" mass=\"2\"", 0.06, 0.10, 3, 0.002});
  std::printf("[rg2 grasp] box_2kg 3 N: grip %d, rise %.1f mm of %.1f, grip at end %d\n",
              r.grip_detected, r.rise * 1e3, r.mount_rise * 1e3, r.grip_at_end);
  EXPECT_TRUE(r.grip_detected);
  EXPECT_LT(r.rise, 0.05);
  EXPECT_FALSE(r.grip_at_end);
}


// --- Slip load ------------------------------------------------------------------------------

struct SlipResult {
  double slip_load = 0;   // N, total load along the approach axis (weight + pull) at slip
  double pad_force = 0;   // N, mean normal force per pad over the ramp before the slip
  double friction = 0;    // the sliding coefficient MuJoCo used on the pad contacts
  double creep = 0;       // m, object motion in G from the start of the ramp to the slip
  bool slipped = false;
};

// Gross slip: the object moves in the gripper faster than this. MuJoCo's friction is soft, so
// below the friction limit a loaded object creeps (measured: about 0.01 mm/s per newton of load
// at 40 N, 0.5 mm/s just below the limit); beyond it the object accelerates at the excess load
// over its mass and passes 10 mm/s within a few milliseconds.
constexpr double kSlipSpeed = 0.01;  // m/s

// The explicit pad pairs the scene builder gives an object of pad coefficient mu.
std::string PadPairs(const std::string& geom, double mu) {
  const auto f = PadPairFriction(mu);
  std::string contact = "  <contact>\n";
  for (const char* pad : kRg2PadGeoms) {
    contact += std::string("    <pair geom1=\"") + pad + "\" geom2=\"" + geom + "\" condim=\"" +
               std::to_string(kPadPairCondim) + "\" friction=\"";
    for (int i = 0; i < 5; ++i) {
      if (i) contact += ' ';
      contact += std::to_string(f[i]);
    }
    contact += std::string("\" solref=\"") + kPadPairSolref + "\" solimp=\"" + kPadPairSolimp + "\"/>\n";
  }
  return contact + "  </contact>\n";
}

// Grips a light box (55 mm across, so the fingers stand vertical and the linkage adds no normal
// force), lifts it 3 cm clear of the table and pulls it away from the gripper along the approach
// axis with a load rising at 0.2 F per second until it slips. `contact` is MJCF added at the top
// level (the explicit pad pairs).
SlipResult MeasureSlip(double force, const std::string& contact) {
  const double width = 0.055, height = 0.08, mass = 0.05;
  const std::string object = "    <body name=\"object\" pos=\"0 0 " + std::to_string(height / 2 + 1e-4) +
                             "\">\n      <freejoint/>\n      <geom name=\"object_geom\" type=\"box\" "
                             "size=\"0.02 " + std::to_string(width / 2) + " " + std::to_string(height / 2) +
                             "\" mass=\"" + std::to_string(mass) +
                             "\" contype=\"2\" conaffinity=\"3\"/>\n    </body>\n";
  std::string xml = Rg2Scene(object, 0.002);
  if (!contact.empty()) xml.insert(xml.rfind("</mujoco>"), contact);
  ModelPtr m = LoadString(xml);
  PB_CHECK(m, "scene did not load");
  DataPtr d(mj_makeData(m.get()));
  Rg2Controller rg2(m.get());
  const Rg2Probe probe(m.get());
  const int body = Id(m.get(), mjOBJ_BODY, "object");
  const int object_geom = Id(m.get(), mjOBJ_GEOM, "object_geom");
  const int left_pad = Id(m.get(), mjOBJ_GEOM, "rg2_left_pad_col");
  const int right_pad = Id(m.get(), mjOBJ_GEOM, "rg2_right_pad_col");
  const double dt = m->opt.timestep;
  const double z_grasp = height - 0.03 + Rg2TcpDepth(width);
  SlipResult r;

  rg2.Command(kRg2MaxOpening, force);
  Simulate(m.get(), d.get(), rg2, probe, 0.6, [&](double) { return z_grasp + 0.05; });
  Simulate(m.get(), d.get(), rg2, probe, 0.5, [&](double t) { return z_grasp + 0.05 - 0.1 * t; });
  rg2.Command(0.0, force);
  Simulate(m.get(), d.get(), rg2, probe, 1.0, [&](double) { return z_grasp; });
  Simulate(m.get(), d.get(), rg2, probe, 0.5, [&](double t) { return z_grasp + 0.06 * t; });
  const double z_top = z_grasp + 0.03;
  Simulate(m.get(), d.get(), rg2, probe, 0.3, [&](double) { return z_top; });

  const auto p_GO = [&] {
    return Eigen::Vector3d(probe.R_WG(d.get()).transpose() *
                           (Vec(d->xpos + 3 * body) - probe.p_WG(d.get())));
  };
  const Eigen::Vector3d p0 = p_GO();
  Eigen::Vector3d p_prev = p0;
  const double weight = mass * -m->opt.gravity[2];
  const double rate = 0.2 * force;  // N/s
  double pull = 0, force_sum = 0;
  int samples = 0;
  const double max_load = 2.0 * 2 * force;  // the limit at mu = 2
  const int max_steps = static_cast<int>(std::round(max_load / rate / dt));
  for (int i = 0; i < max_steps && !r.slipped; ++i) {
    pull = rate * i * dt;
    // G's z is world -z here (the mount points down): pulling along the approach axis is down.
    d->xfrc_applied[6 * body + 2] = -pull;
    Simulate(m.get(), d.get(), rg2, probe, dt, [&](double) { return z_top; });
    for (int k = 0; k < d->ncon; ++k) {
      const mjContact& con = d->contact[k];
      const bool pad = con.geom1 == left_pad || con.geom1 == right_pad ||
                       con.geom2 == left_pad || con.geom2 == right_pad;
      if (!pad || (con.geom1 != object_geom && con.geom2 != object_geom)) continue;
      mjtNum f[6];
      mj_contactForce(m.get(), d.get(), k, f);
      force_sum += f[0];
      r.friction = con.friction[0];
    }
    ++samples;
    const Eigen::Vector3d p = p_GO();
    r.creep = (p - p0).norm();
    if ((p - p_prev).norm() / dt > kSlipSpeed) r.slipped = true;
    p_prev = p;
  }
  r.slip_load = weight + pull;
  r.pad_force = force_sum / samples / 2;
  for (int i = 0; i < mjNWARNING; ++i) EXPECT_EQ(d->warning[i].number, 0) << "warning " << i;
  return r;
}

// The slip load is the friction limit mu * 2 * F of the two pads, within 15 %, at 5, 20 and
// 40 N, for the RG2's datasheet coefficient (which every built-in material gets at the pads)
// and for a slippery object whose own coefficient is lower.
TEST_F(Rg2Gripper, SlipLoadMatchesFriction) {
  for (double mu : {Rg2DatasheetFriction(), 0.15}) {
    for (double force : {5.0, 20.0, 40.0}) {
      SCOPED_TRACE(::testing::Message() << "mu " << mu << ", " << force << " N");
      const SlipResult r = MeasureSlip(force, PadPairs("object_geom", mu));
      const double expected = mu * 2 * force;
      std::printf("[rg2 slip] mu %.3f, %4.0f N: slipped %d at %.2f N (%.3f kg; mu 2 F = %.2f N, "
                  "%+.1f %%), pad force %.2f N, contact friction %.3f, creep before %.3f mm\n",
                  mu, force, r.slipped, r.slip_load, r.slip_load / 9.81, expected,
                  100 * (r.slip_load / expected - 1), r.pad_force, r.friction, r.creep * 1e3);
      EXPECT_TRUE(r.slipped);
      EXPECT_NEAR(r.friction, mu, 1e-9) << "the pad contacts did not use the pair's friction";
      EXPECT_NEAR(r.pad_force, force, 0.05 * force);
      EXPECT_NEAR(r.slip_load, expected, 0.15 * expected);
    }
  }
}

}  // namespace
}  // namespace pb
