#include "pipeline/perception/quadric_handles_planner.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/perception/handle_overlay.h"
#include "pipeline/perception/planner_support.h"

namespace pb {

namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

QuadricHandlesPlanner::QuadricHandlesPlanner(QuadricHandlesConfig config)
    : config_(std::move(config)) {
  ValidateParams(config_.shells);
  ValidateParams(config_.clearance);
  PB_CHECK(config_.scene_stride >= 1, "quadric_handles: scene_stride = " << config_.scene_stride);
  PB_CHECK(config_.positions_per_handle >= 1,
           "quadric_handles: positions_per_handle = " << config_.positions_per_handle);
  PB_CHECK(config_.position_step > 0.0, "quadric_handles: position_step = " << config_.position_step);
  PB_CHECK(config_.max_handles >= 1, "quadric_handles: max_handles = " << config_.max_handles);
  detector_ = MakeDetector(config_.detector, config_.detector_options);
}

PlanResult QuadricHandlesPlanner::Plan(const RgbdFrame& frame, const std::string& target,
                                       const GripperSpec& gripper, std::mt19937_64& rng) {
  PlanResult out;
  debug_ = QuadricHandlesDebug{};
  StageClock clock(&out);
  const std::optional<Detection> detection = DetectOrSayWhy(frame, target, *detector_, rng, clock, out);
  if (!detection) return out;
  debug_.detection = detection;

  // Steps 1-5: shells in the box.
  debug_.shells = SearchShells(frame, detection->box, gripper.finger_thickness,
                               gripper.finger_width, gripper.max_opening, config_.shells, rng);
  clock.Mark("shells");
  if (debug_.shells.shells.empty()) {
    out.reason = "no shell: " + debug_.shells.reason;
    return out;
  }
  // Handles: aligned shells.
  debug_.handles = GroupShells(debug_.shells.shells, config_.shells);
  clock.Mark("handles");
  if (debug_.handles.empty()) {
    std::ostringstream os;
    os << "no handle: " << debug_.shells.shells.size() << " shell(s), no " << config_.shells.min_shells
       << " of them aligned (" << debug_.shells.stats.Summary() << ")";
    out.reason = os.str();
    return out;
  }

  // Tool poses, each checked for finger and hand clearance against the whole frame.
  const SceneCloud scene = MakeSceneCloud(frame, config_.scene_stride);
  const Eigen::Isometry3d& X_BC = frame.X_BC;
  const Eigen::Vector3d cam_B = X_BC.translation();
  const int most = static_cast<int>(debug_.handles.front().members.size());
  int candidates = 0, blocked = 0;
  struct Scored {
    GraspHandle h;
    int group;
  };
  std::vector<Scored> found;
  for (std::size_t gi = 0; gi < debug_.handles.size(); ++gi) {
    const ShellHandle& hd = debug_.handles[gi];
    const Eigen::Vector3d a = hd.axis;
    // Approach directions: those the member shells' gaps were found for, orthogonal to the
    // handle axis, the one nearest the camera's view first.
    std::vector<Eigen::Vector3d> dirs;
    for (int m : hd.members) {
      Eigen::Vector3d d = debug_.shells.shells[static_cast<std::size_t>(m)].approach;
      d -= d.dot(a) * a;
      if (d.norm() < 1e-6) continue;
      d.normalize();
      bool dup = false;
      for (const auto& e : dirs) dup = dup || e.dot(d) > std::cos(0.1);
      if (!dup) dirs.push_back(d);
    }
    const Eigen::Vector3d view = hd.centre.normalized();
    std::sort(dirs.begin(), dirs.end(), [&](const Eigen::Vector3d& x, const Eigen::Vector3d& y) {
      return x.dot(view) > y.dot(view);
    });
    const double width = 2 * hd.radius;
    const double insert = std::min(hd.radius, gripper.finger_depth / 2);
    const double opening = std::min(gripper.max_opening, width + 2 * config_.clearance.opening_margin);
    const double half_len = hd.length / 2;
    std::vector<double> offsets{0.0};
    for (int k = 1; static_cast<int>(offsets.size()) < config_.positions_per_handle; ++k) {
      if (k * config_.position_step > half_len + 1e-9) break;
      offsets.push_back(k * config_.position_step);
      if (static_cast<int>(offsets.size()) < config_.positions_per_handle)
        offsets.push_back(-k * config_.position_step);
    }
    for (double off : offsets) {
      for (const Eigen::Vector3d& d : dirs) {
        ++candidates;
        const Eigen::Vector3d tcp_C = hd.centre + off * a - d * (hd.radius - insert);
        const Eigen::Vector3d d_B = X_BC.linear() * d;
        const Eigen::Vector3d cl_B = X_BC.linear() * a.cross(d);
        const Eigen::Vector3d tcp_B = X_BC * tcp_C;
        GraspHandle h;
        h.X_BT = ToolFrame(tcp_B, d_B, cl_B);
        if (!HandleIsClear(h.X_BT, opening, scene, gripper, config_.clearance)) {
          ++blocked;
          continue;
        }
        const double view_angle =
            std::acos(std::clamp(d_B.dot((tcp_B - cam_B).normalized()), -1.0, 1.0));
        h.width = width;
        h.shape = Shape::kCylinder;
        h.planner = name();
        h.target = target;
        // More shells: a longer, better supported handle (ten Pas and Platt rank handles by
        // their number of shells); then a view-aligned approach and the handle's middle.
        h.score = static_cast<double>(hd.members.size()) / most - 0.3 * view_angle / (kPi / 2) -
                  0.1 * std::abs(off) / (half_len + config_.position_step);
        found.push_back({h, static_cast<int>(gi)});
        break;  // one approach per position: the best clear one
      }
    }
  }
  std::stable_sort(found.begin(), found.end(),
                   [](const Scored& x, const Scored& y) { return x.h.score > y.h.score; });
  for (const Scored& s : found) {
    if (static_cast<int>(out.handles.size()) >= config_.max_handles) break;
    out.handles.push_back(s.h);
  }
  clock.Mark("grasps");
  if (out.handles.empty()) {
    std::ostringstream os;
    os << "no grasp: " << debug_.handles.size() << " handle(s), " << candidates
       << " tool pose(s), " << blocked << " with a finger or the hand in the scene";
    out.reason = os.str();
  }
  return out;
}

cv::Mat DrawQuadricHandles(const RgbdFrame& frame, const QuadricHandlesDebug& debug,
                           const std::vector<GraspHandle>& handles, int max_handles) {
  RgbdFrame canvas = frame;
  canvas.rgb = frame.rgb.clone();
  if (debug.detection) cv::rectangle(canvas.rgb, debug.detection->box, cv::Scalar(255, 0, 0), 2);
  const CameraIntrinsics& k = frame.intrinsics;
  for (const CylindricalShell& s : debug.shells.shells) {
    const Eigen::Vector2d a = k.Project(s.centre - 0.015 * s.axis);
    const Eigen::Vector2d b = k.Project(s.centre + 0.015 * s.axis);
    cv::line(canvas.rgb, cv::Point2d(a.x(), a.y()), cv::Point2d(b.x(), b.y()), cv::Scalar(255, 140, 0), 1);
    const Eigen::Vector2d p = k.Project(s.sample);
    cv::circle(canvas.rgb, cv::Point2d(p.x(), p.y()), 2, cv::Scalar(0, 255, 255), -1);
  }
  for (int i = std::min<int>(max_handles, static_cast<int>(handles.size())) - 1; i >= 0; --i)
    canvas.rgb = DrawHandle(canvas, handles[static_cast<std::size_t>(i)], GripperSpec{},
                            i == 0 ? "shell" : "", i == 0 ? cv::Scalar(0, 255, 0) : cv::Scalar(0, 150, 0));
  return canvas.rgb;
}

}  // namespace pb
