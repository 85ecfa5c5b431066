// The pickbench binary: `render` writes every file; bad input exits 2 with file and line.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "tests/test_data.h"
#include "tests/tools/cli_run.h"

namespace pb {
namespace {

TEST(Cli, RenderWritesEveryFile) {
  const auto out = testing::ScratchDir("cli_render");
  const CliRun r = Pickbench("render " + testing::RepoPath("scenarios/single_cylinder.yaml").string() +
                          " --seed 3 --noise kinect_v1 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"rgb.png", "depth.png", "mask.png", "cloud.pcd", "cloud_base.pcd",
                        "camera_info.yaml", "scene.xml", "truth.json"})
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  const cv::Mat depth = cv::imread((out / "depth.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(depth.type(), CV_16UC1);
  EXPECT_EQ(depth.cols, 640);
  const cv::Mat rgb = cv::imread((out / "rgb.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(rgb.type(), CV_8UC3);
  std::ifstream tf(out / "truth.json");
  const auto truth = nlohmann::json::parse(tf);
  EXPECT_EQ(truth["seed"], 3);
  EXPECT_EQ(truth["target"], "green_can");
  ASSERT_EQ(truth["objects"].size(), 1u);
  EXPECT_EQ(truth["objects"][0]["shape"], "cylinder");
  EXPECT_GT(truth["objects"][0]["visible_pixels"].get<int>(), 500);
}

TEST(Cli, BadInputExitsTwoWithFileAndLine) {
  const auto dir = testing::ScratchDir("cli_bad");
  std::ofstream(dir / "bad.yaml") << "objects:\n  - {name: a, shape: box, size: [0.1, 0.1, 0.1], pose: {xyz: [0, 0, 0.05]}}\nbogus: 1\n";
  const CliRun r = Pickbench("render " + (dir / "bad.yaml").string() + " --out " + (dir / "out").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("bad.yaml:3: bogus: unknown key"), std::string::npos) << r.output;
  const CliRun missing = Pickbench("render " + (dir / "nope.yaml").string() + " --out " + (dir / "out").string());
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.output.find("nope.yaml"), std::string::npos) << missing.output;
  const CliRun bad_flag = Pickbench("render x.yaml --noise kinect_v9 --out o");
  EXPECT_EQ(bad_flag.code, 2);
}

}  // namespace
}  // namespace pb

namespace pb {
namespace {

TEST(Cli, PickWritesTrialAndExitsByOutcome) {
  const auto out = testing::ScratchDir("cli_pick");
  const CliRun ok = Pickbench("pick " + testing::RepoPath("scenarios/upright_box.yaml").string() +
                              " --out " + out.string());
  ASSERT_EQ(ok.code, 0) << ok.output;
  for (const char* f : {"trial.json", "rgb.png", "depth.png", "handle.png"})
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  std::ifstream tf(out / "trial.json");
  const auto trial = nlohmann::json::parse(tf);
  EXPECT_EQ(trial["outcome"], "success");
  EXPECT_EQ(trial["planner"], "oracle");
  EXPECT_GE(trial["final_rise_m"].get<double>(), 0.05);
  EXPECT_TRUE(trial["handle"].is_object());
  // A failed pick exits 1: a grip force too weak to lift a heavy box out of the bin.
  const auto dir = testing::ScratchDir("cli_pick_fail");
  std::ofstream(dir / "heavy.yaml")
      << "pick: {grip_force: 3}\nobjects:\n  - {name: brick, shape: box, size: [0.09, 0.06, 0.13], "
         "mass: 5.0, friction: 0.3, pose: {xyz: [0, 0, 0.065]}}\n";
  const CliRun fail = Pickbench("pick " + (dir / "heavy.yaml").string() + " --out " + (dir / "out").string());
  EXPECT_EQ(fail.code, 1) << fail.output;
  const CliRun bad = Pickbench("pick " + (dir / "heavy.yaml").string() + " --planner psychic --out x");
  EXPECT_EQ(bad.code, 2);
}

}  // namespace
}  // namespace pb
