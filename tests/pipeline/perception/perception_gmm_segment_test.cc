// The GMM stage: features, training from labelled frames, target segmentation inside a box,
// the model file.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <map>

#include <nlohmann/json.hpp>

#include "pipeline/core/check.h"
#include "pipeline/perception/features.h"
#include "pipeline/perception/gmm.h"
#include "tests/pipeline/perception/perception_synthetic_frames.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using testing::MakeBinScene;
using testing::SyntheticObject;
using testing::SyntheticScene;

const cv::Vec3b kRed(200, 40, 30), kBlue(40, 60, 200), kYellow(220, 200, 40);

// The target (object 1) between two neighbours that the inflated box also covers.
SyntheticScene Scene(int dx, int dy, unsigned seed, cv::Vec3b neighbour = kBlue,
                     float target_curvature = 30.f) {
  return MakeBinScene({{cv::Rect(250 + dx, 180 + dy, 80, 90), kRed, 0.08, target_curvature},
                       {cv::Rect(200 + dx, 180 + dy, 50, 110), neighbour, 0.06, 0.f},
                       {cv::Rect(330 + dx, 150 + dy, 60, 80), kYellow, 0.10, 0.f}},
                      seed);
}

cv::Rect Box(int dx, int dy) { return cv::Rect(215 + dx, 160 + dy, 150, 130); }

cv::Mat TargetMask(const RgbdFrame& f) {
  cv::Mat m = f.instance_mask == 1;
  return m;
}

double Accuracy(const TargetSegmentation& seg, const RgbdFrame& f, const cv::Rect& box) {
  const cv::Mat truth = TargetMask(f);
  int ok = 0, n = 0;
  for (int v = box.y; v < box.y + box.height; ++v)
    for (int u = box.x; u < box.x + box.width; ++u) {
      ++n;
      ok += (seg.mask.at<uchar>(v, u) != 0) == (truth.at<uchar>(v, u) != 0);
    }
  return static_cast<double>(ok) / n;
}

GmmObjectModel TrainRedUncached(cv::Vec3b neighbour, float target_curvature) {
  GmmTrainerParams params;
  params.fit.max_samples = 4000;  // keeps the test fast; the default is larger
  GmmTrainer trainer(params);
  const int offsets[][2] = {{0, 0}, {-40, 10}, {30, -20}, {60, 40}, {-70, -30}};
  unsigned seed = 1;
  for (const auto& o : offsets) {
    const SyntheticScene s = Scene(o[0], o[1], seed++, neighbour, target_curvature);
    const auto st =
        trainer.AddFrame(s.frame, Box(o[0], o[1]), "red_box", TargetMask(s.frame), s.curvature);
    EXPECT_EQ(st.target_pixels, 80 * 90);
    EXPECT_LE(st.target_kept, 1500);
  }
  EXPECT_EQ(trainer.Frames("red_box"), 5);
  return trainer.Train("red_box");
}

// Trained once per neighbour colour (training takes a fraction of a second).
const GmmObjectModel& TrainRed(cv::Vec3b neighbour = kBlue, float target_curvature = 30.f) {
  static std::map<int, GmmObjectModel> cache;
  const int key = neighbour[0] * 65536 + neighbour[1] * 256 + neighbour[2];
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, TrainRedUncached(neighbour, target_curvature)).first;
  return it->second;
}

TEST(GmmFeatures, HueSaturationAndCurvatureScaling) {
  SyntheticScene s = MakeBinScene({}, 1, 0);
  s.frame.rgb.at<cv::Vec3b>(10, 10) = cv::Vec3b(255, 0, 0);      // red: hue 0
  s.frame.rgb.at<cv::Vec3b>(10, 11) = cv::Vec3b(0, 255, 255);    // cyan: hue 180 deg
  s.frame.rgb.at<cv::Vec3b>(10, 12) = cv::Vec3b(255, 0, 8);      // red, just below 360 deg
  s.frame.rgb.at<cv::Vec3b>(10, 13) = cv::Vec3b(128, 128, 128);  // grey: s = 0
  s.curvature.at<float>(10, 10) = 25.f;
  s.curvature.at<float>(10, 11) = -100.f;
  s.curvature.at<float>(10, 12) = std::numeric_limits<float>::quiet_NaN();
  s.frame.depth.at<float>(10, 14) = std::numeric_limits<float>::quiet_NaN();
  const PixelFeatures f = ExtractFeatures(s.frame, cv::Rect(10, 10, 5, 1), s.curvature);
  ASSERT_EQ(f.values.rows, 4);  // the pixel without depth is left out
  EXPECT_EQ(f.box_pixels, 5);
  EXPECT_EQ(f.pixels[3], cv::Point(13, 10));
  // Default hue_offset 0.5: red sits in the middle, the cut at cyan.
  EXPECT_NEAR(f.values.at<float>(0, 0), 0.5f, 1e-6);
  EXPECT_NEAR(f.values.at<float>(0, 1), 1.0f, 1e-6);
  EXPECT_NEAR(f.values.at<float>(0, 2), 0.5f, 1e-6);  // 25 / 50
  EXPECT_NEAR(f.values.at<float>(1, 0), 0.0f, 1e-6);
  EXPECT_NEAR(f.values.at<float>(1, 2), 1.0f, 1e-6);  // |-100| / 50 clamps to 1
  EXPECT_NEAR(f.values.at<float>(2, 0), 0.5f, 0.02f); // both reds end up together
  EXPECT_TRUE(std::isnan(f.values.at<float>(2, 2)));
  EXPECT_NEAR(f.values.at<float>(3, 1), 0.0f, 1e-6);

  FeatureParams no_offset;
  no_offset.hue_offset = 0.0;
  const PixelFeatures g = ExtractFeatures(s.frame, cv::Rect(10, 10, 3, 1), s.curvature, no_offset);
  EXPECT_NEAR(g.values.at<float>(0, 0), 0.0f, 1e-6);
  EXPECT_GT(g.values.at<float>(2, 0), 0.97f);  // the other end of the cut
}

TEST(GmmFeatures, BadInputThrows) {
  SyntheticScene s = MakeBinScene({}, 1);
  EXPECT_THROW(ExtractFeatures(s.frame, cv::Rect(700, 10, 5, 5), s.curvature), InputError);
  EXPECT_THROW(ExtractFeatures(s.frame, cv::Rect(0, 0, 5, 5), cv::Mat::zeros(4, 4, CV_32FC1)),
               InputError);
  FeatureParams bad;
  bad.curvature_max = 0;
  EXPECT_THROW(ExtractFeatures(s.frame, cv::Rect(0, 0, 5, 5), s.curvature, bad), InputError);
}

TEST(GmmSegment, SeparatesTwoColoursInsideAnInflatedBox) {
  const GmmObjectModel m = TrainRed();
  EXPECT_GT(m.prior_target, 0.2);
  EXPECT_LT(m.prior_target, 0.6);
  EXPECT_GE(m.target.size(), 1);
  EXPECT_GE(m.background.size(), 2);  // floor, blue, yellow
  const SyntheticScene s = Scene(20, 15, 99);
  const cv::Rect box = Box(20, 15);
  const TargetSegmentation seg = SegmentTarget(m, s.frame, box, s.curvature);
  EXPECT_TRUE(seg.reason.empty());
  EXPECT_EQ(seg.classified, box.area());
  EXPECT_GT(Accuracy(seg, s.frame, box), 0.95);
  EXPECT_NEAR(seg.target, 80 * 90, 0.05 * 80 * 90);
  // Outside the box nothing is classified.
  EXPECT_EQ(seg.mask.at<uchar>(10, 10), 0);
  EXPECT_TRUE(std::isnan(seg.p_target.at<float>(10, 10)));
  EXPECT_GT(seg.p_target.at<float>(225, 290), 0.5f);
  EXPECT_LT(seg.p_target.at<float>(225, 240), 0.5f);
}

TEST(GmmSegment, CurvatureSeparatesObjectsOfTheSameColour) {
  // The neighbour is red too; only the depth curvature tells them apart.
  const GmmObjectModel m = TrainRed(kRed, 30.f);
  const SyntheticScene s = Scene(-10, 5, 77, kRed, 30.f);
  const cv::Rect box = Box(-10, 5);
  EXPECT_GT(Accuracy(SegmentTarget(m, s.frame, box, s.curvature), s.frame, box), 0.95);
  // Without curvature (colour only) the red neighbour is taken for the target.
  SyntheticScene blind = s;
  blind.curvature.setTo(std::numeric_limits<float>::quiet_NaN());
  const TargetSegmentation seg = SegmentTarget(m, blind.frame, box, blind.curvature);
  EXPECT_EQ(seg.colour_only, box.area());
  EXPECT_LT(Accuracy(seg, s.frame, box), 0.9);
}

TEST(GmmSegment, PriorsEnterAsInBayesRule) {
  // Target and background mixtures mirror each other about the pixel's features, so
  // p_t(x) = p_b(x) there and P_target must equal the prior of the target.
  SyntheticScene s = MakeBinScene({}, 1, 0);
  const cv::Rect px(300, 300, 1, 1);
  const PixelFeatures f = ExtractFeatures(s.frame, px, s.curvature);
  ASSERT_EQ(f.values.rows, 1);
  const Eigen::Vector3d x(f.values.at<float>(0, 0), f.values.at<float>(0, 1),
                          f.values.at<float>(0, 2));
  const Eigen::Vector3d delta(0.05, -0.02, 0.03);
  const Eigen::Matrix3d cov = 0.01 * Eigen::Matrix3d::Identity();
  GmmObjectModel m;
  m.name = "mirror";
  m.target = GaussianMixture({1.0}, {x + delta}, {cov});
  m.background = GaussianMixture({1.0}, {x - delta}, {cov});
  m.prior_target = 0.3;
  TargetSegmentation seg = SegmentTarget(m, s.frame, px, s.curvature);
  EXPECT_NEAR(seg.p_target.at<float>(300, 300), 0.3f, 1e-6);
  EXPECT_EQ(seg.target, 0);
  seg = SegmentTarget(m, s.frame, px, s.curvature, SegmentParams{0.7, 0.5});
  EXPECT_NEAR(seg.p_target.at<float>(300, 300), 0.7f, 1e-6);
  EXPECT_EQ(seg.target, 1);
  EXPECT_EQ(seg.mask.at<uchar>(300, 300), 255);
  // A threshold above the posterior rejects the pixel.
  seg = SegmentTarget(m, s.frame, px, s.curvature, SegmentParams{0.7, 0.75});
  EXPECT_EQ(seg.target, 0);
  EXPECT_THROW(SegmentTarget(m, s.frame, px, s.curvature, SegmentParams{0.0, 0.5}), InputError);
  // Elsewhere: P = pi_t N_t / (pi_t N_t + pi_b N_b), with equal covariances
  // N_t / N_b = exp(-0.5 (|y - mu_t|^2 - |y - mu_b|^2) / 0.01).
  s.frame.rgb.at<cv::Vec3b>(300, 301) = cv::Vec3b(150, 120, 100);
  const cv::Rect px2(301, 300, 1, 1);
  const PixelFeatures g = ExtractFeatures(s.frame, px2, s.curvature);
  const Eigen::Vector3d y(g.values.at<float>(0, 0), g.values.at<float>(0, 1),
                          g.values.at<float>(0, 2));
  const double ratio = std::exp(-0.5 *
                                ((y - x - delta).squaredNorm() - (y - x + delta).squaredNorm()) /
                                0.01);
  const double expect = 0.3 * ratio / (0.3 * ratio + 0.7);
  seg = SegmentTarget(m, s.frame, px2, s.curvature);
  EXPECT_NEAR(seg.p_target.at<float>(300, 301), expect, 1e-5);
  EXPECT_GT(std::abs(expect - 0.3), 0.01);  // the pixel really is off the mirror point
}

TEST(GmmSegment, NoDepthInTheBoxGivesAReason) {
  const GmmObjectModel m = TrainRed();
  SyntheticScene s = Scene(0, 0, 5);
  s.frame.depth(Box(0, 0)).setTo(std::numeric_limits<float>::quiet_NaN());
  const TargetSegmentation seg = SegmentTarget(m, s.frame, Box(0, 0), s.curvature);
  EXPECT_EQ(seg.classified, 0);
  EXPECT_NE(seg.reason.find("no pixel with valid depth"), std::string::npos) << seg.reason;
  EXPECT_EQ(cv::countNonZero(seg.mask), 0);
  EXPECT_THROW(SegmentTarget(m, s.frame, cv::Rect(-50, -50, 10, 10), s.curvature), InputError);
  EXPECT_THROW(SegmentTarget(GmmObjectModel{}, s.frame, Box(0, 0), s.curvature), InputError);
}

TEST(GmmTrainer, ErrorsNameTheObject) {
  GmmTrainer trainer;
  const SyntheticScene s = Scene(0, 0, 5);
  try {
    trainer.Train("ghost");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ghost"), std::string::npos);
  }
  EXPECT_THROW(trainer.AddFrame(s.frame, Box(0, 0), "x", cv::Mat(), s.curvature), InputError);
  EXPECT_THROW(trainer.AddFrame(s.frame, Box(0, 0), "x", TargetMask(s.frame), cv::Mat()),
               InputError);
  // A box with no target pixel: the background class only.
  trainer.AddFrame(s.frame, cv::Rect(0, 300, 100, 100), "floor_only", TargetMask(s.frame),
                   s.curvature);
  EXPECT_THROW(trainer.Train("floor_only"), InputError);
}

TEST(GmmModelSet, SaveLoadRoundTripGivesTheSameSegmentation) {
  GmmModelSet set;
  set.objects["red_box"] = TrainRed();
  const auto path = testing::ScratchDir("gmm_roundtrip") / "models.json";
  set.Save(path);
  const GmmModelSet back = GmmModelSet::Load(path);
  ASSERT_EQ(back.Names(), std::vector<std::string>{"red_box"});
  const GmmObjectModel& a = set.Get("red_box");
  const GmmObjectModel& b = back.Get("red_box");
  EXPECT_DOUBLE_EQ(a.prior_target, b.prior_target);
  ASSERT_EQ(a.target.size(), b.target.size());
  ASSERT_EQ(a.background.size(), b.background.size());
  for (int k = 0; k < a.background.size(); ++k) {
    EXPECT_NEAR(a.background.weights()[k], b.background.weights()[k], 1e-12);
    EXPECT_LT((a.background.means()[k] - b.background.means()[k]).norm(), 1e-12);
    EXPECT_LT((a.background.covariances()[k] - b.background.covariances()[k]).norm(), 1e-12);
  }
  const SyntheticScene s = Scene(10, 10, 42);
  const auto sa = SegmentTarget(a, s.frame, Box(10, 10), s.curvature);
  const auto sb = SegmentTarget(b, s.frame, Box(10, 10), s.curvature);
  EXPECT_EQ(cv::countNonZero(sa.mask != sb.mask), 0);
  try {
    back.Get("blue_box");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("blue_box"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("red_box"), std::string::npos);
  }
}

std::string LoadError(const std::filesystem::path& path) {
  try {
    GmmModelSet::Load(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(GmmModelSet, MalformedFilesNameTheFileAndTheKey) {
  GmmModelSet set;
  set.objects["red_box"] = TrainRed();
  const auto dir = testing::ScratchDir("gmm_malformed");
  set.Save(dir / "good.json");
  std::ifstream in(dir / "good.json");
  nlohmann::json j = nlohmann::json::parse(in);

  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return dir / name;
  };
  nlohmann::json no_cov = j;
  no_cov["objects"]["red_box"]["target"].erase("covariances");
  std::string e = LoadError(write("no_cov.json", no_cov.dump()));
  EXPECT_NE(e.find("no_cov.json"), std::string::npos) << e;
  EXPECT_NE(e.find("objects.red_box.target.covariances"), std::string::npos) << e;

  nlohmann::json bad_mean = j;
  bad_mean["objects"]["red_box"]["background"]["means"][0][1] = "x";
  e = LoadError(write("bad_mean.json", bad_mean.dump()));
  EXPECT_NE(e.find("bad_mean.json"), std::string::npos) << e;
  EXPECT_NE(e.find("objects.red_box.background.means[0][1]"), std::string::npos) << e;

  nlohmann::json not_pd = j;
  not_pd["objects"]["red_box"]["target"]["covariances"][0] = {{1, 0, 0}, {0, -1, 0}, {0, 0, 1}};
  e = LoadError(write("not_pd.json", not_pd.dump()));
  EXPECT_NE(e.find("not_pd.json"), std::string::npos) << e;
  EXPECT_NE(e.find("positive definite"), std::string::npos) << e;

  e = LoadError(write("truncated.json", j.dump().substr(0, 100)));
  EXPECT_NE(e.find("truncated.json"), std::string::npos) << e;
  EXPECT_NE(e.find("not valid JSON"), std::string::npos) << e;

  e = LoadError(dir / "missing.json");
  EXPECT_NE(e.find("missing.json"), std::string::npos) << e;

  nlohmann::json bad_prior = j;
  bad_prior["objects"]["red_box"]["prior_target"] = 1.5;
  e = LoadError(write("bad_prior.json", bad_prior.dump()));
  EXPECT_NE(e.find("objects.red_box.prior_target"), std::string::npos) << e;
}

}  // namespace
}  // namespace pb
