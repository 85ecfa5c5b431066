// What a simulated trial records beyond the capture, so that a failure can be told apart as the
// planner's or the simulator's: the grasp from the recording camera (SimScene::record_camera_id)
// at the end of the approach, after the close, at the end of the lift and after the hold (a strip
// of 320 x 240 tiles), the frame after the lift at full size, and the 3D view's data (every moving
// body at 20 Hz of simulated time, the captured cloud, the planned handles).
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/campaign/trial_result.h"
#include "pipeline/pick/pick_cycle.h"
#include "sim/renderer.h"
#include "sim/scene_view_data.h"
#include "sim/sim_robot.h"

namespace pb {

class TrialRecorder {
 public:
  TrialRecorder(SimWorld& world, Renderer& renderer, std::vector<RenderLight> lights);
  // SimWorld's observer: nullptr after a physics step, else the motion that just ended
  // ("arm", "gripper", "close", "hold").
  void Observe(const char* event);
  // After the cycle: the strip, the frame after the lift and the view into `out`.
  void Finish(const PickCycleResult& cycle, TrialResult& out);

  static constexpr int kTileWidth = 320, kTileHeight = 240;

 private:
  cv::Mat Tile();
  SimWorld& world_;
  Renderer& renderer_;
  std::vector<RenderLight> lights_;
  ViewRecorder view_;
  cv::Mat approach_, close_, lift_, hold_, after_lift_;
  int arms_after_close_ = 0;
  bool closed_ = false;
};

}  // namespace pb
