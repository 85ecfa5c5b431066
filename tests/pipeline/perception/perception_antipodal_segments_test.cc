// antipodal_segments (Rao et al.) on ray-cast frames: SOR hole filling, the weighted graph
// segmentation, truth labels, the RBF SVM on segment features, antipodal grasps and the
// planner's reasons.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "pipeline/core/check.h"
#include "pipeline/perception/antipodal_segments_planner.h"
#include "pipeline/perception/planner_support.h"
#include "tests/pipeline/perception/perception_geometry_pipeline.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using namespace pb::testing;
using Features = std::array<float, kSegmentFeatureCount>;

TEST(DepthSegmentation, SorFillsHolesOnAPlane) {
  RgbdFrame f = RenderBin({}, Eigen::Vector3d::Zero(), 41, 0.0);
  const cv::Mat truth = f.depth.clone();
  cv::Mat depth = f.depth.clone();
  depth(cv::Rect(300, 220, 24, 18)).setTo(std::numeric_limits<float>::quiet_NaN());
  std::mt19937_64 rng(1);
  std::uniform_int_distribution<int> u(250, 389), v(170, 309);
  for (int i = 0; i < 300; ++i) depth.at<float>(v(rng), u(rng)) = 0.0f;
  const cv::Rect roi(250, 170, 140, 140);
  int iterations = 0, holes = 0;
  const cv::Mat filled = FillDepthHoles(depth, roi, {}, &iterations, &holes);
  ASSERT_FALSE(filled.empty());
  EXPECT_GT(holes, 24 * 18);
  EXPECT_GT(iterations, 1);
  EXPECT_LT(iterations, HoleFillParams{}.max_iterations);
  double worst = 0.0;
  for (int y = 0; y < roi.height; ++y)
    for (int x = 0; x < roi.width; ++x)
      worst = std::max(worst, std::abs(static_cast<double>(filled.at<float>(y, x)) -
                                       truth.at<float>(roi.y + y, roi.x + x)));
  // Laplace interpolation is exact for depth that is linear in the pixel coordinates and
  // close for the floor's 1/z; the tolerance stops the iteration at 0.1 mm per sweep.
  EXPECT_LT(worst, 0.002);
  // A crop without any reading gives nothing to fill from.
  cv::Mat empty(50, 50, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  EXPECT_TRUE(FillDepthHoles(empty, cv::Rect(0, 0, 50, 50)).empty());
  EXPECT_THROW(FillDepthHoles(empty, cv::Rect(40, 40, 20, 20)), CheckError);
}

// Two boxes and a cylinder standing apart on the floor.
RgbdFrame ThreeObjects(std::uint64_t seed, double shift = 0.0) {
  SynthShape a = SynthBox({0.0, -0.09 + shift, 0.04}, {0.06, 0.05, 0.08}, 0.3);
  a.colour = {210, 40, 40};
  SynthShape b = SynthBox({0.02, 0.08 + shift, 0.03}, {0.08, 0.06, 0.06}, -0.2);
  b.colour = {40, 80, 210};
  SynthShape c = SynthCylinder({-0.06, 0.0 + shift, 0.05}, {0, 0, 1}, 0.03, 0.10);
  return RenderBin({a, b, c}, {0.0, 0.0, 0.03}, seed);
}

TEST(DepthSegmentation, SegmentsFollowTheObjects) {
  const RgbdFrame f = ThreeObjects(42);
  const DepthSegmentation seg = SegmentRgbdCrop(f, cv::Rect(120, 60, 400, 360));
  ASSERT_TRUE(seg.ok()) << seg.reason;
  const std::vector<int> labels = LabelSegmentsFromTruth(seg, f.instance_mask);
  ASSERT_EQ(labels.size(), seg.segments.size());
  // Every object is one segment that holds most of it (positive label).
  for (int id = 1; id <= 3; ++id) {
    const int visible = cv::countNonZero(InstanceMask(f, id)(seg.crop));
    bool found = false;
    for (std::size_t i = 0; i < seg.segments.size(); ++i) {
      int in = 0;
      for (int idx : seg.segments[i].pixels)
        in += f.instance_mask.at<std::uint16_t>(idx / f.depth.cols, idx % f.depth.cols) == id;
      if (in >= 0.7 * visible && in >= 0.9 * seg.segments[i].pixels.size()) {
        found = true;
        EXPECT_EQ(labels[i], 1);
      }
    }
    EXPECT_TRUE(found) << "object " << id << " has no segment of its own (" << seg.segments.size() << " segments)";
  }
  // The floor is not an object.
  int negatives = 0;
  for (int l : labels) negatives += l == -1;
  EXPECT_GE(negatives, 1);
  // Features are finite; width / height / area agree with the pixels.
  for (const DepthSegment& s : seg.segments) {
    for (float v : s.features) EXPECT_TRUE(std::isfinite(v));
    EXPECT_EQ(s.features[2], static_cast<float>(s.pixels.size()));
    EXPECT_EQ(s.features[0], static_cast<float>(s.bbox.width));
  }
}

TEST(DepthSegmentation, DepthWeightSeparatesSameColouredObjects) {
  // Two grey boxes in front of a grey floor: colour alone cannot tell them apart, depth can.
  SynthShape a = SynthBox({0.0, -0.05, 0.05}, {0.06, 0.05, 0.10});
  SynthShape b = SynthBox({0.0, 0.05, 0.05}, {0.06, 0.05, 0.10});
  a.colour = b.colour = {150, 150, 150};
  const RgbdFrame f = RenderBin({a, b}, {0.0, 0.0, 0.05}, 43);
  auto separated = [&](const GraphSegmentParams& p) {
    const DepthSegmentation seg = SegmentRgbdCrop(f, cv::Rect(160, 80, 320, 320), {}, p);
    const std::vector<int> labels = LabelSegmentsFromTruth(seg, f.instance_mask);
    int pos = 0;
    for (int l : labels) pos += l == 1;
    return pos;
  };
  EXPECT_EQ(separated(GraphSegmentParams{}), 2);
  GraphSegmentParams colour_only;
  colour_only.depth_weight = 0.0;
  colour_only.colour_weight = 1.0;
  EXPECT_LT(separated(colour_only), 2);
}

Features RandomFeatures(std::mt19937_64& rng, bool object) {
  std::normal_distribution<double> g(0.0, 1.0);
  // Objects: mid-sized, colourful, with height variation; artefacts: huge flat or tiny.
  Features f{};
  if (object) {
    f = {static_cast<float>(80 + 15 * g(rng)), static_cast<float>(90 + 15 * g(rng)),
         static_cast<float>(5000 + 1200 * g(rng)), static_cast<float>(60 + 15 * g(rng)),
         static_cast<float>(40 + 10 * g(rng)), static_cast<float>(40 + 10 * g(rng)),
         static_cast<float>(4e-4 + 1e-4 * g(rng)), static_cast<float>(8e-4 + 2e-4 * g(rng)),
         static_cast<float>(0.08 + 0.015 * g(rng))};
  } else {
    const bool big = g(rng) > 0;
    f = {static_cast<float>(big ? 350 + 40 * g(rng) : 12 + 3 * g(rng)),
         static_cast<float>(big ? 250 + 40 * g(rng) : 10 + 3 * g(rng)),
         static_cast<float>(big ? 60000 + 9000 * g(rng) : 80 + 20 * g(rng)),
         static_cast<float>(8 + 3 * g(rng)), static_cast<float>(2 + 1 * g(rng)),
         static_cast<float>(2 + 1 * g(rng)), static_cast<float>(big ? 6e-3 + 1e-3 * g(rng) : 1e-5),
         static_cast<float>(big ? 1e-5 : 1e-6), static_cast<float>(big ? 0.01 : 0.003)};
  }
  return f;
}

TEST(SegmentClassifier, RbfSvmSeparatesTwoSegmentClasses) {
  std::mt19937_64 rng(44);
  std::vector<Features> x;
  std::vector<int> y;
  for (int i = 0; i < 160; ++i) {
    const bool obj = i % 3 == 0;  // unbalanced, as in real crops
    x.push_back(RandomFeatures(rng, obj));
    y.push_back(obj ? 1 : -1);
  }
  const SegmentClassifier c = SegmentClassifier::Train(x, y);
  ASSERT_TRUE(c.trained());
  int correct = 0, total = 0;
  for (int i = 0; i < 300; ++i) {
    const bool obj = i % 2 == 0;
    const Features f = RandomFeatures(rng, obj);
    correct += c.Graspable(f) == obj;
    // The margin agrees with the decision.
    EXPECT_EQ(c.Margin(f) > 0, c.Graspable(f));
    ++total;
  }
  EXPECT_GE(correct, total * 97 / 100) << correct << " of " << total;
  // A NaN feature is never graspable.
  Features bad = RandomFeatures(rng, true);
  bad[4] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(c.Graspable(bad));

  // Save / load keeps the decisions.
  const auto dir = ScratchDir("segment_svm");
  c.Save(dir / "svm.yaml");
  const SegmentClassifier d = SegmentClassifier::Load(dir / "svm.yaml");
  for (int i = 0; i < 40; ++i) {
    const Features f = RandomFeatures(rng, i % 2 == 0);
    EXPECT_EQ(c.Graspable(f), d.Graspable(f));
    EXPECT_NEAR(c.Margin(f), d.Margin(f), 1e-4);
  }
  // Bad files and bad training sets are InputErrors naming what.
  EXPECT_THROW(SegmentClassifier::Load(dir / "missing.yaml"), InputError);
  { std::ofstream(dir / "bad.yaml") << "%YAML:1.0\n---\nformat: something-else\n"; }
  try {
    SegmentClassifier::Load(dir / "bad.yaml");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("format"), std::string::npos) << e.what();
  }
  EXPECT_THROW(SegmentClassifier::Train({x[0], x[1]}, {1, 1}), InputError);
  EXPECT_THROW(SegmentClassifier::Train({x[0]}, {1, -1}), InputError);
}

TEST(AntipodalGrasps, GraspsAcrossAnUprightCylinderRankedByCentroid) {
  const double r = 0.03;
  const Eigen::Vector3d c(0.0, 0.0, 0.05);
  const RgbdFrame f = RenderBin({SynthCylinder(c, {0, 0, 1}, r, 0.10)}, c, 45);
  std::vector<int> pixels;
  for (int i = 0; i < f.depth.rows * f.depth.cols; ++i)
    if (f.instance_mask.at<std::uint16_t>(i / f.depth.cols, i % f.depth.cols) == 1) pixels.push_back(i);
  std::mt19937_64 rng(3);
  const AntipodalResult a = AntipodalGrasps(f, pixels, MakeSceneCloud(f), GripperSpec{}, AntipodalParams{}, rng);
  ASSERT_TRUE(a.ok()) << a.reason;
  EXPECT_LE(static_cast<int>(a.handles.size()), AntipodalParams{}.wanted);
  // The vertical symmetry axis through the normal lines is the cylinder's axis, so the
  // completed object's centroid lies on it, at mid height.
  EXPECT_TRUE(a.axis_from_normals);
  EXPECT_LT((a.centroid_B - c).head<2>().norm(), 0.006);
  EXPECT_NEAR(a.centroid_B.z(), c.z(), 0.02);
  for (std::size_t i = 0; i < a.handles.size(); ++i) {
    const GraspHandle& h = a.handles[i];
    if (i > 0) {
      EXPECT_GE(a.handles[i - 1].score, h.score);
    }
    EXPECT_NEAR(h.score, -(h.position() - a.centroid_B).norm(), 1e-9);
    EXPECT_GE(h.width, AntipodalParams{}.min_width);
    EXPECT_LE(h.width, kRg2MaxOpening - 2 * AntipodalParams{}.width_margin + 1e-9);
    EXPECT_LE(h.approach().z(), 0.31);
    // Closing and approach orthogonal (a proper tool frame).
    EXPECT_NEAR(h.closing().dot(h.approach()), 0.0, 1e-9);
  }
  // The best grasps sit near the centroid; a horizontal one spans about the diameter.
  EXPECT_LT((a.handles.front().position() - a.centroid_B).norm(), 0.03);
  bool across = false;
  for (const GraspHandle& h : a.handles)
    across |= std::abs(h.closing().z()) < 0.3 && h.width > 1.5 * r && h.width < 2 * r + 0.012;
  EXPECT_TRUE(across);
}

std::vector<int> InstancePixels(const RgbdFrame& f, int id) {
  std::vector<int> pixels;
  for (int i = 0; i < f.depth.rows * f.depth.cols; ++i)
    if (f.instance_mask.at<std::uint16_t>(i / f.depth.cols, i % f.depth.cols) == id) pixels.push_back(i);
  return pixels;
}

TEST(AntipodalGrasps, SymmetryAxisOfASphereAndABoxSeenAtACorner) {
  for (const SynthShape& s : {SynthSphere({0.01, -0.02, 0.04}, 0.04),
                              SynthBox({0.01, -0.02, 0.04}, {0.06, 0.08, 0.08}, 0.7)}) {
    const RgbdFrame f = RenderBin({s}, s.X_BS.translation(), 47);
    std::mt19937_64 rng(4);
    const AntipodalResult a =
        AntipodalGrasps(f, InstancePixels(f, 1), MakeSceneCloud(f), GripperSpec{}, AntipodalParams{}, rng);
    EXPECT_TRUE(a.axis_from_normals);
    const Eigen::Vector2d truth = (a.R_BG.transpose() * s.X_BS.translation()).head<2>();
    EXPECT_LT((a.axis_G - truth).norm(), 0.008) << (s.kind == SynthShape::kBox ? "box" : "sphere");
    ASSERT_TRUE(a.ok()) << a.reason;
  }
}

TEST(AntipodalGrasps, OneFlatFaceKeepsTheBoundingBoxCentre) {
  // A box square to the camera: its front face's normal lines are parallel (up to noise),
  // so they cannot place the axis and the bounding box centre stays.
  const SynthShape s = SynthBox({0.0, 0.0, 0.04}, {0.05, 0.09, 0.08});
  const RgbdFrame f = RenderBin({s}, s.X_BS.translation(), 48);
  std::mt19937_64 rng(5);
  const AntipodalResult a =
      AntipodalGrasps(f, InstancePixels(f, 1), MakeSceneCloud(f), GripperSpec{}, AntipodalParams{}, rng);
  EXPECT_FALSE(a.axis_from_normals);
  EXPECT_LT((a.axis_G - a.box_G.center().head<2>()).norm(), 0.03);
}

// Trains a classifier on segments of ray-cast frames (truth labels), like train-antipodal.
std::shared_ptr<const SegmentClassifier> TrainOnSynthetic() {
  std::vector<Features> x;
  std::vector<int> y;
  for (int k = 0; k < 6; ++k) {
    const RgbdFrame f = ThreeObjects(50 + k, 0.02 * (k - 3));
    for (int id = 1; id <= 3; ++id) {
      const cv::Rect box = InstanceBox(f, id, 10);
      const int m = std::max(24, box.width / 4);
      const DepthSegmentation seg = SegmentRgbdCrop(f, GrowRect(box, m, f.depth.cols, f.depth.rows));
      const std::vector<int> labels = LabelSegmentsFromTruth(seg, f.instance_mask);
      for (std::size_t i = 0; i < seg.segments.size(); ++i) {
        x.push_back(seg.segments[i].features);
        y.push_back(labels[i]);
      }
    }
  }
  return std::make_shared<const SegmentClassifier>(SegmentClassifier::Train(x, y));
}

TEST(AntipodalSegmentsPlanner, PlansOnTheTargetsSegment) {
  const auto svm = TrainOnSynthetic();
  AntipodalSegmentsConfig cfg;
  cfg.detector = "truth_box";
  cfg.detector_options.instance_ids = {{"red", 1}, {"blue", 2}, {"can", 3}};
  AntipodalSegmentsPlanner planner(cfg, svm);
  const RgbdFrame f = ThreeObjects(60, 0.01);
  int planned = 0;
  for (const auto& [name, id] : cfg.detector_options.instance_ids) {
    std::mt19937_64 rng(7 + id);
    const PlanResult res = planner.Plan(f, name, GripperSpec{}, rng);
    if (res.handles.empty()) {
      ADD_FAILURE() << name << ": " << res.reason;
      continue;
    }
    ++planned;
    ASSERT_EQ(res.stage_seconds.size(), 4u);  // detector, segments, classifier, grasps
    EXPECT_EQ(res.stage_seconds[1].first, "segments");
    const auto& d = planner.last_debug();
    ASSERT_GE(d.chosen, 0);
    // The chosen segment is the target's.
    int in = 0;
    const auto& px = d.segmentation.segments[static_cast<std::size_t>(d.chosen)].pixels;
    for (int idx : px) in += f.instance_mask.at<std::uint16_t>(idx / f.depth.cols, idx % f.depth.cols) == id;
    EXPECT_GE(in, 0.8 * px.size()) << name;
    for (const GraspHandle& h : res.handles) {
      EXPECT_EQ(h.planner, "antipodal_segments");
      EXPECT_EQ(h.target, name);
    }
  }
  EXPECT_EQ(planned, 3);
}

TEST(AntipodalSegmentsPlanner, BadInputsGiveReasons) {
  const auto svm = TrainOnSynthetic();
  AntipodalSegmentsConfig cfg;
  cfg.detector = "truth_box";
  cfg.detector_options.instance_ids = {{"red", 1}};
  AntipodalSegmentsPlanner planner(cfg, svm);
  std::mt19937_64 rng(1);
  {
    const PlanResult res = planner.Plan(RgbdFrame{}, "red", GripperSpec{}, rng);
    EXPECT_TRUE(res.handles.empty());
    EXPECT_NE(res.reason.find("bad frame"), std::string::npos) << res.reason;
  }
  {
    RgbdFrame f = ThreeObjects(61);
    f.depth.setTo(std::numeric_limits<float>::quiet_NaN());
    const PlanResult res = planner.Plan(f, "red", GripperSpec{}, rng);
    EXPECT_TRUE(res.handles.empty());
    EXPECT_NE(res.reason.find("no depth reading"), std::string::npos) << res.reason;
  }
  {
    // Only a speck of the target has depth: the segment is too small to be an object.
    RgbdFrame f = ThreeObjects(62);
    cv::Mat keep = cv::Mat::zeros(f.depth.size(), CV_8UC1);
    const cv::Rect b = InstanceBox(f, 1, 0);
    keep(cv::Rect(b.x + b.width / 2, b.y + b.height / 2, 3, 3)).setTo(255);
    f.depth.setTo(std::numeric_limits<float>::quiet_NaN(), ~keep);
    const PlanResult res = planner.Plan(f, "red", GripperSpec{}, rng);
    EXPECT_TRUE(res.handles.empty());
    EXPECT_FALSE(res.reason.empty());
  }
  EXPECT_THROW(AntipodalSegmentsPlanner(cfg, nullptr), InputError);
  AntipodalSegmentsConfig no_file = cfg;
  EXPECT_THROW(AntipodalSegmentsPlanner{no_file}, InputError);
  no_file.svm_model = RepoPath("no/such/svm.yaml");
  EXPECT_THROW(AntipodalSegmentsPlanner{no_file}, InputError);
}

}  // namespace
}  // namespace pb
