// report.html: self-contained (no network references), failures first, capped gallery with
// embedded JPEGs, placeholders for missing images, escaped names; WriteResults writes all files.
#include "pipeline/results/report_html.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/check.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using nlohmann::json;

TEST(Base64, Rfc4648Vectors) {
  auto b64 = [](const std::string& s) { return Base64(reinterpret_cast<const unsigned char*>(s.data()), s.size()); };
  EXPECT_EQ(b64(""), "");
  EXPECT_EQ(b64("f"), "Zg==");
  EXPECT_EQ(b64("fo"), "Zm8=");
  EXPECT_EQ(b64("foo"), "Zm9v");
  EXPECT_EQ(b64("foob"), "Zm9vYg==");
  EXPECT_EQ(b64("fooba"), "Zm9vYmE=");
  EXPECT_EQ(b64("foobar"), "Zm9vYmFy");
  const unsigned char high[] = {0xff, 0xfe, 0x00};
  EXPECT_EQ(Base64(high, 3), "//4A");
}

json Record(const std::string& scenario, int trial, const std::string& planner, const std::string& outcome,
            const std::string& shape, const json& image) {
  return {{"scenario", scenario}, {"trial", trial}, {"seed", trial}, {"planner", planner}, {"clutter", false},
          {"target", "obj"}, {"target_shape", shape}, {"detected_shape", shape}, {"outcome", outcome},
          {"message", outcome == "success" ? "" : "it <fell> & rolled"}, {"image", image}};
}

TEST(ReportHtml, SelfContainedFailuresFirstAndCapped) {
  const auto dir = testing::ScratchDir("report_html");
  std::filesystem::create_directories(dir / "trials");
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(40, 160, 40));
  cv::rectangle(img, {100, 100}, {300, 300}, cv::Scalar(0, 0, 255), -1);
  ASSERT_TRUE(cv::imwrite((dir / "trials" / "a.png").string(), img));
  std::vector<json> recs;
  for (int i = 0; i < 8; ++i)
    recs.push_back(Record("s<1>", i, "p", i % 4 == 3 ? "slipped" : "success", i < 4 ? "box" : "sphere",
                          i == 5 ? json("trials/missing.png") : i == 6 ? json(nullptr) : json("trials/a.png")));
  const Summary s = Summarize(recs, {});
  ReportOptions o;
  o.max_gallery = 5;
  o.image_width = 160;
  const std::string html = ReportHtml(s, recs, dir, o);
  // Nothing is fetched: no external URLs in src/href, no scripts or stylesheets by link.
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);
  EXPECT_EQ(html.find("href="), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_NE(html.find(std::string("fill=\"") + kPlannerColours[0] + "\""), std::string::npos);
  // Names are escaped.
  EXPECT_EQ(html.find("s<1>"), std::string::npos);
  EXPECT_NE(html.find("s&lt;1&gt;"), std::string::npos);
  EXPECT_NE(html.find("it &lt;fell&gt; &amp; rolled"), std::string::npos);
  // Gallery: 5 of 8 shown, the two failures (trials 3 and 7) first.
  EXPECT_NE(html.find("Showing 5 of 8 records (2 failures)"), std::string::npos);
  const auto first = html.find("<figure>");
  ASSERT_NE(first, std::string::npos);
  const auto t3 = html.find("</b> trial 3 "), t7 = html.find("</b> trial 7 "), t0 = html.find("</b> trial 0 ");
  EXPECT_LT(t3, t7);
  EXPECT_LT(t7, t0);
  EXPECT_EQ(html.find("</b> trial 5 "), std::string::npos);  // cut by the cap (successes 0, 1, 2 shown)
  std::size_t figures = 0;
  for (auto p = html.find("<figure>"); p != std::string::npos; p = html.find("<figure>", p + 1)) ++figures;
  EXPECT_EQ(figures, 5u);
  // Embedded JPEGs at the requested width.
  EXPECT_NE(html.find("width=\"160\" height=\"120\" src=\"data:image/jpeg;base64,/9j/"), std::string::npos);
  // Missing and absent images are visible placeholders.
  o.max_gallery = 60;
  const std::string all = ReportHtml(s, recs, dir, o);
  EXPECT_NE(all.find("image missing or unreadable: trials/missing.png"), std::string::npos);
  EXPECT_NE(all.find("no image captured"), std::string::npos);
  o.jpeg_quality = 101;
  EXPECT_THROW(ReportHtml(s, recs, dir, o), CheckError);
}

TEST(ReportHtml, CappedGalleryShowsEveryScenarioAndPlanner) {
  std::vector<json> recs;
  for (const std::string sc : {"s1", "s2", "s3"})
    for (const std::string p : {"pa", "pb"})
      for (int i = 0; i < 10; ++i) recs.push_back(Record(sc, i, p, i == 9 && sc == "s3" ? "missed" : "success", "box", nullptr));
  ReportOptions o;
  o.max_gallery = 8;
  const std::string html = ReportHtml(Summarize(recs, {}), recs, testing::ScratchDir("report_cap"), o);
  // The two failures (trial 9 of s3 for both planners), then trial 0 of each of the six
  // (scenario, planner).
  const auto failure = html.find("<b>s3</b> trial 9 &middot; pa");
  ASSERT_NE(failure, std::string::npos);
  for (const std::string sc : {"s1", "s2", "s3"})
    for (const std::string p : {"pa", "pb"}) {
      const auto at = html.find("<b>" + sc + "</b> trial 0 &middot; " + p);
      EXPECT_NE(at, std::string::npos) << sc << " " << p;
      EXPECT_GT(at, failure);
    }
  EXPECT_EQ(html.find("</b> trial 1 "), std::string::npos);
}

TEST(WriteResults, WritesEveryFile) {
  const auto dir = testing::ScratchDir("write_results");
  std::vector<json> recs = {Record("a", 0, "p", "success", "box", nullptr),
                            Record("a", 1, "p", "missed", "box", nullptr)};
  SuccessThresholds t;
  t.command_line = 0.9;
  EXPECT_FALSE(WriteResults(recs, t, dir));
  for (const char* f : {"summary.json", "summary.md", "junit.xml", "report.html"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  t.command_line = 0.5;
  EXPECT_TRUE(WriteResults(recs, t, dir));
  EXPECT_THROW(WriteResults(recs, t, dir / "nope"), InputError);
}

}  // namespace
}  // namespace pb
