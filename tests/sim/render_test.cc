// Off-screen rendering: metric depth, mask against the geometric truth, the camera pose,
// determinism, and settled random scenes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <set>

#include "pipeline/core/point_cloud.h"
#include "pipeline/core/random.h"
#include "sim/depth_noise.h"
#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "sim/truth.h"
#include "tests/test_data.h"

namespace pb {
namespace {

// A box of known size in the bin and a fixed camera inside the bin looking straight down
// at its top face from a known height.
const char* kTopDown = R"(name: top_down
rack: {pose: {xyz: [0.8, 0, 0]}, bottom: 0.45, rows: 3, target_row: 1, bin_height: 0.30}
camera:
  width: 320
  height: 240
  fy: 260
  fixed: {xyz: [0.96, 0.03, 0.768], rpy: [3.14159265358979, 0, 0]}
objects:
  - {name: slab, shape: box, size: [0.12, 0.10, 0.04], pose: {xyz: [-0.04, 0.03, 0.02]}}
target: slab
)";

struct Rendered {
  std::shared_ptr<const SimScene> scene;
  std::unique_ptr<SimState> state;
  RgbdFrame frame;
};

Rendered RenderScenario(const Scenario& s, std::uint64_t seed, bool fixed_camera) {
  Rendered r;
  r.scene = SimScene::Build(s);
  r.state = std::make_unique<SimState>(r.scene);
  PlaceAndSettle(*r.state, seed);
  Renderer renderer(*r.scene);
  std::mt19937_64 lights = DeriveRng(seed, RngStream::kLights);
  r.frame = renderer.Render(*r.state, fixed_camera ? r.scene->fixed_camera_id() : r.scene->wrist_camera_id(),
                            VaryLights(s, lights));
  return r;
}

TEST(Render, DepthIsMetric) {
  // The rack puts the floor of row 1 at 0.45 + 0.318 = 0.768 m; the camera sits 0.768 + ...
  Scenario s = ParseScenario(kTopDown, "top_down.yaml");
  // Camera 0.25 m above the bin floor, looking down (optical z = -world z).
  const double floor_z = 0.45 + (0.30 + 0.018);
  s.cell.camera.fixed->xyz = {0.8 + 0.20 - 0.04, 0.03, floor_z + 0.25};
  const Rendered r = RenderScenario(s, 1, true);
  const double expected = 0.25 - 0.04;  // to the slab's top face
  int n = 0;
  double worst = 0;
  for (int v = 0; v < r.frame.depth.rows; ++v)
    for (int u = 0; u < r.frame.depth.cols; ++u) {
      if (r.frame.instance_mask.at<std::uint16_t>(v, u) != 1) continue;
      // Interior of the top face only: stay 3 px clear of the silhouette.
      bool interior = true;
      for (int dv = -3; dv <= 3 && interior; ++dv)
        for (int du = -3; du <= 3 && interior; ++du) {
          const int vv = std::clamp(v + dv, 0, r.frame.depth.rows - 1), uu = std::clamp(u + du, 0, r.frame.depth.cols - 1);
          interior = r.frame.instance_mask.at<std::uint16_t>(vv, uu) == 1;
        }
      if (!interior) continue;
      ++n;
      worst = std::max(worst, std::abs(r.frame.depth.at<float>(v, u) - expected));
    }
  EXPECT_GT(n, 2000);
  EXPECT_LT(worst, 1e-3) << "depth of the slab's top face off by " << worst << " m";
  RecordProperty("worst_depth_error_m", std::to_string(worst));
  std::printf("worst depth error on the face: %.3g m over %d px\n", worst, n);
  // The floor around the slab is 0.25 m away.
  const float floor_depth = r.frame.depth.at<float>(5, 5);
  EXPECT_NEAR(floor_depth, 0.25, 1e-3);
}

TEST(Render, CameraPoseAndCloudAgreeWithTheWorld) {
  Scenario s = ParseScenario(kTopDown, "top_down.yaml");
  const double floor_z = 0.45 + (0.30 + 0.018);
  s.cell.camera.fixed->xyz = {0.96, 0.03, floor_z + 0.25};
  const Rendered r = RenderScenario(s, 1, true);
  // X_BC of the frame is the configured world pose seen from the robot base.
  const Eigen::Vector3d p_WC = r.scene->X_WB() * r.frame.X_BC.translation();
  EXPECT_NEAR((p_WC - s.cell.camera.fixed->xyz).norm(), 0, 1e-9);
  // Depth -> base-frame cloud: the slab's top face lies at its known height in the world.
  auto cloud = ToOrganizedCloud(r.frame, CloudFrame::kBase);
  ASSERT_EQ(static_cast<int>(cloud->width), r.frame.intrinsics.width);
  const double top_W = floor_z + 0.04;
  int n = 0;
  for (int v = 0; v < r.frame.depth.rows; v += 4)
    for (int u = 0; u < r.frame.depth.cols; u += 4) {
      if (r.frame.instance_mask.at<std::uint16_t>(v, u) != 1) continue;
      const auto& p = cloud->at(u, v);
      const Eigen::Vector3d p_W = r.scene->X_WB() * Eigen::Vector3d(p.x, p.y, p.z);
      if (std::abs(p_W.z() - top_W) < 2e-3) ++n;
      // And every point reprojects onto its own pixel.
      const Eigen::Vector2d uv = r.frame.intrinsics.Project(r.frame.X_BC.inverse() * Eigen::Vector3d(p.x, p.y, p.z));
      EXPECT_NEAR(uv.x(), u, 1e-3);
      EXPECT_NEAR(uv.y(), v, 1e-3);
    }
  EXPECT_GT(n, 100);
}

TEST(Render, MaskAgreesWithTruthBoxes) {
  // Unoccluded single objects: the mask box equals the projected box within 1 px.
  for (const char* name : {"single_box", "single_cylinder", "single_sphere"}) {
    const Scenario s = LoadScenario(testing::RepoPath(std::string("scenarios/") + name + ".yaml"));
    const Rendered r = RenderScenario(s, s.seed, false);
    const auto truth = ComputeTruth(*r.state, r.frame);
    ASSERT_EQ(truth.size(), 1u);
    const ObjectTruth& t = truth[0];
    ASSERT_GT(t.visible_pixels, 500) << name;
    EXPECT_NEAR(t.mask_box.u_min, t.projected_box.u_min, 1) << name;
    EXPECT_NEAR(t.mask_box.v_min, t.projected_box.v_min, 1) << name;
    EXPECT_NEAR(t.mask_box.u_max, t.projected_box.u_max, 1) << name;
    EXPECT_NEAR(t.mask_box.v_max, t.projected_box.v_max, 1) << name;
  }
  // Clutter: every visible mask lies inside its object's projected box.
  const Scenario s = LoadScenario(testing::RepoPath("scenarios/clutter.yaml"));
  const Rendered r = RenderScenario(s, s.seed, false);
  int visible = 0;
  for (const ObjectTruth& t : ComputeTruth(*r.state, r.frame)) {
    if (t.visible_pixels == 0) continue;
    ++visible;
    EXPECT_GE(t.mask_box.u_min, t.projected_box.u_min - 1) << t.name;
    EXPECT_GE(t.mask_box.v_min, t.projected_box.v_min - 1) << t.name;
    EXPECT_LE(t.mask_box.u_max, t.projected_box.u_max + 1) << t.name;
    EXPECT_LE(t.mask_box.v_max, t.projected_box.v_max + 1) << t.name;
  }
  EXPECT_GE(visible, 5);
}

// The mask-only render (target choice) is Render's mask: the same pixels, intrinsics and
// camera pose, in a cluttered scene where objects hide each other.
TEST(Render, InstanceMaskAloneEqualsTheFullRendersMask) {
  const Scenario s = LoadScenario(testing::RepoPath("scenarios/clutter.yaml"));
  const Rendered r = RenderScenario(s, s.seed, false);
  Renderer renderer(*r.scene);
  const Renderer::MaskView v = renderer.RenderInstanceMask(*r.state, r.scene->wrist_camera_id());
  ASSERT_EQ(v.instance_mask.size(), r.frame.instance_mask.size());
  ASSERT_EQ(v.instance_mask.type(), CV_16UC1);
  EXPECT_EQ(cv::countNonZero(v.instance_mask != r.frame.instance_mask), 0);
  std::set<int> ids;
  for (int y = 0; y < v.instance_mask.rows; ++y)
    for (int x = 0; x < v.instance_mask.cols; ++x) ids.insert(v.instance_mask.at<std::uint16_t>(y, x));
  EXPECT_GE(ids.size(), 6u);  // the background and at least five objects
  EXPECT_EQ(v.intrinsics.fx, r.frame.intrinsics.fx);
  EXPECT_EQ(v.intrinsics.cx, r.frame.intrinsics.cx);
  EXPECT_EQ(v.intrinsics.width, r.frame.intrinsics.width);
  EXPECT_TRUE(v.X_BC.isApprox(r.frame.X_BC, 1e-12));
  // A mask render between two full renders leaves the next full render as it was.
  std::mt19937_64 lights = DeriveRng(s.seed, RngStream::kLights);
  const RgbdFrame again = renderer.Render(*r.state, r.scene->wrist_camera_id(), VaryLights(s, lights));
  EXPECT_EQ(std::memcmp(again.rgb.data, r.frame.rgb.data, again.rgb.total() * again.rgb.elemSize()), 0);
}

TEST(Render, SameSeedSameImages) {
  const Scenario s = LoadScenario(testing::RepoPath("scenarios/default.yaml"));
  auto render = [&](std::uint64_t seed) {
    Rendered r = RenderScenario(s, seed, false);
    std::mt19937_64 noise = DeriveRng(seed, RngStream::kDepthNoise);
    ApplyDepthNoise(DepthNoiseProfile::kKinectV1, KinectV1NoiseConfig{}, r.frame.intrinsics, r.frame.rgb,
                    r.frame.depth, noise);
    return r;
  };
  const Rendered a = render(5), b = render(5), c = render(6);
  auto same = [](const cv::Mat& x, const cv::Mat& y) {
    return x.size() == y.size() && x.type() == y.type() &&
           std::memcmp(x.data, y.data, x.total() * x.elemSize()) == 0;
  };
  EXPECT_TRUE(same(a.frame.rgb, b.frame.rgb));
  EXPECT_TRUE(same(a.frame.depth, b.frame.depth));  // bitwise, NaNs included
  EXPECT_TRUE(same(a.frame.instance_mask, b.frame.instance_mask));
  EXPECT_FALSE(same(a.frame.rgb, c.frame.rgb));
}

TEST(Render, SettledRandomSceneIsInsideTheBinAndAtRest) {
  const Scenario s = LoadScenario(testing::RepoPath("scenarios/clutter.yaml"));
  auto scene = SimScene::Build(s);
  for (std::uint64_t seed : {1u, 2u}) {
    SimState state(scene);
    PlaceAndSettle(state, seed);
    for (int i = 0; i < static_cast<int>(scene->objects().size()); ++i) {
      const auto& o = scene->objects()[i];
      EXPECT_LT(state.ObjectSpeed(i), s.placement.rest_speed) << o.name;
      EXPECT_LT(state.ObjectAngularSpeed(i), s.placement.rest_angular) << o.name;
      const Eigen::Isometry3d X = state.ObjectPose(i);
      for (const auto& p : o.hull_points) ASSERT_TRUE(scene->bin().Contains(X * p, 0.006)) << o.name;
    }
  }
}

}  // namespace
}  // namespace pb

namespace pb {
namespace {

// The scenario sets the lights and the seed varies them: brighter lights give a brighter
// image, and with light_variation two seeds light the same scene differently.
TEST(Render, LightsFollowTheScenarioAndTheSeed) {
  Scenario s = LoadScenario(testing::RepoPath("scenarios/upright_can.yaml"));
  auto mean_of = [](const cv::Mat& rgb) { return cv::mean(rgb)[0] + cv::mean(rgb)[1] + cv::mean(rgb)[2]; };
  for (auto& l : s.lights) l.diffuse = 0.2;
  const double dim = mean_of(RenderScenario(s, 1, false).frame.rgb);
  for (auto& l : s.lights) l.diffuse = 0.9;
  const double bright = mean_of(RenderScenario(s, 1, false).frame.rgb);
  EXPECT_GT(bright, dim * 1.3);
  s.light_variation.intensity = 0.5;
  s.light_variation.position = 0.3;
  const Rendered a = RenderScenario(s, 1, false), b = RenderScenario(s, 2, false);
  // Same objects, same poses (explicit placement), different light.
  EXPECT_NE(mean_of(a.frame.rgb), mean_of(b.frame.rgb));
  EXPECT_EQ(cv::countNonZero(a.frame.instance_mask != b.frame.instance_mask), 0);
}

}  // namespace
}  // namespace pb
