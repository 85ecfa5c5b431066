// Settling ends for any sensible object: a torus (one mesh, so its convex hull, a disc that
// rolls on its rim) and a thin bottle keep rocking just above the rest speeds without the
// sleep damping; with it every seeded drop comes to rest, and stays at rest once the damping
// is off again (the damping never holds an object where it could not rest).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "pipeline/campaign/scenario.h"
#include "pipeline/core/check.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "tests/test_data.h"

namespace pb {
namespace {

// A torus of major radius R and tube radius r as an OBJ file.
void WriteTorus(const std::filesystem::path& file, double R, double r, int nu = 32, int nv = 12) {
  std::ofstream f(file);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
      f << "v " << (R + r * std::cos(v)) * std::cos(u) << " " << (R + r * std::cos(v)) * std::sin(u) << " "
        << r * std::sin(v) << "\n";
    }
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const int a = i * nv + j + 1, b = ((i + 1) % nu) * nv + j + 1, c = ((i + 1) % nu) * nv + (j + 1) % nv + 1,
                d = i * nv + (j + 1) % nv + 1;
      f << "f " << a << " " << b << " " << c << "\nf " << a << " " << c << " " << d << "\n";
    }
}

Scenario TorusAndBottle(const std::filesystem::path& dir, double sleep_after) {
  WriteTorus(dir / "torus.obj", 0.04, 0.012);
  std::ofstream sc(dir / "rocking.yaml");
  sc << "name: rocking\n"
        "placement: {mode: drop, drop_height: 0.02, settle_time: 4.0, sleep_after: " << sleep_after << "}\n"
        "objects:\n"
        "  - {name: torus, shape: mesh, mesh: torus.obj, mass: 0.1}\n"
        "  - {name: thin_bottle, shape: cylinder, radius: 0.015, height: 0.18, mass: 0.15}\n"
        "  - {name: box, shape: box, size: [0.05, 0.09, 0.13], mass: 0.3}\n"
        "  - {name: ball, shape: sphere, radius: 0.03, mass: 0.1}\n";
  sc.close();
  return LoadScenario(dir / "rocking.yaml");
}

TEST(Settle, RockingObjectsComeToRestAndStay) {
  const auto dir = testing::ScratchDir("settle_rocking");
  const Scenario s = TorusAndBottle(dir, 1.0);
  auto scene = SimScene::Build(s);
  for (std::uint64_t seed : {1, 2, 3, 4}) {
    SimState state(scene);
    SettleReport report;
    ASSERT_NO_THROW(report = PlaceAndSettle(state, seed)) << "seed " << seed;
    EXPECT_LE(report.settle_time, s.placement.settle_time) << "seed " << seed;
    // Without the damping the scene stays where it came to rest.
    std::vector<Eigen::Vector3d> rest;
    for (int i = 0; i < 4; ++i) rest.push_back(state.ObjectPose(i).translation());
    state.Step(static_cast<int>(0.5 / state.model()->opt.timestep));
    for (int i = 0; i < 4; ++i) {
      EXPECT_TRUE(ObjectAtRest(state, i, s.placement)) << "seed " << seed << ": " << scene->objects()[i].name
                                                        << " moves again at " << state.ObjectSpeed(i) << " m/s, "
                                                        << state.ObjectAngularSpeed(i) << " rad/s";
      EXPECT_LT((state.ObjectPose(i).translation() - rest[i]).norm(), 0.003) << "seed " << seed << ": "
                                                                              << scene->objects()[i].name;
    }
  }
}

TEST(Settle, ScaledAngularRestSpeed) {
  const auto dir = testing::ScratchDir("settle_scaled");
  const Scenario s = TorusAndBottle(dir, 1.0);
  auto scene = SimScene::Build(s);
  SimState state(scene);
  // At rest where nothing moves; a slow turn counts as rest for the small ball (its surface
  // moves less than rest_speed), not for the long bottle.
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(ObjectAtRest(state, i, s.placement));
  const double w = 0.25;  // rad/s: 7.5 mm/s at the ball's 3 cm, 22 mm/s at the bottle's ends
  for (int i : {1, 3}) state.data()->qvel[scene->objects()[i].dof_adr + 5] = w;
  EXPECT_FALSE(ObjectAtRest(state, 1, s.placement));
  EXPECT_TRUE(ObjectAtRest(state, 3, s.placement));
}

}  // namespace
}  // namespace pb
