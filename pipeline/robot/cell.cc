#include "pipeline/robot/cell.h"

#include <algorithm>

namespace pb {

void RackConfig::Validate(const ConfigCheck& c) const {
  c.Require(lip <= bin_height / 2, "lip",
            "must be at most half the bin height (" + std::to_string(bin_height / 2) + " m)");
  c.Require(target_row < rows, "target_row",
            "must be a row of the rack (0 to " + std::to_string(rows - 1) + ")");
  c.Require(target_column < columns, "target_column",
            "must be a column of the rack (0 to " + std::to_string(columns - 1) + ")");
}

void SafetyConfig::Validate(const ConfigCheck& c) const {
  c.Require(speed_fraction <= max_speed_fraction, "speed_fraction",
            "exceeds max_speed_fraction (" + std::to_string(max_speed_fraction) + ")");
  for (int i = 0; i < 6; ++i)
    c.Require(joint_lower[i] < joint_upper[i], "joint_lower",
              "joint " + std::to_string(i + 1) + ": lower limit must be below the upper one");
  for (int i = 0; i < 3; ++i)
    c.Require(workspace_min[i] < workspace_max[i], "workspace_min",
              std::string("axis ") + "xyz"[i] + ": must be below workspace_max");
}

void CameraConfig::Finish(const ConfigCheck& c) {
  if (!c.Has("model")) return;
  const CameraModel& m = FindCameraModel(model);
  if (!c.Has("width")) width = m.width;
  if (!c.Has("height")) height = m.height;
  if (!c.Has("fy")) fy = m.fy;
  if (!c.Has("noise")) noise = m.noise;
  if (!c.Has("min_range")) min_range = m.min_range;
  if (!c.Has("max_range")) max_range = m.max_range;
  if (!c.Has("housing")) housing = m.housing;
}

RackGeometry MakeRackGeometry(const RackConfig& rk) {
  RackGeometry g;
  const Eigen::Isometry3d X_WR = rk.pose.ToIsometry();
  g.X_WR = X_WR;
  const double t = rk.wall;
  const double total_w = rk.columns * rk.bin_width + (rk.columns + 1) * t;
  const double pitch = rk.bin_height + t;
  g.top = rk.bottom + rk.rows * pitch;  // top surface of the roof board
  const double depth = rk.bin_depth + t;  // interior plus back wall
  auto add = [&](const std::string& name, const Eigen::Vector3d& centre_R, const Eigen::Vector3d& half) {
    CellBox b;
    b.name = name;
    b.X_BO = Eigen::Isometry3d(Eigen::Translation3d(centre_R));  // in R here
    b.half_extents = half;
    g.boxes.push_back(std::move(b));
  };
  for (int r = 0; r <= rk.rows; ++r) {
    // Board r's top surface is the floor of bin row r (r == rows: the roof).
    const double z_top = rk.bottom + r * pitch;
    add("rack_shelf" + std::to_string(r), {depth / 2, 0, z_top - t / 2}, {depth / 2, total_w / 2, t / 2});
    if (r < rk.rows && rk.lip > 0)
      add("rack_lip" + std::to_string(r), {-t / 2, 0, z_top + rk.lip / 2}, {t / 2, total_w / 2, rk.lip / 2});
  }
  for (int c = 0; c <= rk.columns; ++c) {
    const double y = -total_w / 2 + t / 2 + c * (rk.bin_width + t);
    add("rack_side" + std::to_string(c), {depth / 2, y, g.top / 2}, {depth / 2, t / 2, g.top / 2});
  }
  add("rack_back", {depth - t / 2, 0, g.top / 2}, {t / 2, total_w / 2, g.top / 2});
  const double y_c = -total_w / 2 + t + rk.bin_width / 2 + rk.target_column * (rk.bin_width + t);
  const double z_f = rk.bottom + rk.target_row * pitch;
  g.p_RN = {rk.bin_depth / 2, y_c, z_f};
  g.X_WN = X_WR * Eigen::Translation3d(rk.bin_depth / 2, y_c, z_f);
  g.interior = {rk.bin_depth, rk.bin_width, rk.bin_height};
  return g;
}

std::optional<PedestalGeometry> MakePedestal(const RobotConfig& robot) {
  const double h = robot.base.xyz.z();
  if (!robot.pedestal || h <= 0.02) return std::nullopt;
  PedestalGeometry p;
  p.half_height = h / 2 - 0.001;
  p.centre_W = robot.base.xyz - Eigen::Vector3d(0, 0, h / 2);
  return p;
}

bool PickCell::BinContains(const Eigen::Vector3d& p_B, double tol) const {
  const Eigen::Vector3d p = X_BN.inverse() * p_B;
  return std::abs(p.x()) <= bin_interior.x() / 2 + tol && std::abs(p.y()) <= bin_interior.y() / 2 + tol &&
         p.z() >= -tol && p.z() <= bin_interior.z() + tol;
}

}  // namespace pb
