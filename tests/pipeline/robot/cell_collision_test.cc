// The hand-written collision geometry against brute force (sampling, edge decompositions),
// and the configuration check on cells with known answers.
#include "pipeline/robot/cell_collision.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pipeline/core/check.h"
#include "pipeline/robot/rg2_geometry.h"

namespace pb {
namespace {

using Eigen::Isometry3d;
using Eigen::Vector3d;

Isometry3d RandomPose(std::mt19937_64& rng, double spread) {
  std::uniform_real_distribution<double> u(-spread, spread);
  std::normal_distribution<double> n;
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  Isometry3d X = Isometry3d::Identity();
  X.linear() = q.toRotationMatrix();
  X.translation() = Vector3d(u(rng), u(rng), u(rng));
  return X;
}

Vector3d RandomHalf(std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  return {u(rng), u(rng), u(rng)};
}

// The 12 edges of a box as segments in A.
std::vector<std::pair<Vector3d, Vector3d>> BoxEdges(const Isometry3d& X, const Vector3d& h) {
  std::vector<std::pair<Vector3d, Vector3d>> edges;
  for (int axis = 0; axis < 3; ++axis)
    for (int k = 0; k < 4; ++k) {
      Vector3d a, b;
      const int i1 = (axis + 1) % 3, i2 = (axis + 2) % 3;
      a[axis] = -h[axis], b[axis] = h[axis];
      a[i1] = b[i1] = (k & 1) ? h[i1] : -h[i1];
      a[i2] = b[i2] = (k & 2) ? h[i2] : -h[i2];
      edges.emplace_back(X * a, X * b);
    }
  return edges;
}

TEST(CellCollision, PointBoxSignedDistance) {
  const Vector3d h(0.1, 0.2, 0.3);
  const Isometry3d I = Isometry3d::Identity();
  EXPECT_NEAR(PointBoxSignedDistance({0.3, 0, 0}, I, h), 0.2, 1e-15);
  EXPECT_NEAR(PointBoxSignedDistance({0.2, 0.3, 0}, I, h), std::sqrt(0.02), 1e-15);
  EXPECT_NEAR(PointBoxSignedDistance({0.05, 0, 0}, I, h), -0.05, 1e-15);
  EXPECT_NEAR(PointBoxSignedDistance({0, 0, 0}, I, h), -0.1, 1e-15);
}

// Exact segment-box distance against dense sampling of the segment: the signed point-box
// distance is 1-Lipschitz, so the sampled minimum is within half a step of the true one and
// never below it.
TEST(CellCollision, SegmentBoxMatchesSampling) {
  std::mt19937_64 rng(1);
  int crossing = 0, apart = 0;
  for (int trial = 0; trial < 600; ++trial) {
    const Isometry3d X = RandomPose(rng, 0.2);
    const Vector3d h = RandomHalf(rng, 0.01, 0.3);
    const Isometry3d Y = RandomPose(rng, 0.4);
    const double len = std::uniform_real_distribution<double>(0.02, 0.8)(rng);
    Vector3d p0 = Y * Vector3d(-len / 2, 0, 0), p1 = Y * Vector3d(len / 2, 0, 0);
    if (trial % 10 == 0) p1 = p0;                                  // a point
    if (trial % 10 == 1) p1 = p0 + X.linear() * Vector3d(0.5, 0, 0);  // parallel to a face
    const double exact = SegmentBoxSignedDistance(p0, p1, X, h);
    constexpr int kN = 20000;
    double sampled = std::numeric_limits<double>::infinity();
    for (int k = 0; k <= kN; ++k)
      sampled = std::min(sampled, PointBoxSignedDistance(p0 + (p1 - p0) * k / kN, X, h));
    const double step = (p1 - p0).norm() / kN;
    EXPECT_GE(sampled, exact - 1e-12) << trial;
    EXPECT_LE(sampled - exact, step / 2 + 1e-12) << trial;
    (exact < 0 ? crossing : apart)++;
  }
  EXPECT_GT(crossing, 50);
  EXPECT_GT(apart, 50);
}

// Box-box: exact distance against the edge decomposition (two separated boxes have a
// closest pair with a point on an edge of one of them, so the distance is the smallest
// edge-to-box distance), and the overlap verdict against sampling of the volume.
TEST(CellCollision, BoxBoxMatchesEdgesAndSampling) {
  std::mt19937_64 rng(2);
  int overlapping = 0, apart = 0;
  for (int trial = 0; trial < 600; ++trial) {
    const Isometry3d XP = RandomPose(rng, 0.35), XO = RandomPose(rng, 0.35);
    const Vector3d hp = RandomHalf(rng, 0.005, 0.25), ho = RandomHalf(rng, 0.005, 0.25);
    const double exact = BoxBoxSignedDistance(XP, hp, XO, ho);
    EXPECT_NEAR(exact, BoxBoxSignedDistance(XO, ho, XP, hp), 1e-7) << trial;  // symmetric
    double edges = std::numeric_limits<double>::infinity();
    for (const auto& [a, b] : BoxEdges(XP, hp)) edges = std::min(edges, SegmentBoxSignedDistance(a, b, XO, ho));
    for (const auto& [a, b] : BoxEdges(XO, ho)) edges = std::min(edges, SegmentBoxSignedDistance(a, b, XP, hp));
    // Grid of points in P (surface and interior): any inside O means overlap, and none is
    // nearer to O than the distance.
    constexpr int kG = 12;
    double sampled = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= kG; ++i)
      for (int j = 0; j <= kG; ++j)
        for (int k = 0; k <= kG; ++k) {
          const Vector3d p_P(hp.x() * (2.0 * i / kG - 1), hp.y() * (2.0 * j / kG - 1),
                             hp.z() * (2.0 * k / kG - 1));
          sampled = std::min(sampled, PointBoxSignedDistance(XP * p_P, XO, ho));
        }
    if (exact > 0) {
      ++apart;
      EXPECT_NEAR(exact, edges, 1e-7) << trial;
      EXPECT_GE(sampled, exact - 1e-7) << trial;
    } else {
      ++overlapping;
      EXPECT_LE(edges, 1e-9) << trial;  // some edge meets the other box
    }
    if (sampled < 0) {
      EXPECT_LT(exact, 0) << trial;
    }
  }
  EXPECT_GT(overlapping, 50);
  EXPECT_GT(apart, 50);
}

TEST(CellCollision, BoxBoxKnownValues) {
  const Vector3d h(0.1, 0.1, 0.1);
  const Isometry3d I = Isometry3d::Identity();
  Isometry3d X = Isometry3d(Eigen::Translation3d(0.25, 0, 0));
  EXPECT_NEAR(BoxBoxSignedDistance(X, h, I, h), 0.05, 1e-9);
  X = Isometry3d(Eigen::Translation3d(0.19, 0.02, 0));
  EXPECT_NEAR(BoxBoxSignedDistance(X, h, I, h), -0.01, 1e-12);  // penetration depth
  X = Isometry3d(Eigen::Translation3d(0.3, 0.3, 0.3));  // corner to corner
  EXPECT_NEAR(BoxBoxSignedDistance(X, h, I, h), std::sqrt(3 * 0.01), 1e-9);
  // Rotated 45 deg about z: its edge points at the other box's face.
  X = Isometry3d(Eigen::Translation3d(0.1 + 0.1 * std::sqrt(2.0) + 0.02, 0, 0)) *
      Eigen::AngleAxisd(M_PI / 4, Vector3d::UnitZ());
  EXPECT_NEAR(BoxBoxSignedDistance(X, h, I, h), 0.02, 1e-9);
}

// Cylinder-box against sampling of the cylinder's surface, and against the capsule and the
// bounding box that contain it.
TEST(CellCollision, CylinderBoxMatchesSampling) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ur(0.01, 0.12);
  int overlapping = 0, apart = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Isometry3d XO = RandomPose(rng, 0.1);
    const Vector3d ho = RandomHalf(rng, 0.01, 0.25);
    const Isometry3d Y = RandomPose(rng, 0.45);
    const double r = ur(rng), half_len = ur(rng) * 2;
    const Vector3d p0 = Y * Vector3d(0, 0, -half_len), p1 = Y * Vector3d(0, 0, half_len);
    const double exact = CylinderBoxSignedDistance(p0, p1, r, XO, ho);
    const double capsule = SegmentBoxSignedDistance(p0, p1, XO, ho) - r;
    const Isometry3d Yc = Y;  // bounding box of the cylinder in its own frame
    const double bounding = BoxBoxSignedDistance(Yc, Vector3d(r, r, half_len), XO, ho);
    // Surface samples: side and both caps.
    double sampled = std::numeric_limits<double>::infinity();
    constexpr int kA = 720, kZ = 60, kR = 30;
    for (int a = 0; a < kA; ++a) {
      const double c = std::cos(2 * M_PI * a / kA), s = std::sin(2 * M_PI * a / kA);
      for (int z = 0; z <= kZ; ++z)
        sampled = std::min(sampled, PointBoxSignedDistance(
                                        Y * Vector3d(r * c, r * s, half_len * (2.0 * z / kZ - 1)), XO, ho));
      for (int k = 0; k < kR; ++k)
        for (double zc : {-half_len, half_len})
          sampled = std::min(sampled, PointBoxSignedDistance(
                                          Y * Vector3d(r * c * k / kR, r * s * k / kR, zc), XO, ho));
    }
    // Axis points (interior).
    for (int z = 0; z <= kZ; ++z)
      sampled = std::min(sampled, PointBoxSignedDistance(Y * Vector3d(0, 0, half_len * (2.0 * z / kZ - 1)), XO, ho));
    const double spacing = std::max({2 * M_PI * r / kA, 2 * half_len / kZ, r / kR});
    if (exact > 0) {
      ++apart;
      EXPECT_GE(sampled, exact - 1e-7) << trial;
      EXPECT_LE(sampled - exact, spacing + 1e-7) << trial;
      // With radius 0 GJK on the cylinder's support must give the closed-form segment distance.
      const double thin = CylinderBoxSignedDistance(p0, p1, 0.0, XO, ho);
      const double seg = SegmentBoxSignedDistance(p0, p1, XO, ho);
      if (seg > 0) {
        EXPECT_NEAR(thin, seg, 1e-8) << trial;
      }
    } else {
      ++overlapping;
      EXPECT_LE(sampled, spacing) << trial;
    }
    if (sampled < 0) {
      EXPECT_LE(exact, 0) << trial;
    }
    // The capsule and the bounding box contain the cylinder. (Overlap depths are measures of
    // different kinds and not ordered.)
    if (capsule > 0) {
      EXPECT_GE(exact, capsule - 1e-7) << trial;
    }
    if (bounding > 0) {
      EXPECT_GE(exact, bounding - 1e-7) << trial;
    }
    if (exact <= 0) {
      EXPECT_LE(capsule, 1e-9) << trial;
      EXPECT_LE(bounding, 1e-9) << trial;
    }
  }
  EXPECT_GT(overlapping, 30);
  EXPECT_GT(apart, 30);
}

TEST(CellCollision, CylinderBoxKnownValues) {
  const Vector3d h(0.1, 0.1, 0.1);
  const Isometry3d I = Isometry3d::Identity();
  // Upright cylinder above the box, beside it, and tilted 45 deg over an edge.
  EXPECT_NEAR(CylinderBoxSignedDistance({0, 0, 0.15}, {0, 0, 0.3}, 0.05, I, h), 0.05, 1e-8);
  EXPECT_NEAR(CylinderBoxSignedDistance({0.2, 0, -0.1}, {0.2, 0, 0.1}, 0.05, I, h), 0.05, 1e-8);
  EXPECT_NEAR(CylinderBoxSignedDistance({0.18, 0, -0.1}, {0.18, 0, 0.1}, 0.1, I, h), -0.02, 1e-8);
  const Vector3d u = Vector3d(1, 0, 1).normalized();
  const Vector3d c(0.1 + 0.2 / std::sqrt(2.0), 0, 0.1 + 0.2 / std::sqrt(2.0));  // axis over the edge
  EXPECT_NEAR(CylinderBoxSignedDistance(c - 0.1 * u, c + 0.1 * u, 0.1, I, h), 0.1, 1e-7);
}

TEST(CellCollision, FloorDistance) {
  CollisionPrimitive p;
  p.shape = CollisionShape::kCylinder;
  p.p0 = {0, 0, 1}, p.p1 = {1, 0, 1}, p.radius = 0.1;  // lying: lowest 0.9
  EXPECT_NEAR(FloorDistance(p, 0.5), 0.4, 1e-15);
  p.p1 = {0, 0, 2};  // upright: the bottom face
  EXPECT_NEAR(FloorDistance(p, 0.5), 0.5, 1e-15);
  p.shape = CollisionShape::kCapsule;
  EXPECT_NEAR(FloorDistance(p, 0.5), 0.4, 1e-15);
  p.shape = CollisionShape::kBox;
  p.X_AP = Isometry3d(Eigen::Translation3d(0, 0, 1)) * Eigen::AngleAxisd(M_PI / 4, Vector3d::UnitX());
  p.half_extents = {0.1, 0.1, 0.1};
  EXPECT_NEAR(FloorDistance(p, 0.5), 0.5 - 0.1 * std::sqrt(2.0), 1e-15);
}

const Ur10Joints kUpright = (Ur10Joints() << 0, -M_PI / 2, 0, -M_PI / 2, 0, 0).finished();

RobotCollisionModel Robot() {
  // A camera mount beside the gripper, looking along the approach axis.
  Isometry3d X_FC = Isometry3d(Eigen::Translation3d(0, 0.09, 0.03));
  return RobotCollisionModel::Ur10Rg2(X_FC);
}

TEST(CellCollision, ModelParts) {
  const RobotCollisionModel robot = Robot();
  EXPECT_EQ(robot.parts.size(), 20u);  // 13 arm, 6 gripper, 1 camera
  EXPECT_EQ(robot.PartIndex("ur10_base_col"), -1);
  EXPECT_GE(robot.PartIndex("wrist_camera_housing"), 0);
  EXPECT_GE(robot.PartIndex("rg2_left_pad_col"), 0);
  // The pads follow the opening: inner faces at +-o/2, centres at the TCP depth.
  for (double o : {0.0, 0.02, 0.055, 0.08, 0.11}) {
    const auto placed = robot.PlaceParts(Ur10Joints::Zero(), o);
    const Isometry3d X_FB = Ur10Fk(Ur10Joints::Zero()).inverse();
    const Vector3d l = X_FB * placed[robot.PartIndex("rg2_left_pad_col")].X_AP.translation();
    const Vector3d r = X_FB * placed[robot.PartIndex("rg2_right_pad_col")].X_AP.translation();
    EXPECT_NEAR(l.y() - 0.0045, o / 2, 1e-12) << o;
    EXPECT_NEAR(r.y() + 0.0045, -o / 2, 1e-12) << o;
    EXPECT_NEAR(l.z(), Rg2TcpDepth(o), 1e-12) << o;
    EXPECT_NEAR(r.z(), Rg2TcpDepth(o), 1e-12) << o;
    EXPECT_NEAR(l.x(), 0, 1e-12);
  }
}

TEST(CellCollision, UprightArmAboveAFloorHasTheKnownClearance) {
  const RobotCollisionModel robot = Robot();
  CellGeometry cell;
  cell.floor_z = -0.05;
  // Upright (any base rotation): the lowest moving part is the shoulder's joint 2 housing,
  // a horizontal cylinder at d1 = 0.1273 of radius 0.075.
  for (double q1 : {0.0, 1.0, -2.5}) {
    Ur10Joints q = kUpright;
    q[0] = q1;
    const CollisionReport r = CheckConfiguration(robot, cell, q, 0.05, 0.01);
    EXPECT_FALSE(r.collides);
    EXPECT_NEAR(r.clearance, 0.1273 - 0.075 + 0.05, 1e-12);
    // Joint 2's housings on either side of the joint, both horizontal there.
    EXPECT_TRUE(r.robot_part == "shoulder_col_j2" || r.robot_part == "upper_arm_col_j2") << r.robot_part;
    EXPECT_EQ(r.obstacle, "floor");
  }
}

TEST(CellCollision, ClearAndCollidingConfigurations) {
  const RobotCollisionModel robot = Robot();
  CellGeometry cell;
  cell.floor_z = -0.8;
  cell.boxes.push_back({"wall", Isometry3d(Eigen::Translation3d(1.0, 0, 0.5)), {0.1, 1.0, 2.0}});
  // Upright: the whole arm stays within ~0.5 m of the base axis, the wall begins at 0.9.
  CollisionReport r = CheckConfiguration(robot, cell, kUpright, 0.08, 0.01);
  EXPECT_FALSE(r.collides);
  EXPECT_GT(r.clearance, 0.4);
  EXPECT_LT(r.clearance, 0.9);
  EXPECT_EQ(r.obstacle, "wall");

  // Flange inside a box.
  const Ur10Joints q = (Ur10Joints() << 0.3, -1.2, 1.4, -1.8, -1.57, 0.4).finished();
  CellGeometry inside = cell;
  inside.boxes.push_back({"around_flange", Isometry3d(Eigen::Translation3d(Ur10Fk(q).translation())),
                          {0.05, 0.05, 0.05}});
  r = CheckConfiguration(robot, inside, q, 0.08, 0.0);
  EXPECT_TRUE(r.collides);
  EXPECT_LT(r.clearance, -0.04);
  EXPECT_EQ(r.obstacle, "around_flange");
}

// The clearance is the exact minimum over all pairs: the broad phase must not skip the
// nearest one. Against brute force over a rack-like cell.
TEST(CellCollision, ClearanceIsTheMinimumOverAllPairs) {
  const RobotCollisionModel robot = Robot();
  CellGeometry cell;
  cell.floor_z = -0.8;
  for (int r = 0; r < 4; ++r)
    cell.boxes.push_back({"shelf" + std::to_string(r),
                          Isometry3d(Eigen::Translation3d(1.0, 0, -0.35 + 0.32 * r)), {0.21, 0.22, 0.009}});
  cell.boxes.push_back({"side0", Isometry3d(Eigen::Translation3d(1.0, -0.21, 0.1)), {0.21, 0.009, 0.5}});
  cell.boxes.push_back({"side1", Isometry3d(Eigen::Translation3d(1.0, 0.21, 0.1)), {0.21, 0.009, 0.5}});
  cell.boxes.push_back({"back", Isometry3d(Eigen::Translation3d(1.2, 0, 0.1)), {0.009, 0.22, 0.5}});
  cell.boxes.push_back({"pedestal", Isometry3d(Eigen::Translation3d(0, 0, -0.4)), {0.11, 0.11, 0.399}});
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-M_PI, M_PI), uo(0, kRg2MaxOpening);
  int colliding = 0;
  for (int trial = 0; trial < 400; ++trial) {
    Ur10Joints q;
    for (int j = 0; j < 6; ++j) q[j] = u(rng);
    const double o = uo(rng);
    const CollisionReport r = CheckConfiguration(robot, cell, q, o, 0.005);
    const auto placed = robot.PlaceParts(q, o);
    double brute = std::numeric_limits<double>::infinity();
    for (const auto& p : placed) {
      brute = std::min(brute, FloorDistance(p, cell.floor_z));
      for (const auto& b : cell.boxes) brute = std::min(brute, SignedDistance(p, b.X_BO, b.half_extents));
    }
    EXPECT_EQ(r.clearance, brute) << trial;
    EXPECT_EQ(r.collides, brute < 0.005);
    colliding += r.collides;
  }
  EXPECT_GT(colliding, 40);
  EXPECT_LT(colliding, 360);
}

TEST(CellCollision, MarginCountsNearMissesAsCollisions) {
  const RobotCollisionModel robot = Robot();
  CellGeometry cell;
  // A wall whose face is 0.02 m from the nearest part of the upright arm (tall and wide, so
  // the nearest point is on its face and shifting it along x shifts the distance).
  cell.boxes.push_back({"wall", Isometry3d(Eigen::Translation3d(1.0, 0, 0.5)), {0.1, 1.0, 2.0}});
  const double c = CheckConfiguration(robot, cell, kUpright, 0.05, 0).clearance;
  cell.boxes[0].X_BO.translation().x() -= c - 0.02;
  const CollisionReport r0 = CheckConfiguration(robot, cell, kUpright, 0.05, 0.0);
  EXPECT_NEAR(r0.clearance, 0.02, 1e-9);
  EXPECT_FALSE(r0.collides);
  EXPECT_FALSE(CheckConfiguration(robot, cell, kUpright, 0.05, 0.019).collides);
  EXPECT_TRUE(CheckConfiguration(robot, cell, kUpright, 0.05, 0.021).collides);
  EXPECT_THROW(CheckConfiguration(robot, cell, kUpright, 0.05, -0.01), CheckError);
}

TEST(CellCollision, IgnoredPartsAndTheOpening) {
  const RobotCollisionModel robot = Robot();
  const Ur10Joints q = (Ur10Joints() << 0.3, -1.2, 1.4, -1.8, -1.57, 0.4).finished();
  const double o = 0.06;
  const auto placed = robot.PlaceParts(q, o);
  const Isometry3d X_BL = placed[robot.PartIndex("rg2_left_pad_col")].X_AP;
  CellGeometry cell;
  cell.boxes.push_back({"pebble", X_BL, {0.003, 0.003, 0.003}});  // inside the left pad only
  CollisionReport r = CheckConfiguration(robot, cell, q, o, 0.0);
  EXPECT_TRUE(r.collides);
  EXPECT_EQ(r.robot_part, "rg2_left_pad_col");
  r = CheckConfiguration(robot, cell, q, o, 0.0, {"rg2_left_pad_col", "rg2_right_pad_col"});
  EXPECT_FALSE(r.collides);
  EXPECT_GT(r.clearance, 0);
  // Wider open, the pad moves away from the pebble.
  EXPECT_FALSE(CheckConfiguration(robot, cell, q, 0.11, 0.0).collides);
  EXPECT_THROW(CheckConfiguration(robot, cell, q, o, 0.0, {"no_such_part"}), CheckError);
}

TEST(CellCollision, BadInputThrows) {
  const RobotCollisionModel robot = Robot();
  CellGeometry cell;
  cell.boxes.push_back({"b", Isometry3d(Eigen::Translation3d(1, 0, 0)), {0.1, 0.1, 0.1}});
  Ur10Joints q = kUpright;
  q[2] = std::nan("");
  EXPECT_THROW(CheckConfiguration(robot, cell, q, 0.05, 0.0), CheckError);
  EXPECT_THROW(CheckConfiguration(robot, cell, kUpright, std::nan(""), 0.0), CheckError);
  EXPECT_THROW(CheckConfiguration(robot, cell, kUpright, 0.2, 0.0), CheckError);
  EXPECT_THROW(CheckConfiguration(robot, cell, kUpright, 0.05, std::nan("")), CheckError);
  CellGeometry bad = cell;
  bad.boxes[0].half_extents.x() = -0.1;
  EXPECT_THROW(CheckConfiguration(robot, bad, kUpright, 0.05, 0.0), CheckError);
  bad = cell;
  bad.boxes[0].X_BO.linear() *= 2;  // not a rotation
  EXPECT_THROW(CheckConfiguration(robot, bad, kUpright, 0.05, 0.0), CheckError);
  bad = cell;
  bad.floor_z = std::nan("");
  EXPECT_THROW(CheckConfiguration(robot, bad, kUpright, 0.05, 0.0), CheckError);
  EXPECT_THROW(RobotCollisionModel::Ur10Rg2(Isometry3d(Eigen::Scaling(2.0))), CheckError);
}

}  // namespace
}  // namespace pb
