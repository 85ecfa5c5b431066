#include "sim/trial_recorder.h"

#include "pipeline/core/check.h"

namespace pb {

TrialRecorder::TrialRecorder(SimWorld& world, Renderer& renderer, std::vector<RenderLight> lights)
    : world_(world), renderer_(renderer), lights_(std::move(lights)), view_(world.state()) {}

cv::Mat TrialRecorder::Tile() {
  return renderer_.RenderColour(world_.state(), world_.state().scene().record_camera_id(), lights_, kTileWidth,
                                kTileHeight);
}

void TrialRecorder::Observe(const char* event) {
  view_.Sample(world_.state());
  if (!event) return;
  const std::string e = event;
  // Before the close the last arm motion is the approach (observe and pre-grasp come first).
  if (!world_.at_close) {
    if (e == "arm") approach_ = Tile();
    return;
  }
  if (!closed_ && e == "close") {
    closed_ = true;
    close_ = Tile();
    return;
  }
  if (closed_ && e == "arm" && ++arms_after_close_ == 1) {
    lift_ = Tile();
    const SimScene& scene = world_.state().scene();
    const int w = scene.scenario().cell.camera.width, h = scene.scenario().cell.camera.height;
    after_lift_ = renderer_.RenderColour(world_.state(), scene.record_camera_id(), lights_, w, h);
  }
  if (closed_ && e == "hold") hold_ = Tile();
}

void TrialRecorder::Finish(const PickCycleResult& cycle, TrialResult& out) {
  view_.Sample(world_.state(), true);
  if (!cycle.frame.depth.empty()) view_.SetCloud(cycle.frame);
  view_.SetHandles(cycle.plan.handles, cycle.chosen_index);
  view_.SetInfo(out.scenario + " trial " + std::to_string(out.trial) + " (" + out.planner + ")", out.target, out.outcome);
  out.view = view_.ToJson();
  out.strip.clear();
  for (const auto& [label, img] : {std::pair<const char*, cv::Mat*>{"approach", &approach_}, {"close", &close_},
                                   {"lift", &lift_}, {"hold", &hold_}})
    if (!img->empty()) out.strip.emplace_back(label, *img);
  // A cycle that ended before the close still shows where the arm stopped.
  if (out.strip.empty() || !world_.at_close) out.strip.emplace_back("end", Tile());
  out.after_lift = after_lift_;
}

}  // namespace pb
