// report.html rendered by headless Chromium (Debian's `chromium`): the page loads from a file
// with no network, the screenshot has the window's size, is not blank and shows the bar chart's
// planner colours. Synthetic records and images, no simulation. Skipped without chromium.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/results/report_html.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using nlohmann::json;

std::string Chromium() {
  for (const char* c : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (std::filesystem::exists(c)) return c;
  return "";
}

// A bin seen from above with a few coloured objects and the handle drawn green or red.
cv::Mat SyntheticFrame(int index, bool success) {
  cv::Mat bgr(480, 640, CV_8UC3, cv::Scalar(70, 70, 70));
  cv::rectangle(bgr, {80, 40}, {560, 440}, cv::Scalar(150, 140, 130), -1);
  cv::rectangle(bgr, {80, 40}, {560, 440}, cv::Scalar(40, 40, 40), 6);
  const cv::Scalar colours[] = {{40, 40, 200}, {200, 120, 30}, {40, 200, 220}, {180, 60, 160}};
  for (int k = 0; k < 3; ++k) {
    const cv::Point c(160 + 130 * k + 10 * (index % 3), 160 + 60 * ((index + k) % 4));
    if ((index + k) % 2 == 0)
      cv::rectangle(bgr, c - cv::Point(45, 30), c + cv::Point(45, 30), colours[(index + k) % 4], -1);
    else
      cv::circle(bgr, c, 38, colours[(index + k) % 4], -1);
  }
  const cv::Scalar handle = success ? cv::Scalar(0, 220, 0) : cv::Scalar(0, 0, 230);
  const cv::Point t(200 + 10 * (index % 5), 200);
  cv::line(bgr, t - cv::Point(0, 50), t + cv::Point(0, 50), handle, 3);
  cv::circle(bgr, t, 6, handle, -1);
  return bgr;
}

// Two planners on three scenarios, 8 paired trials each, with a mix of outcomes.
std::vector<json> SyntheticRun(const std::filesystem::path& out) {
  std::vector<json> recs;
  const struct {
    const char* name;
    const char* shape;
    bool clutter;
  } scenarios[] = {{"single_box", "box", false}, {"single_cylinder", "cylinder", false},
                   {"clutter_mixed", "sphere", true}};
  const char* fails[] = {"slipped", "missed", "collision", "no_grasp"};
  int image = 0;
  for (const auto& sc : scenarios) {
    for (const std::string planner : {"oracle", "gmm_handles"}) {
      for (int i = 0; i < 8; ++i) {
        const bool weak = planner == "gmm_handles";
        const bool success = weak ? (i % 3 != 0) : (i != 5);
        const std::string rel = "trials/" + std::string(sc.name) + "/" + planner + "/" + std::to_string(i) + ".png";
        std::filesystem::create_directories((out / rel).parent_path());
        cv::imwrite((out / rel).string(), SyntheticFrame(image++, success));
        const std::string shape = sc.clutter ? (i % 2 ? "box" : "sphere") : sc.shape;
        recs.push_back({{"record_version", 1}, {"scenario", sc.name}, {"trial", i}, {"pick", 0},
                        {"declutter", false}, {"seed", 100 + i}, {"planner", planner}, {"clutter", sc.clutter},
                        {"target", shape + "_" + std::to_string(i)}, {"target_shape", shape},
                        {"detected_shape", shape}, {"outcome", success ? "success" : fails[i % 4]},
                        {"message", success ? "" : "synthetic failure"}, {"image", rel},
                        {"timings", {{"total_wall_s", 0.4}}}});
      }
    }
  }
  return recs;
}

// Pixels within `tol` of an "#rrggbb" colour (the screenshot is B, G, R).
int CountColour(const cv::Mat& bgr, const std::string& hex, int tol = 12) {
  const int r = std::stoi(hex.substr(1, 2), nullptr, 16), g = std::stoi(hex.substr(3, 2), nullptr, 16),
            b = std::stoi(hex.substr(5, 2), nullptr, 16);
  cv::Mat mask;
  cv::inRange(bgr, cv::Scalar(b - tol, g - tol, r - tol), cv::Scalar(b + tol, g + tol, r + tol), mask);
  return cv::countNonZero(mask);
}

TEST(ReportChromium, RendersChartTablesAndGallery) {
  const std::string chromium = Chromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed (tools/setup installs it)";
  const auto dir = testing::ScratchDir("report_chromium");
  const std::vector<json> recs = SyntheticRun(dir);
  SuccessThresholds t;
  t.suite_default = 0.8;
  EXPECT_FALSE(WriteResults(recs, t, dir));  // gmm_handles is below 80 %
  const auto html = dir / "report.html";
  ASSERT_TRUE(std::filesystem::exists(html));
  EXPECT_LT(std::filesystem::file_size(html), 2'000'000u);

  // As root in CI Chromium needs --no-sandbox; a fresh profile and HOME keep runs apart.
  const auto shot = dir / "shot.png";
  const std::string cmd = "HOME=" + (dir / "home").string() + " timeout 120 " + chromium +
                          " --headless --no-sandbox --disable-gpu --no-first-run --disable-background-networking"
                          " --disable-component-update --disable-sync --hide-scrollbars"
                          " --user-data-dir=" + (dir / "profile").string() + " --screenshot=" + shot.string() +
                          " --window-size=1280,2000 file://" + html.string() + " > " + (dir / "chromium.log").string() +
                          " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream log_file(dir / "chromium.log");
  const std::string log((std::istreambuf_iterator<char>(log_file)), std::istreambuf_iterator<char>());
  ASSERT_EQ(rc, 0) << cmd << "\n" << log;
  ASSERT_TRUE(std::filesystem::exists(shot)) << log;

  const cv::Mat img = cv::imread(shot.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty()) << shot;
  EXPECT_EQ(img.cols, 1280);
  EXPECT_EQ(img.rows, 2000);
  // Not blank: the page has dark text on white and coloured content.
  cv::Scalar mean, stddev;
  cv::meanStdDev(img, mean, stddev);
  EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 30.0) << "screenshot looks blank";
  // The bar chart is drawn: both planners' colours cover bar-sized areas.
  const int first = CountColour(img, kPlannerColours[0]), second = CountColour(img, kPlannerColours[1]);
  EXPECT_GT(first, 3000) << "planner colour " << kPlannerColours[0];
  EXPECT_GT(second, 3000) << "planner colour " << kPlannerColours[1];
  // The FAILED badge (#c62828) is shown, and gallery images (the bin's grey) are on the page.
  EXPECT_GT(CountColour(img, "#c62828"), 200);
  EXPECT_GT(CountColour(img, "#828c96", 10), 10000) << "no gallery images in the screenshot";
}

}  // namespace
}  // namespace pb
