#include "pipeline/campaign/perturbation.h"

#include <random>
#include <sstream>

#include "pipeline/campaign/object_library.h"
#include "pipeline/core/check.h"
#include "pipeline/core/random.h"

namespace pb {

PerturbationConfig ParsePerturbation(const std::string& text, int draws) {
  PerturbationConfig c;
  YAML::Node map(YAML::NodeType::Map);
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) {
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      throw InputError("--perturb: '" + item + "': expected NAME=VALUE (friction, mass, size, mount, mount_angle, noise)");
    map[item.substr(0, eq)] = item.substr(eq + 1);
  }
  map["draws"] = std::to_string(draws);
  ConfigReader("--perturb").Read(map, "", c);
  if (!c.any()) throw InputError("--perturb: nothing to perturb (give e.g. friction=0.2)");
  return c;
}

Scenario PerturbScenario(const Scenario& nominal, const PerturbationConfig& c, std::uint64_t seed, int draw) {
  PB_CHECK(draw >= 1, "draw " << draw);
  // The scene's library draws first (as the trial would draw them for this seed), so that the
  // perturbation reaches drawn objects too; the result lists them as plain objects below, so
  // that the trial and the backend do not draw them again.
  Scenario s = ScenarioForSeed(nominal, seed);
  std::mt19937_64 rng = DeriveRng(seed, RngStream::kPerturbation, static_cast<std::uint64_t>(draw));
  auto factor = [&](double half) { return 1.0 + std::uniform_real_distribution<double>(-half, half)(rng); };
  auto offset = [&](double half) { return std::uniform_real_distribution<double>(-half, half)(rng); };
  // A fixed number of draws per object and for the camera, whatever is perturbed, so that
  // turning one quantity on does not change the draws of the others.
  for (ObjectConfig& o : s.objects) {
    const double f = factor(c.friction), m = factor(c.mass), k = factor(c.size);
    o.friction_scale *= f;  // on the material's or the given coefficient, in the scene builder
    o.mass *= m;
    o.size *= k;
    o.radius *= k;
    o.height *= k;
    o.mesh_scale.value *= k;
  }
  Eigen::Vector3d dt, da;
  for (int i = 0; i < 3; ++i) dt[i] = offset(c.mount);
  for (int i = 0; i < 3; ++i) da[i] = offset(c.mount_angle);
  s.cell.camera.mount.xyz += dt;
  s.cell.camera.mount.rpy += da;
  s.cell.camera.noise_scale *= std::max(0.0, factor(c.noise));
  if (s.object_list.HasDraws()) {
    s.object_list.items.clear();
    for (const ObjectConfig& o : s.objects) s.object_list.items.push_back({o, std::nullopt});
  }
  return s;
}

nlohmann::json PerturbationRecord(const std::vector<std::string>& outcomes) {
  nlohmann::json counts = nlohmann::json::object();
  int ok = 0;
  for (const auto& o : outcomes) {
    counts[o] = counts.value(o, 0) + 1;
    ok += o == "success";
  }
  const int n = static_cast<int>(outcomes.size());
  return {{"draws", n}, {"successes", ok}, {"success_fraction", n ? static_cast<double>(ok) / n : 0.0},
          {"outcomes", counts}};
}

}  // namespace pb
