// The histogram detector: depth blobs (support planes removed), hue-saturation templates
// trained from masked frames, the right blob among coloured blobs, the model file.
#include <gtest/gtest.h>

#include <fstream>

#include <nlohmann/json.hpp>

#include "pipeline/core/check.h"
#include "pipeline/perception/detector_factory.h"
#include "tests/pipeline/perception/perception_synthetic_frames.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using testing::MakeBinScene;
using testing::SyntheticScene;

const cv::Vec3b kRed(200, 40, 30), kGreen(40, 170, 60), kBlue(40, 60, 200);

// Two coloured blocks on the floor: red (object 1) and green (object 2).
SyntheticScene TwoBlocks(cv::Point red, cv::Point green, unsigned seed) {
  return MakeBinScene({{cv::Rect(red.x, red.y, 70, 60), kRed, 0.07, 0.f},
                       {cv::Rect(green.x, green.y, 60, 80), kGreen, 0.09, 0.f}},
                      seed);
}

HistogramDetectorModel TrainedModel() {
  HistogramDetectorModel model;
  const cv::Point reds[] = {{100, 300}, {400, 200}, {250, 350}};
  const cv::Point greens[] = {{400, 300}, {150, 150}, {500, 380}};
  for (int i = 0; i < 3; ++i) {
    const SyntheticScene s = TwoBlocks(reds[i], greens[i], 10 + i);
    model.AddExample(s.frame, "red_block", s.frame.instance_mask == 1);
    model.AddExample(s.frame, "green_block", s.frame.instance_mask == 2);
  }
  // A blue object that is not in the test frames.
  const SyntheticScene b = MakeBinScene({{cv::Rect(300, 250, 50, 50), kBlue, 0.05, 0.f}}, 20);
  model.AddExample(b.frame, "blue_block", b.frame.instance_mask == 1);
  return model;
}

TEST(DepthBlobs, FloorAndWallAreNotBlobs) {
  const SyntheticScene s = TwoBlocks({120, 200}, {380, 260}, 3);
  const BlobSegmentation seg = SegmentDepthBlobs(s.frame);
  EXPECT_GE(seg.planes.size(), 2u);  // floor and back wall
  ASSERT_EQ(seg.blobs.size(), 2u);
  // Largest first: the green block (60 x 80) then the red one (70 x 60), less a 1 px rim.
  EXPECT_LE((seg.blobs[0].box & cv::Rect(380, 260, 60, 80)).area(), 60 * 80);
  EXPECT_GT((seg.blobs[0].box & cv::Rect(380, 260, 60, 80)).area(), 0.85 * 60 * 80);
  EXPECT_GT((seg.blobs[1].box & cv::Rect(120, 200, 70, 60)).area(), 0.85 * 70 * 60);
  EXPECT_EQ(seg.labels.at<int>(230, 150), seg.blobs[1].label);
  EXPECT_EQ(seg.labels.at<int>(400, 50), 0);  // floor
  EXPECT_EQ(seg.labels.at<int>(20, 300), 0);  // wall

  const SyntheticScene empty = MakeBinScene({}, 4);
  EXPECT_TRUE(SegmentDepthBlobs(empty.frame).blobs.empty());
}

TEST(DepthBlobs, RegionOfInterestInTheBaseFrame) {
  SyntheticScene s = TwoBlocks({120, 200}, {380, 260}, 3);
  s.frame.X_BC = Eigen::Isometry3d::Identity();
  BlobParams p;
  // Keep only the right half of the image (x > 0 in the camera frame = base frame here).
  p.roi_B = Eigen::AlignedBox3d(Eigen::Vector3d(0.0, -5, 0), Eigen::Vector3d(5, 5, 5));
  const BlobSegmentation seg = SegmentDepthBlobs(s.frame, p);
  ASSERT_EQ(seg.blobs.size(), 1u);
  EXPECT_GT((seg.blobs[0].box & cv::Rect(380, 260, 60, 80)).area(), 0);
}

TEST(HistogramDetector, PicksTheBlobOfTheTargetsColour) {
  HistogramDetector det(TrainedModel());
  std::mt19937_64 rng(1);
  const SyntheticScene s = TwoBlocks({300, 320}, {120, 180}, 99);
  DetectResult r = det.Detect(s.frame, "red_block", rng);
  ASSERT_TRUE(r.detection) << r.reason;
  EXPECT_GT((r.detection->box & cv::Rect(300, 320, 70, 60)).area(), 0.85 * 70 * 60);
  EXPECT_EQ(r.detection->label, "red_block");
  EXPECT_GT(r.detection->score, 0.5);
  r = det.Detect(s.frame, "green_block", rng);
  ASSERT_TRUE(r.detection) << r.reason;
  EXPECT_GT((r.detection->box & cv::Rect(120, 180, 60, 80)).area(), 0.85 * 60 * 80);
  // The blue block is known but absent: no blob may be taken for it.
  r = det.Detect(s.frame, "blue_block", rng);
  EXPECT_FALSE(r.detection);
  EXPECT_NE(r.reason.find("none of 2 blobs"), std::string::npos) << r.reason;
  r = det.Detect(s.frame, "yellow_block", rng);
  EXPECT_NE(r.reason.find("no template of target 'yellow_block'"), std::string::npos);
  r = det.Detect(MakeBinScene({}, 5).frame, "red_block", rng);
  EXPECT_NE(r.reason.find("no object blob"), std::string::npos) << r.reason;
  // No instance mask is needed at detection time.
  SyntheticScene real = s;
  real.frame.instance_mask = cv::Mat();
  EXPECT_TRUE(det.Detect(real.frame, "red_block", rng).detection);
}

TEST(HistogramDetector, EuclideanMetricAlsoWorks) {
  HistogramDetectorParams p;
  p.metric = HistogramMetric::kEuclidean;
  p.max_distance = 0.8;
  HistogramDetector det(TrainedModel(), p);
  std::mt19937_64 rng(1);
  const SyntheticScene s = TwoBlocks({300, 320}, {120, 180}, 98);
  const DetectResult r = det.Detect(s.frame, "green_block", rng);
  ASSERT_TRUE(r.detection) << r.reason;
  EXPECT_GT((r.detection->box & cv::Rect(120, 180, 60, 80)).area(), 0.85 * 60 * 80);
}

TEST(HistogramDetectorModel, SaveLoadRoundTripAndFactory) {
  const HistogramDetectorModel model = TrainedModel();
  const auto path = testing::ScratchDir("hist_roundtrip") / "hist.json";
  model.Save(path);
  const HistogramDetectorModel back = HistogramDetectorModel::Load(path);
  EXPECT_EQ(back.Objects(), model.Objects());
  EXPECT_EQ(back.Examples("red_block"), 3);
  EXPECT_LT(cv::norm(back.Template("green_block"), model.Template("green_block")), 1e-6);
  DetectorOptions opt;
  opt.histogram_model = path;
  auto det = MakeDetector("histogram", opt);
  std::mt19937_64 rng(1);
  const SyntheticScene s = TwoBlocks({300, 320}, {120, 180}, 97);
  EXPECT_TRUE(det->Detect(s.frame, "red_block", rng).detection);
}

TEST(HistogramDetectorModel, MalformedFileNamesTheFileAndKey) {
  const auto dir = testing::ScratchDir("hist_malformed");
  TrainedModel().Save(dir / "good.json");
  std::ifstream in(dir / "good.json");
  nlohmann::json j = nlohmann::json::parse(in);
  j["objects"]["red_block"]["histogram"].erase(0);
  std::ofstream(dir / "short.json") << j.dump();
  try {
    HistogramDetectorModel::Load(dir / "short.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("short.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("objects.red_block.histogram"), std::string::npos)
        << e.what();
  }
  std::ofstream(dir / "junk.json") << "{ not json";
  try {
    HistogramDetectorModel::Load(dir / "junk.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("junk.json"), std::string::npos) << e.what();
  }
  DetectorOptions opt;
  opt.histogram_model = dir / "absent.json";
  EXPECT_THROW(MakeDetector("histogram", opt), InputError);
  HistogramDetectorModel m;
  const SyntheticScene s = TwoBlocks({300, 320}, {120, 180}, 97);
  EXPECT_THROW(m.AddExample(s.frame, "x", cv::Mat::zeros(480, 640, CV_8UC1)), InputError);
  EXPECT_THROW(HistogramDetector(HistogramDetectorModel{}), InputError);
}

}  // namespace
}  // namespace pb
