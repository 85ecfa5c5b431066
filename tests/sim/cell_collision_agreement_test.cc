// The pipeline's cell collision check against MuJoCo on the default scenario: the cell
// geometry read from the scene is the rack, pedestal and floor (nothing else), every
// primitive of the robot model coincides with the MuJoCo collision geom it mirrors, and
// MuJoCo's robot-cell contacts agree with the check. Also prints the time of one check.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <random>
#include <set>

#include "pipeline/robot/cell_collision.h"
#include "pipeline/robot/rg2_geometry.h"
#include "pipeline/robot/ur10_kinematics.h"
#include "pipeline/pick/cell_file.h"
#include "sim/cell_geometry.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

struct Fixture {
  std::shared_ptr<const SimScene> scene;
  std::unique_ptr<SimState> state;
  CellGeometry cell;
  RobotCollisionModel robot;
  int robot_root = -1;
};

// The default scenario, with a tool extension of that length between flange and RG2 when > 0.
Fixture Make(double extension = 0) {
  Fixture f;
  Scenario sc = LoadScenario(testing::RepoPath("scenarios/default.yaml"));
  sc.cell.gripper.extension.length = extension;
  sc.cell.gripper.extension.mass = extension > 0 ? 0.3 : 0.0;
  f.scene = SimScene::Build(sc);
  f.state = std::make_unique<SimState>(f.scene);
  f.cell = CellGeometryFromScene(*f.scene);
  f.robot = RobotCollisionModel::Ur10Rg2(f.scene->X_FC(), {0.1395, 0.019, 0.032}, {0.0, 0.0, -0.034}, extension);
  f.robot_root = f.scene->model()->body_rootid[mj_name2id(f.scene->model(), mjOBJ_BODY, "ur10_base")];
  return f;
}

Isometry3d GeomPose_B(const SimScene& scene, const mjData* d, int g) {
  Isometry3d X_WG = Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    X_WG.translation()[r] = d->geom_xpos[3 * g + r];
    for (int c = 0; c < 3; ++c) X_WG.linear()(r, c) = d->geom_xmat[9 * g + 3 * r + c];
  }
  return scene.X_WB().inverse() * X_WG;
}

// Puts the arm at q and the fingers at the opening (hinges at theta, pads turned back).
void Pose(Fixture& f, const Ur10Joints& q, double opening) {
  const mjModel* m = f.scene->model();
  const double theta = Rg2AngleFromOpening(opening);
  for (const char* j : {"rg2_left_finger_joint", "rg2_right_finger_joint"})
    f.state->data()->qpos[m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, j)]] = theta;
  for (const char* j : {"rg2_left_pad_joint", "rg2_right_pad_joint"})
    f.state->data()->qpos[m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, j)]] = -theta;
  f.state->TeleportArm(q);  // mj_forward
}

TEST(CellCollisionAgreement, CellGeometryIsTheRackPedestalAndFloor) {
  const Fixture f = Make();
  std::set<std::string> names;
  for (const CellBox& b : f.cell.boxes) names.insert(b.name);
  const std::set<std::string> expected = {
      "rack_shelf0", "rack_shelf1", "rack_shelf2", "rack_shelf3", "rack_lip0", "rack_lip1",
      "rack_lip2",   "rack_side0",  "rack_side1",  "rack_back",   "pedestal"};
  EXPECT_EQ(names, expected);
  EXPECT_NEAR(f.cell.floor_z, -f.scene->X_WB().translation().z(), 1e-12);
  // Boxes keep their MuJoCo pose and size; the pedestal cylinder becomes its bounding box.
  const mjModel* m = f.scene->model();
  for (const CellBox& b : f.cell.boxes) {
    const int g = mj_name2id(m, mjOBJ_GEOM, b.name.c_str());
    const Isometry3d X = GeomPose_B(*f.scene, f.state->data(), g);
    EXPECT_NEAR((X.matrix() - b.X_BO.matrix()).norm(), 0, 1e-12) << b.name;
    const mjtNum* s = m->geom_size + 3 * g;
    const Vector3d half = b.name == "pedestal" ? Vector3d(s[0], s[0], s[1]) : Vector3d(s[0], s[1], s[2]);
    EXPECT_EQ(b.half_extents, half) << b.name;
  }
}

// Every robot collision geom of the scene has its primitive in f.robot, in the same place at
// 300 random configurations and openings.
void ExpectPrimitivesCoincideWithMujocoGeoms(Fixture& f) {
  const mjModel* m = f.scene->model();
  // Every robot collision geom but the fixed base has a counterpart.
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->body_rootid[m->geom_bodyid[g]] != f.robot_root) continue;
    if (!m->geom_contype[g] && !m->geom_conaffinity[g]) continue;  // visual
    const std::string name = m->names + m->name_geomadr[g];
    if (name == "ur10_base_col") continue;
    EXPECT_GE(f.robot.PartIndex(name), 0) << name << " has no counterpart";
  }
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-M_PI, M_PI), uo(0, kRg2MaxOpening);
  double worst_pos = 0, worst_rot = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Ur10Joints q;
    for (int j = 0; j < 6; ++j) q[j] = u(rng);
    const double o = uo(rng);
    Pose(f, q, o);
    const auto placed = f.robot.PlaceParts(q, o);
    for (std::size_t i = 0; i < placed.size(); ++i) {
      const std::string& name = f.robot.parts[i].name;
      const int g = mj_name2id(m, mjOBJ_GEOM, name.c_str());
      ASSERT_GE(g, 0) << name;
      const Isometry3d X = GeomPose_B(*f.scene, f.state->data(), g);
      const mjtNum* s = m->geom_size + 3 * g;
      const CollisionPrimitive& p = placed[i];
      switch (p.shape) {
        case CollisionShape::kCapsule:
        case CollisionShape::kCylinder: {
          ASSERT_EQ(m->geom_type[g], p.shape == CollisionShape::kCapsule ? mjGEOM_CAPSULE : mjGEOM_CYLINDER)
              << name;
          const Vector3d axis = X.linear().col(2);
          const Vector3d e0 = X.translation() - s[1] * axis, e1 = X.translation() + s[1] * axis;
          // The shapes are symmetric: MuJoCo's z may run either way along the axis.
          worst_pos = std::max(worst_pos, std::min(std::max((e0 - p.p0).norm(), (e1 - p.p1).norm()),
                                                   std::max((e0 - p.p1).norm(), (e1 - p.p0).norm())));
          EXPECT_NEAR(p.radius, s[0], 1e-12) << name;
          EXPECT_NEAR((p.p1 - p.p0).norm() / 2, s[1], 1e-9) << name;
          break;
        }
        case CollisionShape::kBox:
          ASSERT_EQ(m->geom_type[g], mjGEOM_BOX) << name;
          worst_pos = std::max(worst_pos, (X.translation() - p.X_AP.translation()).norm());
          worst_rot = std::max(worst_rot, (X.linear() - p.X_AP.linear()).norm());
          EXPECT_NEAR((p.half_extents - Vector3d(s[0], s[1], s[2])).norm(), 0, 1e-12) << name;
          break;
      }
    }
  }
  EXPECT_LT(worst_pos, 1e-6);
  EXPECT_LT(worst_rot, 1e-6);
  std::printf("robot model vs MuJoCo geoms, 300 configurations: worst position %.2e m, "
              "worst rotation %.2e\n", worst_pos, worst_rot);
}

TEST(CellCollisionAgreement, RobotPrimitivesCoincideWithMujocoGeoms) {
  Fixture f = Make();
  EXPECT_LT(f.robot.PartIndex("tool_extension"), 0);
  ExpectPrimitivesCoincideWithMujocoGeoms(f);
}

// The cell's gripper.extension: a 15 cm tube on the flange, the RG2 at its end, in the scene
// and in the check alike; the pads (the TCP) 15 cm further from the flange.
TEST(CellCollisionAgreement, AToolExtensionMovesTheRg2InBothModels) {
  Fixture f = Make(0.15);
  ASSERT_GE(f.robot.PartIndex("tool_extension"), 0);
  ASSERT_GE(mj_name2id(f.scene->model(), mjOBJ_GEOM, "tool_extension"), 0);
  ExpectPrimitivesCoincideWithMujocoGeoms(f);
  const double opening = 0.06;
  Pose(f, f.scene->observe_q(), opening);
  const mjModel* m = f.scene->model();
  const mjData* d = f.state->data();
  const Eigen::Isometry3d X_BF = Ur10Fk(f.scene->observe_q());
  Eigen::Vector3d mid = Eigen::Vector3d::Zero();
  for (const char* site : {"rg2_left_pad", "rg2_right_pad"}) {
    const int s = mj_name2id(m, mjOBJ_SITE, site);
    ASSERT_GE(s, 0) << site;
    mid += 0.5 * (f.scene->X_WB().inverse() * Eigen::Vector3d(d->site_xpos[3 * s], d->site_xpos[3 * s + 1], d->site_xpos[3 * s + 2]));
  }
  const Eigen::Vector3d mid_F = X_BF.inverse() * mid;
  EXPECT_NEAR(mid_F.z(), f.scene->cell().gripper.TcpDepth(opening), 1e-6);
  EXPECT_NEAR(f.scene->cell().gripper.TcpDepth(opening), 0.15 + Rg2TcpDepth(opening), 1e-12);
  EXPECT_NEAR(mid_F.head<2>().norm(), 0, 1e-6);
}

// MuJoCo's contacts between robot geoms and cell geoms against the check (margin 0):
// a MuJoCo penetration deeper than 2 mm is a collision for the check too, on the same pair;
// a clearance above 1 cm has no MuJoCo contact at all.
TEST(CellCollisionAgreement, MujocoContactsAgreeWithTheCheck) {
  Fixture f = Make();
  const mjModel* m = f.scene->model();
  std::map<int, int> obstacle_of_geom;  // MuJoCo geom -> cell box index (-1: the floor)
  for (std::size_t k = 0; k < f.cell.boxes.size(); ++k)
    obstacle_of_geom[mj_name2id(m, mjOBJ_GEOM, f.cell.boxes[k].name.c_str())] = static_cast<int>(k);
  obstacle_of_geom[mj_name2id(m, mjOBJ_GEOM, "floor")] = -1;
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(-M_PI, M_PI), uo(0, kRg2MaxOpening);
  int mujoco_deep = 0, check_colliding = 0, check_clear = 0, check_deep_pairs = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Ur10Joints q;
    for (int j = 0; j < 6; ++j) q[j] = u(rng);
    // Half of them near the observe pose, among the rack boards.
    if (trial % 2) {
      std::normal_distribution<double> n(0, 0.35);
      q = f.scene->observe_q();
      for (int j = 0; j < 6; ++j) q[j] += n(rng);
    }
    const double o = uo(rng);
    Pose(f, q, o);
    const CollisionReport r = CheckConfiguration(f.robot, f.cell, q, o, 0.0);
    check_colliding += r.collides;
    check_clear += r.clearance > 0.01;
    const auto placed = f.robot.PlaceParts(q, o);
    const mjData* d = f.state->data();
    std::set<std::pair<int, int>> mujoco_pairs;  // (robot part, cell box or -1), any depth
    for (int c = 0; c < d->ncon; ++c) {
      const mjContact& con = d->contact[c];
      int robot_geom = con.geom1, other = con.geom2;
      if (m->body_rootid[m->geom_bodyid[robot_geom]] != f.robot_root) std::swap(robot_geom, other);
      if (m->body_rootid[m->geom_bodyid[robot_geom]] != f.robot_root) continue;
      const auto it = obstacle_of_geom.find(other);
      if (it == obstacle_of_geom.end()) continue;  // an object
      const std::string part = m->names + m->name_geomadr[robot_geom];
      mujoco_pairs.insert({f.robot.PartIndex(part), it->second});
      EXPECT_LE(r.clearance, 0.01) << trial << ": MuJoCo contact " << part << " / "
                                   << (m->names + m->name_geomadr[other]) << " at dist "
                                   << con.dist << ", check clearance " << r.clearance;
      if (con.dist >= -0.002) continue;
      ++mujoco_deep;
      EXPECT_TRUE(r.collides) << trial << ": " << part;
      const int i = f.robot.PartIndex(part);
      ASSERT_GE(i, 0) << part;
      const double pair = it->second < 0
                              ? FloorDistance(placed[i], f.cell.floor_z)
                              : SignedDistance(placed[i], f.cell.boxes[it->second].X_BO,
                                               f.cell.boxes[it->second].half_extents);
      EXPECT_LT(pair, 0) << trial << ": " << part << " / " << (m->names + m->name_geomadr[other])
                         << " MuJoCo dist " << con.dist;
    }
    // The other way: a pair the check finds 2 mm deep is a MuJoCo contact (the pedestal, a
    // cylinder in MuJoCo, is only a bounding box here and is left out).
    for (std::size_t i = 0; i < placed.size(); ++i)
      for (int k = -1; k < static_cast<int>(f.cell.boxes.size()); ++k) {
        if (k >= 0 && f.cell.boxes[k].name == "pedestal") continue;
        const double pair = k < 0 ? FloorDistance(placed[i], f.cell.floor_z)
                                  : SignedDistance(placed[i], f.cell.boxes[k].X_BO,
                                                   f.cell.boxes[k].half_extents);
        if (pair >= -0.002) continue;
        ++check_deep_pairs;
        EXPECT_TRUE(mujoco_pairs.count({static_cast<int>(i), k}))
            << trial << ": " << f.robot.parts[i].name << " / "
            << (k < 0 ? std::string("floor") : f.cell.boxes[k].name) << " at " << pair
            << " has no MuJoCo contact";
      }
  }
  std::printf("300 configurations: %d MuJoCo robot-cell contacts deeper than 2 mm, %d pairs "
              "deeper than 2 mm for the check; check collides in %d, clear by > 1 cm in %d\n",
              mujoco_deep, check_deep_pairs, check_colliding, check_clear);
  EXPECT_GT(mujoco_deep, 30);
  EXPECT_GT(check_clear, 30);
}

// One check on the real cell, timed (a figure for the report; the bound is loose so a slow
// CI machine does not fail it).
TEST(CellCollisionAgreement, CheckTiming) {
  const Fixture f = Make();
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-M_PI, M_PI);
  std::normal_distribution<double> n(0, 0.35);
  constexpr int kN = 20000;
  for (int near = 0; near < 2; ++near) {
    std::vector<Ur10Joints> qs(kN);
    for (auto& q : qs) {
      if (near) {
        q = f.scene->observe_q();
        for (int j = 0; j < 6; ++j) q[j] += n(rng);
      } else {
        for (int j = 0; j < 6; ++j) q[j] = u(rng);
      }
    }
    int colliding = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& q : qs) colliding += CheckConfiguration(f.robot, f.cell, q, 0.08, 0.005).collides;
    const double us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / kN;
    std::printf("CheckConfiguration, %s q: %.2f us per call (%zu parts, %zu boxes, %d%% colliding)\n",
                near ? "near-observe" : "uniform", us, f.robot.parts.size(), f.cell.boxes.size(),
                100 * colliding / kN);
    EXPECT_LT(us, 200.0);
  }
}

}  // namespace
}  // namespace pb

namespace pb {
namespace {

// The cell the pick cycle checks against comes from the cell file alone (the real backend has
// no MuJoCo model); it must be the geometry the simulator builds from the same file: the same
// boards, in the same order, at the same poses, for the default cell and a changed one.
TEST(CellAgreement, CellFileGeometryIsTheSimulatedRack) {
  for (const std::string& extra : {std::string(""), std::string("rack: {rows: 4, columns: 2, target_column: 1, "
                                                                 "pose: {xyz: [0.9, 0.1, 0], rpy: [0, 0, 0.2]}}\n"
                                                                 "robot: {base: {xyz: [0.05, 0, 0.7]}}\n")}) {
    const Scenario s = ParseScenario(extra + "objects:\n  - {name: a, shape: box, size: [0.05, 0.05, 0.05], "
                                             "pose: {xyz: [0, 0, 0.025]}}\n",
                                     testing::RepoPath("scenarios/x.yaml"));
    auto scene = SimScene::Build(s);
    const CellGeometry from_model = CellGeometryFromScene(*scene);
    const PickCell cell = MakePickCell(s.cell);
    ASSERT_EQ(cell.geometry.boxes.size(), from_model.boxes.size()) << extra;
    EXPECT_NEAR(cell.geometry.floor_z, from_model.floor_z, 1e-12);
    for (std::size_t i = 0; i < from_model.boxes.size(); ++i) {
      const CellBox& a = cell.geometry.boxes[i];
      const CellBox& b = from_model.boxes[i];
      EXPECT_EQ(a.name, b.name);
      EXPECT_LT((a.X_BO.matrix() - b.X_BO.matrix()).cwiseAbs().maxCoeff(), 1e-9) << a.name;
      EXPECT_LT((a.half_extents - b.half_extents).cwiseAbs().maxCoeff(), 1e-9) << a.name;
    }
    EXPECT_LT((cell.X_BN.matrix() - (scene->X_WB().inverse() * scene->bin().X_WN).matrix()).cwiseAbs().maxCoeff(),
              1e-12);
  }
}

}  // namespace
}  // namespace pb
