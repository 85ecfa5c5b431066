// pickbench render: settle a scenario and write one RGB-D frame with its truth.
#include <cstdio>
#include <optional>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/campaign/object_library.h"
#include "pipeline/core/camera_info.h"
#include "pipeline/core/check.h"
#include "pipeline/core/config.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/frame_preview.h"
#include "pipeline/core/image_io.h"
#include "pipeline/core/pcd_file.h"
#include "pipeline/core/point_cloud.h"
#include "pipeline/core/random.h"
#include "sim/depth_noise.h"
#include "sim/renderer.h"
#include "sim/target_choice.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "sim/truth.h"
#include "tools/commands.h"

namespace pb {
namespace {

struct RenderOptions {
  std::filesystem::path scenario;
  std::optional<std::string> seed;  // not given: the scenario's seed ("" is an error)
  std::string noise;   // empty: the scenario's camera.noise
  std::string camera = "wrist";
  std::filesystem::path cell;
  std::filesystem::path out;
};

// Through the checked writer: PCL's own writer maps the file, and a full disk is a SIGBUS.
void WritePcd(const std::filesystem::path& file, const pcl::PointCloud<pcl::PointXYZRGB>& cloud) {
  WritePcdBinary(file, cloud);
}

int RunRender(const RenderOptions& opt) {
  PrepareOutputFolder(opt.out, "--out");
  Scenario sc = LoadScenario(opt.scenario, CellOption(opt.cell));
  const std::uint64_t seed = opt.seed ? ParseSeedOption("--seed", *opt.seed) : sc.seed;
  sc = ScenarioForSeed(sc, seed);  // the objects of this seed's scene (library draws)
  if (!opt.noise.empty()) OverrideConfig(sc.cell.camera, "--noise", "noise", opt.noise);
  const DepthNoiseProfile noise = ParseDepthNoiseProfile(sc.cell.camera.noise);
  auto scene = SimScene::Build(sc);
  // A density gives the mass from the volume, known once the scene is built (truth.json's mass).
  for (std::size_t i = 0; i < sc.objects.size(); ++i) sc.objects[i].mass = scene->objects()[i].mass;
  int camera_id = scene->wrist_camera_id();
  if (opt.camera == "fixed") {
    if (scene->fixed_camera_id() < 0)
      throw InputError(sc.file.string() + ": --camera fixed needs camera.fixed in the scenario or its cell");
    camera_id = scene->fixed_camera_id();
  }
  SimState state(scene);
  const SettleReport settle = PlaceAndSettle(state, seed);
  Renderer renderer(*scene);
  // The target as a pick would choose it (among the objects the wrist camera sees enough of).
  std::string target;
  std::vector<int> all(scene->objects().size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  try {
    target = ChooseTarget(state, renderer, seed, all);
  } catch (const TargetHiddenError& e) {
    std::fprintf(stderr, "warning: %s\n", e.what());
    target = sc.target.random() ? "" : sc.target.name;
  }
  std::mt19937_64 light_rng = DeriveRng(seed, RngStream::kLights);
  RgbdFrame frame = renderer.Render(state, camera_id, VaryLights(sc, light_rng));
  std::mt19937_64 noise_rng = DeriveRng(seed, RngStream::kDepthNoise);
  ApplyDepthNoise(noise, DepthNoiseConfigFor(sc.cell.camera), frame.intrinsics, frame.rgb, frame.depth, noise_rng);

  const auto& out = opt.out;
  WriteRgbPng(out / "rgb.png", frame.rgb);
  WriteDepthPng16(out / "depth.png", frame.depth);
  cv::Mat mask8;
  frame.instance_mask.convertTo(mask8, CV_8U);
  auto write_png = [&](const std::string& name, const cv::Mat& img) {
    std::vector<uchar> bytes;
    if (!cv::imencode(".png", img, bytes)) throw IoError((out / name).string() + ": cannot encode");
    WriteFile(out / name, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  };
  write_png("mask.png", mask8);
  write_png("preview.png", MakeFramePreview(frame));
  auto cloud = ToOrganizedCloud(frame, CloudFrame::kCamera);
  // The PCD viewpoint carries the camera pose in the base frame.
  cloud->sensor_origin_ = Eigen::Vector4f(frame.X_BC.translation().x(), frame.X_BC.translation().y(),
                                          frame.X_BC.translation().z(), 0.0f);
  cloud->sensor_orientation_ = Eigen::Quaternionf(frame.X_BC.linear().cast<float>());
  WritePcd(out / "cloud.pcd", *cloud);
  WritePcd(out / "cloud_base.pcd", *ToOrganizedCloud(frame, CloudFrame::kBase));
  WriteCameraInfoYaml(out / "camera_info.yaml", frame.intrinsics, frame.camera_name);
  WriteFile(out / "scene.xml", scene->xml());
  for (const auto& [name, bytes] : scene->files()) {
    CreateDirectories((out / name).parent_path());
    WriteFile(out / name, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  }

  nlohmann::json truth = TruthToJson(ComputeTruth(state, frame), target, sc, seed);
  truth["noise"] = ToString(noise);
  truth["camera"] = frame.camera_name;
  truth["settle_time_s"] = settle.settle_time;
  const Eigen::Quaterniond q(frame.X_BC.linear());
  truth["camera_pose"] = {{"position", {frame.X_BC.translation().x(), frame.X_BC.translation().y(),
                                        frame.X_BC.translation().z()}},
                          {"quaternion", {q.w(), q.x(), q.y(), q.z()}},
                          {"convention", "optical frame (z forward, y down) in the robot base frame"}};
  WriteFile(out / "truth.json", truth.dump(2) + "\n", true);
  nlohmann::json cell = ConfigToJson(sc.cell);
  cell["file"] = sc.cell_file.string();
  WriteFile(out / "cell.json", cell.dump(2) + "\n", true);
  std::printf("rendered %s (seed %llu, %s depth, target %s) to %s\n", sc.name.c_str(),
              static_cast<unsigned long long>(seed), ToString(noise).c_str(), target.empty() ? "(none visible)" : target.c_str(),
              out.string().c_str());
  return kExitOk;
}

}  // namespace

CommandRunner AddRenderCommand(CLI::App& app) {
  auto o = std::make_shared<RenderOptions>();
  CLI::App* cmd = app.add_subcommand("render", "settle a scenario and write one RGB-D frame with its truth");
  cmd->add_option("scenario", o->scenario, "scenario YAML file")->required();
  cmd->add_option("--seed", o->seed, "scene seed (default: the scenario's seed)");
  cmd->add_option("--noise", o->noise, "depth noise profile: ideal | kinect_v1 (default: the scenario's)");
  cmd->add_option("--camera", o->camera, "wrist | fixed")->check(CLI::IsMember({"wrist", "fixed"}));
  cmd->add_option("--cell", o->cell, "cell file in place of the scenario's own (models/cells/NAME.yaml)");
  cmd->add_option("--out", o->out, "output directory")->required();
  return [cmd, o] { return cmd->parsed() ? RunRender(*o) : -1; };
}

}  // namespace pb
