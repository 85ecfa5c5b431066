#include "sim/validation_sim.h"

#include <mujoco/mujoco.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "pipeline/campaign/campaign.h"
#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "sim/scene.h"
#include "sim/sim_backend.h"

namespace pb {
namespace {

std::string ObjectYaml(const ValidationObject& o, const std::string& pose, const Placement& at) {
  const Eigen::Isometry3d X_NO = RestingPose(o, pose, at);
  const Eigen::Vector3d rpy = X_NO.linear().eulerAngles(2, 1, 0).reverse();
  std::ostringstream os;
  os.precision(9);
  os << "  - name: " << o.name << "\n    shape: " << ToString(o.shape) << "\n";
  if (o.shape == Shape::kBox) os << "    size: [" << o.size.x() << ", " << o.size.y() << ", " << o.size.z() << "]\n";
  if (o.shape != Shape::kBox) os << "    radius: " << o.radius << "\n";
  if (o.shape == Shape::kCylinder) os << "    height: " << o.height << "\n";
  os << "    mass: " << o.mass << "\n    color: [0.8, 0.25, 0.15]\n";
  // 1 mm above the floor: the scene settles it.
  os << "    pose: {xyz: [" << X_NO.translation().x() << ", " << X_NO.translation().y() << ", "
     << X_NO.translation().z() + 0.001 << "], rpy: [" << rpy.x() << ", " << rpy.y() << ", " << rpy.z() << "]}\n";
  return os.str();
}

// A scenario with just a placeholder object, for the inverse dynamics.
std::string PlaceholderScenario(const std::filesystem::path& cell_file) {
  return "name: validation_dynamics\ncell: " + cell_file.string() +
         "\nobjects:\n  - {name: placeholder, shape: sphere, radius: 0.02, mass: 0.05, pose: {xyz: [0, 0, 0.021]}}\n"
         "target: placeholder\n";
}

}  // namespace

std::vector<SimPickResult> RunSimulatedPicks(const std::filesystem::path& cell_file,
                                             const std::vector<SimPickRequest>& requests,
                                             const std::filesystem::path& dir, int jobs) {
  std::vector<SimPickResult> out;
  if (requests.empty()) return out;
  CreateDirectories(dir);
  CampaignOptions opt;
  opt.backend = MakeSimBackend();
  opt.planners = {"oracle"};
  opt.trials = 1;
  opt.seed = 1;
  opt.jobs = jobs;
  opt.write_images = false;
  opt.write_reports = false;
  std::map<std::string, std::size_t> by_name;
  for (std::size_t i = 0; i < requests.size(); ++i) {
    const SimPickRequest& r = requests[i];
    char name[160];
    std::snprintf(name, sizeof name, "pick_%s_%s_x%+04.0f_y%+04.0f_h%03.0f", r.object->name.c_str(), r.pose.c_str(),
                  r.at.x * 1000, r.at.y * 1000, r.at.heading * 180 / M_PI);
    std::string n = name;
    for (char& c : n)
      if (c == '+') c = 'p';
      else if (c == '-') c = 'm';
    const std::filesystem::path file = dir / (n + ".yaml");
    std::string text = "# Written by `pickbench validate`: one test object on the bin floor.\nname: " + n +
                       "\nseed: 1\ncell: " + std::filesystem::absolute(cell_file).string() +
                       "\nplacement: {mode: explicit}\nobjects:\n" + ObjectYaml(*r.object, r.pose, r.at) +
                       "target: " + r.object->name + "\n";
    WriteFile(file, text, true);
    opt.inputs.push_back(file);
    by_name[n] = i;
    out.push_back({r, file, "", ""});
  }
  opt.out = dir / "campaign";
  if (std::filesystem::exists(opt.out)) std::filesystem::remove_all(opt.out);
  const CampaignSummary s = RunCampaign(opt);
  for (const auto& rec : s.records) {
    const auto it = by_name.find(rec.value("scenario", std::string()));
    if (it == by_name.end()) continue;
    out[it->second].outcome = rec.value("outcome", std::string());
    out[it->second].message = rec.value("message", std::string());
  }
  for (const auto& r : out)
    PB_CHECK(!r.outcome.empty(), "the simulated pick " << r.scenario << " has no record");
  return out;
}

Ur10Joints MaxInverseDynamicsTorque(const std::filesystem::path& cell_file,
                                    const std::vector<const JointTrajectory*>& trajectories, double dt) {
  PB_CHECK(dt > 0, "dt " << dt);
  const Scenario sc = ParseScenario(PlaceholderScenario(std::filesystem::absolute(cell_file)), cell_file.parent_path() / "validation_dynamics.yaml");
  const std::shared_ptr<const SimScene> scene = SimScene::Build(sc);
  mjModel* m = mj_copyModel(nullptr, scene->model());
  PB_CHECK(m, "mj_copyModel failed");
  m->opt.disableflags |= mjDSBL_CONTACT | mjDSBL_PASSIVE;
  mjData* d = mj_makeData(m);
  Ur10Joints peak = Ur10Joints::Zero();
  for (const JointTrajectory* traj : trajectories) {
    if (!traj || traj->empty()) continue;
    const double T = traj->duration();
    const int n = std::max(1, static_cast<int>(std::ceil(T / dt)));
    for (int i = 0; i <= n; ++i) {
      const double t = T * i / n;
      const Ur10Joints q = traj->Position(t), qd = traj->Velocity(t), qdd = traj->Acceleration(t);
      mju_copy(d->qpos, m->qpos0, m->nq);
      mju_zero(d->qvel, m->nv);
      mju_zero(d->qacc, m->nv);
      for (int j = 0; j < 6; ++j) {
        d->qpos[scene->arm_qpos_adr()[j]] = q[j];
        d->qvel[scene->arm_dof_adr()[j]] = qd[j];
        d->qacc[scene->arm_dof_adr()[j]] = qdd[j];
      }
      mj_inverse(m, d);
      for (int j = 0; j < 6; ++j) peak[j] = std::max(peak[j], std::abs(d->qfrc_inverse[scene->arm_dof_adr()[j]]));
    }
  }
  mj_deleteData(d);
  mj_deleteModel(m);
  return peak;
}

}  // namespace pb
