// The pickbench command line. Exit codes: 0 success, 1 failure at run time (an unstable
// simulation, a failed pick), 2 bad input (a malformed scenario, a missing file).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>

#include "pipeline/camera_info.h"
#include "pipeline/check.h"
#include "pipeline/frame_preview.h"
#include "pipeline/image_io.h"
#include "pipeline/point_cloud.h"
#include "pipeline/random.h"
#include "sim/depth_noise.h"
#include "sim/renderer.h"
#include "sim/scenario.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "sim/truth.h"
#include <pcl/io/pcd_io.h>
#include <opencv2/imgcodecs.hpp>

namespace pb {
namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

struct RenderOptions {
  std::filesystem::path scenario;
  std::optional<unsigned long long> seed;
  std::string noise;   // empty: the scenario's camera.noise
  std::string camera = "wrist";
  std::filesystem::path out;
};

void WriteBytes(const std::filesystem::path& path, const void* data, std::size_t size) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream f(path, std::ios::binary);
  f.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!f) throw InputError(path.string() + ": cannot write");
}

int RunRender(const RenderOptions& opt) {
  Scenario sc = LoadScenario(opt.scenario);
  const std::uint64_t seed = opt.seed ? *opt.seed : sc.seed;
  const DepthNoiseProfile noise = ParseDepthNoiseProfile(opt.noise.empty() ? sc.camera.noise : opt.noise);
  auto scene = SimScene::Build(sc);
  int camera_id = scene->wrist_camera_id();
  if (opt.camera == "fixed") {
    if (scene->fixed_camera_id() < 0)
      throw InputError(sc.file.string() + ": --camera fixed needs camera.fixed in the scenario");
    camera_id = scene->fixed_camera_id();
  }
  SimState state(scene);
  const SettleReport settle = PlaceAndSettle(state, seed);
  Renderer renderer(*scene);
  std::mt19937_64 light_rng = DeriveRng(seed, RngStream::kLights);
  RgbdFrame frame = renderer.Render(state, camera_id, VaryLights(sc, light_rng));
  std::mt19937_64 noise_rng = DeriveRng(seed, RngStream::kDepthNoise);
  ApplyDepthNoise(noise, KinectV1NoiseConfig{}, frame.intrinsics, frame.rgb, frame.depth, noise_rng);

  const auto& out = opt.out;
  std::filesystem::create_directories(out);
  WriteRgbPng(out / "rgb.png", frame.rgb);
  WriteDepthPng16(out / "depth.png", frame.depth);
  cv::Mat mask8;
  frame.instance_mask.convertTo(mask8, CV_8U);
  if (!cv::imwrite((out / "mask.png").string(), mask8))
    throw InputError((out / "mask.png").string() + ": cannot write");
  if (!cv::imwrite((out / "preview.png").string(), MakeFramePreview(frame)))
    throw InputError((out / "preview.png").string() + ": cannot write");
  auto cloud = ToOrganizedCloud(frame, CloudFrame::kCamera);
  // The PCD viewpoint carries the camera pose in the base frame.
  cloud->sensor_origin_ = Eigen::Vector4f(frame.X_BC.translation().x(), frame.X_BC.translation().y(),
                                          frame.X_BC.translation().z(), 0.0f);
  cloud->sensor_orientation_ = Eigen::Quaternionf(frame.X_BC.linear().cast<float>());
  if (pcl::io::savePCDFileBinary((out / "cloud.pcd").string(), *cloud) != 0)
    throw InputError((out / "cloud.pcd").string() + ": cannot write");
  auto cloud_base = ToOrganizedCloud(frame, CloudFrame::kBase);
  if (pcl::io::savePCDFileBinary((out / "cloud_base.pcd").string(), *cloud_base) != 0)
    throw InputError((out / "cloud_base.pcd").string() + ": cannot write");
  WriteCameraInfoYaml(out / "camera_info.yaml", frame.intrinsics, frame.camera_name);
  WriteBytes(out / "scene.xml", scene->xml().data(), scene->xml().size());
  for (const auto& [name, bytes] : scene->files()) WriteBytes(out / name, bytes.data(), bytes.size());

  nlohmann::json truth = TruthToJson(ComputeTruth(state, frame), settle.target, sc, seed);
  truth["noise"] = ToString(noise);
  truth["camera"] = frame.camera_name;
  truth["settle_time_s"] = settle.settle_time;
  const Eigen::Quaterniond q(frame.X_BC.linear());
  truth["camera_pose"] = {{"position", {frame.X_BC.translation().x(), frame.X_BC.translation().y(),
                                        frame.X_BC.translation().z()}},
                          {"quaternion", {q.w(), q.x(), q.y(), q.z()}},
                          {"convention", "optical frame (z forward, y down) in the robot base frame"}};
  std::ofstream(out / "truth.json") << truth.dump(2) << "\n";
  std::printf("rendered %s (seed %llu, %s depth, target %s) to %s\n", sc.name.c_str(),
              static_cast<unsigned long long>(seed), ToString(noise).c_str(),
              settle.target.c_str(), out.string().c_str());
  return kExitOk;
}

}  // namespace
}  // namespace pb

int main(int argc, char** argv) {
  CLI::App app{"pickbench: simulation-driven test harness for vision-based bin picking"};
  app.require_subcommand(1);
  pb::RenderOptions render;
  CLI::App* cmd = app.add_subcommand("render", "settle a scenario and write one RGB-D frame with its truth");
  cmd->add_option("scenario", render.scenario, "scenario YAML file")->required();
  cmd->add_option("--seed", render.seed, "scene seed (default: the scenario's seed)");
  cmd->add_option("--noise", render.noise, "depth noise profile: ideal | kinect_v1 (default: the scenario's)")
      ->check(CLI::IsMember({"ideal", "kinect_v1"}));
  cmd->add_option("--camera", render.camera, "wrist | fixed")->check(CLI::IsMember({"wrist", "fixed"}));
  cmd->add_option("--out", render.out, "output directory")->required();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : pb::kExitBadInput;
  }
  try {
    if (cmd->parsed()) return pb::RunRender(render);
  } catch (const pb::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return pb::kExitBadInput;
  } catch (const pb::SimUnstableError& e) {
    std::fprintf(stderr, "error: unstable simulation: %s\n", e.what());
    return pb::kExitFailure;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return pb::kExitFailure;
  }
  return pb::kExitOk;
}
