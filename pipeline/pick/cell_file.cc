#include "pipeline/pick/cell_file.h"

#include <fstream>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"

namespace pb {

namespace {

// Reference for choosing among the IK branches of the observe pose: shoulder towards the rack
// (+x of the base), elbow up, wrist pointing forward and down.
const Ur10Joints kUr10ObserveReference =
    (Ur10Joints() << M_PI, -2.0, 1.9, -1.5, -M_PI / 2, 0.0).finished();

std::string Vec(const Eigen::Vector3d& v) {
  std::ostringstream os;
  os << v.x() << " " << v.y() << " " << v.z();
  return os.str();
}

}  // namespace

void ConfigSources::Add(const std::filesystem::path& file, const std::map<std::string, int>& lines) {
  for (const auto& [key, line] : lines) where_[key] = file.string() + ":" + std::to_string(line);
}

std::string ConfigSources::Where(const std::string& key, const std::filesystem::path& fallback) const {
  std::string k = key;
  while (!k.empty()) {
    const auto it = where_.find(k);
    if (it != where_.end()) return it->second + ": " + key;
    const auto cut = k.find_last_of(".[");
    k = cut == std::string::npos ? "" : k.substr(0, cut);
  }
  return fallback.string() + ": " + key;
}

std::filesystem::path DefaultCellPath() {
  return std::filesystem::path(PICKBENCH_MODELS_DIR) / "cells" / "default.yaml";
}

std::filesystem::path ResolveCellPath(const std::string& name_or_path) {
  const std::filesystem::path p(name_or_path);
  if (name_or_path.find('/') == std::string::npos && !p.has_extension())
    return std::filesystem::path(PICKBENCH_MODELS_DIR) / "cells" / (name_or_path + ".yaml");
  return p;
}

CellConfig LoadCell(const std::filesystem::path& file, ConfigSources* sources) {
  const std::string text = ReadConfigFile(file, "cell file");
  const YAML::Node root = ParseYamlText(text, file);
  std::map<std::string, int> lines;
  ConfigReader r(file, &lines);
  if (!root.IsDefined() || root.IsNull()) r.Fail(root, "(top level)", "the cell file is empty");
  CellConfig cell;
  cell.name = file.stem().string();
  r.Read(root, "", cell);
  if (sources) sources->Add(file, lines);
  return cell;
}

PickCell MakePickCell(const CellConfig& c, const std::string& where_observe) {
  PickCell cell;
  cell.X_WB = c.robot.base.ToIsometry();
  const Eigen::Isometry3d X_BW = cell.X_WB.inverse();
  cell.X_FC = c.camera.mount.ToIsometry();
  cell.robot = RobotCollisionModel::Ur10Rg2(cell.X_FC, c.camera.housing.size / 2, c.camera.housing.centre,
                                            c.gripper.extension.length, c.gripper.extension.radius);
  cell.robot.dh = c.robot.dh;
  cell.gripper = c.gripper.Spec();
  cell.safety = c.safety;

  // Obstacles in B, in the simulator's geom order: the pedestal, then the rack's boards.
  if (const auto ped = MakePedestal(c.robot)) {
    CellBox b;
    b.name = "pedestal";
    b.X_BO = X_BW * Eigen::Translation3d(ped->centre_W);
    b.half_extents = {ped->radius, ped->radius, ped->half_height};
    cell.geometry.boxes.push_back(b);
  }
  const RackGeometry rack = MakeRackGeometry(c.rack);
  for (CellBox b : rack.boxes) {
    b.X_BO = X_BW * rack.X_WR * b.X_BO;
    cell.geometry.boxes.push_back(std::move(b));
  }
  // The floor (z = 0 in W) must be horizontal in B for the check's floor plane.
  const Eigen::Vector3d up_B = X_BW.linear().col(2);
  if (up_B.z() < 1 - 1e-9)
    throw InputError("robot.base: the base is tilted against the floor (rpy " + Vec(c.robot.base.rpy) +
                     "); the cell collision check needs the floor horizontal in the base frame");
  cell.geometry.floor_z = (X_BW * Eigen::Vector3d::Zero()).z();
  cell.X_BN = X_BW * rack.X_WN;
  cell.bin_interior = rack.interior;

  if (c.robot.observe_q) {
    cell.observe_q = *c.robot.observe_q;
  } else {
    const ObserveConfig& ob = c.camera.observe;
    const Eigen::Vector3d dir = Eigen::AngleAxisd(ob.azimuth, Eigen::Vector3d::UnitZ()) *
                                Eigen::Vector3d(-std::cos(ob.elevation), 0, std::sin(ob.elevation));
    const Eigen::Vector3d p_NC = ob.look_at + ob.distance * dir;
    const Eigen::Vector3d z_C = -dir;
    Eigen::Vector3d y_C = -Eigen::Vector3d::UnitZ() + z_C.z() * z_C;  // image "down" ~ world down
    y_C.normalize();
    const Eigen::Matrix3d R_NC = (Eigen::Matrix3d() << y_C.cross(z_C), y_C, z_C).finished();
    const Eigen::Isometry3d X_WC = rack.X_WN * MakeIsometry(p_NC, R_NC);
    const Eigen::Isometry3d X_BF = X_BW * X_WC * cell.X_FC.inverse();
    const auto q = Ur10IkNearest(X_BF, kUr10ObserveReference, {}, c.robot.dh);
    if (!q)
      throw InputError(where_observe + ": the UR10 cannot reach the observe pose (camera at " +
                       Vec(X_WC.translation()) +
                       " m in the world); move the robot base, the rack or change camera.observe / "
                       "robot.observe_q");
    cell.observe_q = *q;
  }
  return cell;
}

}  // namespace pb
