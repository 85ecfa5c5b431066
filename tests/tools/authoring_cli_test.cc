// A new user's path, end to end: a scenario with a mesh from Debian's assimp-testmodels (the
// COLLADA duck, textured, concave, y-up: decomposed into convex parts at load) and objects drawn
// from the shipped household library; `pickbench check` settles seeds and writes a contact
// sheet; `pickbench view` writes a 3D page that headless Chromium renders with the objects in
// it; `pickbench run` with gmm_handles first names every object without a model, then with
// --train-missing trains them and runs, recording each trial's grasp strip and 3D view, linked
// from report.html. No model file is copied by hand. Few frames and trials: about a minute.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/test_data.h"
#include "tests/tools/cli_run.h"

namespace pb {
namespace {

const char* kDuck = "/usr/share/assimp/models/Collada/duck.dae";

std::string Scenario() {
  return std::string(R"(name: duck_and_household
seed: 5
placement: {mode: drop, drop_height: 0.02, settle_time: 4.0, rest_angular: 0.2}
pick: {hold_time: 0.3}
objects:
  - name: duck
    shape: mesh
    mesh: )") + kDuck + R"(
    scale: 0.045
    collision: {mode: decompose, max_parts: 6, voxels: 24}
    mass: 0.12
    color: [0.95, 0.8, 0.1]
    texture: {type: image}
  - {from: household, count: 2, names: [soda_can, tennis_ball, tea_box]}
target: random
)";
}

std::string Chromium() {
  for (const char* c : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (std::filesystem::exists(c)) return c;
  return "";
}

// A screenshot of a page in headless Chromium with WebGL (SwiftShader, no GPU).
cv::Mat Screenshot(const std::filesystem::path& html, const std::filesystem::path& dir) {
  const auto shot = dir / "shot.png";
  const std::string cmd = "HOME=" + (dir / "home").string() + " timeout 120 " + Chromium() +
                          " --headless --no-sandbox --no-first-run --disable-background-networking"
                          " --disable-component-update --disable-sync --hide-scrollbars --use-angle=swiftshader"
                          " --enable-unsafe-swiftshader --virtual-time-budget=15000 --user-data-dir=" +
                          (dir / "profile").string() + " --screenshot=" + shot.string() +
                          " --window-size=1000,700 file://" + html.string() + " > " + (dir / "chromium.log").string() +
                          " 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return cv::imread(shot.string(), cv::IMREAD_COLOR);
}

// Pixels of a saturated yellow (the duck's colour under the page's lights).
int YellowPixels(const cv::Mat& bgr) {
  cv::Mat hsv, mask;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, cv::Scalar(18, 120, 90), cv::Scalar(35, 255, 255), mask);
  return cv::countNonZero(mask);
}

TEST(AuthoringCli, MeshAndLibraryScenarioChecksViewsAndRunsWithTrainedModels) {
  if (!std::filesystem::exists(kDuck)) GTEST_SKIP() << "assimp-testmodels is not installed (tools/setup installs it)";
  const auto dir = testing::ScratchDir("authoring_cli");
  const auto scenario = dir / "duck.yaml";
  std::ofstream(scenario) << Scenario();

  // check: two seeds settled, a contact sheet with both.
  const CliRun check = Pickbench("check " + scenario.string() + " --seeds 2 --out " + (dir / "check").string());
  ASSERT_TRUE(check.code == 0 || check.code == 1) << check.output;
  EXPECT_NE(check.output.find("of 2 seeds settled"), std::string::npos) << check.output;
  const nlohmann::json report = nlohmann::json::parse(std::ifstream(dir / "check" / "check.json"));
  ASSERT_EQ(report["seeds"].size(), 2u);
  for (const auto& s : report["seeds"]) {
    EXPECT_TRUE(s["settled"].get<bool>()) << check.output;
    EXPECT_EQ(s["objects"].size(), 3u);  // the duck and two library draws
    EXPECT_EQ(s["objects"][0], "duck");
  }
  const cv::Mat sheet = cv::imread((dir / "check" / "contact_sheet.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(sheet.empty());
  EXPECT_EQ(sheet.cols, 2 * 320);
  cv::Scalar mean, stddev;
  cv::meanStdDev(sheet, mean, stddev);
  EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 30.0) << "contact sheet looks blank";

  // view: a 3D page of the settled bin that Chromium draws with the duck in it.
  const CliRun view = Pickbench("view " + scenario.string() + " --out " + (dir / "scene.html").string());
  ASSERT_EQ(view.code, 0) << view.output;
  if (!Chromium().empty()) {
    const cv::Mat shot = Screenshot(dir / "scene.html", dir);
    ASSERT_FALSE(shot.empty()) << "no screenshot";
    EXPECT_EQ(shot.cols, 1000);
    cv::meanStdDev(shot, mean, stddev);
    EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 30.0) << "the 3D view looks blank";
    EXPECT_GT(YellowPixels(shot), 150) << "the duck is not in the 3D view";
  }

  // run with gmm_handles: without models it names every target without one, before any trial.
  const auto out = dir / "run";
  const std::string run = "run " + scenario.string() + " --planner gmm_handles --trials 2 --jobs 1 --out ";
  const CliRun missing = Pickbench(run + (dir / "run_missing").string());
  EXPECT_EQ(missing.code, 2) << missing.output;
  for (const char* n : {"duck", "soda_can", "tennis_ball", "tea_box"})
    EXPECT_NE(missing.output.find(std::string(n) + " ("), std::string::npos) << n << "\n" << missing.output;
  EXPECT_NE(missing.output.find("--train-missing"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir / "run_missing" / "trials.jsonl"));
  // With --train-missing the run trains them into OUT/models first, then runs.
  const CliRun trained = Pickbench(run + out.string() + " --train-missing --train-frames 4");
  ASSERT_EQ(trained.code, 0) << trained.output;
  ASSERT_TRUE(std::filesystem::exists(out / "models" / "duck_gmm.json")) << trained.output;
  EXPECT_TRUE(std::filesystem::exists(out / "models" / "duck_gmm_histogram.json"));
  std::ifstream jsonl(out / "trials.jsonl");
  int records = 0;
  for (std::string line; std::getline(jsonl, line);) {
    if (line.empty()) continue;
    ++records;
    const nlohmann::json r = nlohmann::json::parse(line);
    EXPECT_EQ(r["planner"], "gmm_handles");
    EXPECT_NE(r["outcome"], "error") << line;
    ASSERT_TRUE(r.contains("strip_image")) << line;
    ASSERT_TRUE(r.contains("view")) << line;
    EXPECT_TRUE(std::filesystem::exists(out / r["strip_image"].get<std::string>()));
    const auto view_json = out / r["view"].get<std::string>();
    EXPECT_TRUE(std::filesystem::exists(view_json));
    // The trial's own page, and the report's copy beside its data.
    if (records == 1) {
      const CliRun tv = Pickbench("view " + view_json.string() + " --out " + (dir / "trial.html").string());
      EXPECT_EQ(tv.code, 0) << tv.output;
    }
  }
  EXPECT_EQ(records, 2);
  std::ifstream html(out / "report.html");
  const std::string page((std::istreambuf_iterator<char>(html)), std::istreambuf_iterator<char>());
  EXPECT_NE(page.find(">3D view</a>"), std::string::npos) << "report.html links no 3D view";
}

}  // namespace
}  // namespace pb
