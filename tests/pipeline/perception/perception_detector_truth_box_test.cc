// The truth_box detector: inflation, jitter and miss statistics, determinism, reasons.
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/core/check.h"
#include "pipeline/perception/detector_factory.h"
#include "pipeline/core/random.h"

namespace pb {
namespace {

RgbdFrame MaskFrame() {
  RgbdFrame f;
  f.rgb = cv::Mat::zeros(480, 640, CV_8UC3);
  f.depth = cv::Mat(480, 640, CV_32FC1, cv::Scalar(0.8));
  f.instance_mask = cv::Mat::zeros(480, 640, CV_16UC1);
  f.instance_mask(cv::Rect(100, 100, 80, 60)).setTo(2);  // the target, object index 1
  f.instance_mask(cv::Rect(180, 100, 40, 60)).setTo(1);  // a neighbour
  f.instance_mask(cv::Rect(600, 440, 40, 40)).setTo(3);  // in the corner
  return f;
}

const std::map<std::string, int> kIds = {{"a", 1}, {"target", 2}, {"corner", 3}, {"gone", 4}};

TEST(TruthBoxDetector, InflationWithoutJitterIsExact) {
  TruthBoxDetector det(kIds, TruthBoxParams{0.25, 0.0, 0.0, 20});
  std::mt19937_64 rng = DeriveRng(1, RngStream::kDetector);
  const DetectResult r = det.Detect(MaskFrame(), "target", rng);
  ASSERT_TRUE(r.detection) << r.reason;
  // 80 x 60 centred at (140, 130) grown by 25 %: 100 x 75.
  EXPECT_EQ(r.detection->box, cv::Rect(90, 93, 100, 75));
  EXPECT_EQ(r.detection->label, "target");
  EXPECT_NEAR(r.detection->score, (80.0 * 60.0) / (100.0 * 75.0), 1e-9);  // IoU
  // The inflated box takes in part of the neighbour, as the weak detector should.
  EXPECT_GT((r.detection->box & cv::Rect(180, 100, 40, 60)).area(), 0);

  TruthBoxDetector exact(kIds, TruthBoxParams{0.0, 0.0, 0.0, 20});
  EXPECT_EQ(exact.Detect(MaskFrame(), "target", rng).detection->box, cv::Rect(100, 100, 80, 60));
  EXPECT_DOUBLE_EQ(exact.Detect(MaskFrame(), "target", rng).detection->score, 1.0);
}

TEST(TruthBoxDetector, JitterAndMissStatistics) {
  TruthBoxDetector det(kIds, TruthBoxParams{0.25, 0.1, 0.3, 20});
  std::mt19937_64 rng = DeriveRng(7, RngStream::kDetector);
  const RgbdFrame f = MaskFrame();
  const int n = 4000;
  int misses = 0;
  double sx = 0, sxx = 0, sy = 0, syy = 0;
  double max_dx = 0, max_dy = 0;
  for (int i = 0; i < n; ++i) {
    const DetectResult r = det.Detect(f, "target", rng);
    if (!r.detection) {
      ++misses;
      EXPECT_NE(r.reason.find("missed on purpose"), std::string::npos) << r.reason;
      continue;
    }
    const cv::Rect& b = r.detection->box;
    EXPECT_NEAR(b.width, 100, 1);
    EXPECT_NEAR(b.height, 75, 1);
    const double dx = b.x + 0.5 * b.width - 140.0, dy = b.y + 0.5 * b.height - 130.0;
    max_dx = std::max(max_dx, std::abs(dx));
    max_dy = std::max(max_dy, std::abs(dy));
    sx += dx, sxx += dx * dx, sy += dy, syy += dy * dy;
  }
  EXPECT_NEAR(static_cast<double>(misses) / n, 0.3, 0.03);
  const double m = n - misses;
  // Uniform in +-0.1 x size: +-8 px and +-6 px, standard deviation a / sqrt(3).
  EXPECT_LE(max_dx, 8.0 + 1.0);
  EXPECT_LE(max_dy, 6.0 + 1.0);
  EXPECT_GT(max_dx, 6.5);
  EXPECT_NEAR(sx / m, 0.0, 0.5);
  EXPECT_NEAR(sy / m, 0.0, 0.5);
  EXPECT_NEAR(std::sqrt(sxx / m), 8.0 / std::sqrt(3.0), 0.4);
  EXPECT_NEAR(std::sqrt(syy / m), 6.0 / std::sqrt(3.0), 0.4);
}

TEST(TruthBoxDetector, SameSeedSameBoxesOtherSeedOtherBoxes) {
  TruthBoxDetector det(kIds, TruthBoxParams{0.3, 0.2, 0.2, 20});
  const RgbdFrame f = MaskFrame();
  auto run = [&](std::uint64_t seed) {
    std::mt19937_64 rng = DeriveRng(seed, RngStream::kDetector);
    std::vector<cv::Rect> boxes;
    for (int i = 0; i < 50; ++i) {
      const DetectResult r = det.Detect(f, i % 5 == 0 ? "gone" : "target", rng);
      boxes.push_back(r.detection ? r.detection->box : cv::Rect());
    }
    return boxes;
  };
  EXPECT_EQ(run(11), run(11));
  EXPECT_NE(run(11), run(12));
}

TEST(TruthBoxDetector, ClipsToTheImage) {
  TruthBoxDetector det(kIds, TruthBoxParams{0.5, 0.0, 0.0, 20});
  std::mt19937_64 rng(3);
  const DetectResult r = det.Detect(MaskFrame(), "corner", rng);
  ASSERT_TRUE(r.detection);
  EXPECT_EQ(r.detection->box, cv::Rect(590, 430, 50, 50));
}

TEST(TruthBoxDetector, ReasonsForNoDetection) {
  TruthBoxDetector det(kIds);
  std::mt19937_64 rng(3);
  RgbdFrame f = MaskFrame();
  DetectResult r = det.Detect(f, "gone", rng);
  EXPECT_FALSE(r.detection);
  EXPECT_NE(r.reason.find("not visible"), std::string::npos) << r.reason;
  r = det.Detect(f, "nobody", rng);
  EXPECT_NE(r.reason.find("unknown target 'nobody'"), std::string::npos) << r.reason;
  f.instance_mask(cv::Rect(100, 100, 80, 60)).setTo(0);
  f.instance_mask(cv::Rect(100, 100, 4, 4)).setTo(2);  // 16 pixels < 20
  EXPECT_NE(det.Detect(f, "target", rng).reason.find("not visible"), std::string::npos);
  f.instance_mask = cv::Mat();
  r = det.Detect(f, "target", rng);
  EXPECT_NE(r.reason.find("no instance mask"), std::string::npos) << r.reason;
  f.instance_mask = cv::Mat::zeros(480, 640, CV_8UC1);
  EXPECT_THROW(det.Detect(f, "target", rng), InputError);
}

TEST(TruthBoxDetector, BadParamsAndFactory) {
  EXPECT_THROW(TruthBoxDetector(kIds, TruthBoxParams{-0.1, 0.1, 0.0, 20}), InputError);
  EXPECT_THROW(TruthBoxDetector(kIds, TruthBoxParams{0.25, 0.1, 1.5, 20}), InputError);
  EXPECT_THROW(TruthBoxDetector({{"x", 0}}), InputError);
  DetectorOptions opt;
  EXPECT_THROW(MakeDetector("truth_box", opt), InputError);
  opt.instance_ids = kIds;
  EXPECT_EQ(MakeDetector("truth_box", opt)->name(), "truth_box");
  try {
    MakeDetector("rcnn", opt);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("histogram truth_box"), std::string::npos) << e.what();
  }
  EXPECT_THROW(MakeDetector("histogram", opt), InputError);  // no model file
}

}  // namespace
}  // namespace pb
