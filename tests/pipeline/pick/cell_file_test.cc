// Cell files: the shipped default cell is the defaults written out; a scenario overrides its
// keys one by one and errors name the file that set the key; the arm's kinematics take the DH
// table from the cell (a calibrated arm observes from the same camera pose with other joints).
#include <gtest/gtest.h>

#include <fstream>

#include "pipeline/campaign/scenario.h"
#include "pipeline/core/check.h"
#include "pipeline/pick/cell_file.h"
#include "tests/test_data.h"

namespace pb {
namespace {

const char* kBox = "objects:\n  - {name: a, shape: box, size: [0.05, 0.05, 0.05], pose: {xyz: [0, 0, 0.025]}}\n";

std::filesystem::path Write(const std::filesystem::path& dir, const std::string& name, const std::string& text) {
  std::ofstream(dir / name) << text;
  return dir / name;
}

TEST(CellFile, TheDefaultCellIsTheDefaultsWrittenOut) {
  CellConfig defaults;
  defaults.name = "default";
  CellConfig file = LoadCell(DefaultCellPath());
  file.description.clear();
  EXPECT_EQ(ConfigToJson(file), ConfigToJson(defaults));
  EXPECT_EQ(ResolveCellPath("default"), DefaultCellPath());
  EXPECT_EQ(ResolveCellPath("cells/x.yaml"), std::filesystem::path("cells/x.yaml"));
}

TEST(CellFile, AScenarioOverridesItsCellKeyByKey) {
  const auto dir = testing::ScratchDir("cell_override");
  Write(dir, "low.yaml", "rack: {bin_height: 0.30, lip: 0.02}\ncamera: {fy: 580}\n");
  const Scenario s = ParseScenario(std::string("cell: low.yaml\nrack: {lip: 0.01}\n") + kBox, dir / "sc.yaml");
  EXPECT_EQ(s.cell_file, dir / "low.yaml");
  EXPECT_DOUBLE_EQ(s.cell.rack.bin_height, 0.30);  // the cell's
  EXPECT_DOUBLE_EQ(s.cell.rack.lip, 0.01);         // the scenario's override
  EXPECT_DOUBLE_EQ(s.cell.camera.fy, 580);
  EXPECT_DOUBLE_EQ(s.cell.rack.bin_width, 0.40);   // the default
  EXPECT_EQ(s.Where("rack.lip"), (dir / "sc.yaml").string() + ":2: rack.lip");
  EXPECT_EQ(s.Where("rack.bin_height"), (dir / "low.yaml").string() + ":1: rack.bin_height");
  // --cell replaces the scenario's own cell; its overrides still apply.
  const Scenario t = LoadScenario(Write(dir, "sc2.yaml", std::string("rack: {lip: 0.01}\n") + kBox), dir / "low.yaml");
  EXPECT_DOUBLE_EQ(t.cell.rack.bin_height, 0.30);
  EXPECT_DOUBLE_EQ(t.cell.rack.lip, 0.01);
}

TEST(CellFile, BadCellsNameTheirFileLineAndKey) {
  const auto dir = testing::ScratchDir("cell_bad");
  Write(dir, "bad.yaml", "rack:\n  bin_width: 5\n");
  try {
    ParseScenario(std::string("cell: bad.yaml\n") + kBox, dir / "sc.yaml");
    FAIL();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find((dir / "sc.yaml").string() + ":1: cell: cannot use the cell file"), std::string::npos) << m;
    EXPECT_NE(m.find((dir / "bad.yaml").string() + ":2: rack.bin_width: must be in [0.05, 2]"), std::string::npos) << m;
  }
  try {
    ParseScenario(std::string("cell: nope\n") + kBox, dir / "sc.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("models/cells/nope.yaml: cell file: no such file"), std::string::npos) << e.what();
  }
  CellConfig tilted;
  tilted.robot.base.rpy = {0.1, 0, 0};
  EXPECT_THROW(MakePickCell(tilted), InputError);
  CellConfig far;
  far.rack.pose.xyz = {3.0, 0, 0};
  try {
    MakePickCell(far, "x.yaml:3: camera.observe");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x.yaml:3: camera.observe: the UR10 cannot reach the observe pose"),
              std::string::npos);
  }
}

// Issue 13, found by the libFuzzer campaign (fuzz.cell, kept as
// tests/data/fuzz/cell/refuse_dh_not_ur_structure.yaml): a DH table without the UR structure
// reached the IK's internal check (a CheckError, exit 1 with no file or key).
TEST(CellFile, ADhTableWithoutTheUrStructureIsBadInputNamingItsKey) {
  const auto dir = testing::ScratchDir("cell_dh");
  Write(dir, "dh.yaml",
        "robot:\n  dh:\n    alpha: [1.5707963267948966, 0.0, 0.0, 1.5707963267948966, -1.5707963269879466, 0.0]\n");
  try {
    LoadCell(dir / "dh.yaml");
    FAIL();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find((dir / "dh.yaml").string() + ":3: robot.dh.alpha: the closed-form IK needs the UR structure"),
              std::string::npos) << m;
  }
  Write(dir, "d.yaml", "robot:\n  dh:\n    d: [0.1273, 0.01, 0.0, 0.163941, 0.1157, 0.0922]\n");
  EXPECT_THROW(LoadCell(dir / "d.yaml"), InputError);
  Write(dir, "a.yaml", "robot:\n  dh:\n    a: [0.0, 0.0, -0.5723, 0.0, 0.0, 0.0]\n");
  EXPECT_THROW(LoadCell(dir / "a.yaml"), InputError);
  Write(dir, "ok.yaml", "robot:\n  dh:\n    a: [0.0, -0.616, -0.5723, 0.0, 0.0, 0.0]\n");
  EXPECT_NO_THROW(LoadCell(dir / "ok.yaml"));
}

TEST(CellFile, TheKinematicsTakeTheCellsDhTable) {
  CellConfig nominal;
  CellConfig calibrated;
  calibrated.robot.dh.d[0] += 0.01;   // a 1 cm taller shoulder
  calibrated.robot.dh.a[1] -= 0.004;
  const PickCell a = MakePickCell(nominal), b = MakePickCell(calibrated);
  // The same camera pose in the world, reached with other joint angles.
  EXPECT_GT((a.observe_q - b.observe_q).norm(), 1e-3);
  const Eigen::Isometry3d X_a = Ur10Fk(a.observe_q, nominal.robot.dh), X_b = Ur10Fk(b.observe_q, calibrated.robot.dh);
  EXPECT_LT((X_a.matrix() - X_b.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(b.robot.dh.d[0], calibrated.robot.dh.d[0]);
}

}  // namespace
}  // namespace pb
