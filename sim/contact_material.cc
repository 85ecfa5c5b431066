#include "sim/contact_material.h"

#include <algorithm>

#include "pipeline/core/check.h"
#include "pipeline/robot/rg2_geometry.h"

namespace pb {

namespace {
constexpr double kGravity = 9.81;              // m/s^2, as in the scenes
constexpr double kPadTorsionalLever = 0.0083;  // m, (2/3) of half the 25 mm pad width
constexpr double kPadRolling = 0.0001;         // m
}  // namespace

double Rg2DatasheetFriction() {
  return kRg2RatedFrictionPayload * kGravity / (2.0 * kRg2MaxForce);
}

const std::vector<ContactMaterial>& ContactMaterials() {
  // Typical dry static coefficients from engineering tables (The Engineering ToolBox,
  // "Friction and Friction Coefficients"); a bin's real objects vary by +-30 % around them.
  static const std::vector<ContactMaterial> materials = {
      {"cardboard", 0.5, "corrugated board / paperboard on wood or board, typical 0.3-0.6 (unverified)"},
      {"plastic", 0.35, "hard packaging plastics: polyethylene-steel 0.2, polystyrene-polystyrene 0.5"},
      {"glass", 0.5, "glass-metal 0.5-0.7, low end (glass on glass is higher, 0.9-1.0, when clean)"},
      {"metal", 0.6, "aluminium-mild steel 0.61"},
      {"rubber", 1.16, "rubber-rubber 1.16"},
  };
  return materials;
}

std::string ContactMaterialNames() {
  std::string names;
  for (const ContactMaterial& m : ContactMaterials()) {
    if (!names.empty()) names += ", ";
    names += m.name;
  }
  return names;
}

ObjectFriction ResolveObjectFriction(const std::string& material, double friction,
                                     bool friction_given, const std::string& where) {
  double mu = friction;
  if (!material.empty()) {
    const auto& table = ContactMaterials();
    const auto it = std::find_if(table.begin(), table.end(),
                                 [&](const ContactMaterial& m) { return material == m.name; });
    if (it == table.end())
      throw InputError(where + ": unknown material '" + material + "' (valid: " +
                       ContactMaterialNames() + "; or leave it out and give friction)");
    if (friction_given)
      throw InputError(where + ": give either material or friction, not both (material '" +
                       material + "' has friction " + std::to_string(it->friction) + ")");
    mu = it->friction;
  }
  if (!(mu >= 0.0 && mu <= 5.0))
    throw InputError(where + ": friction " + std::to_string(mu) + " must be in [0, 5]");
  return {mu, std::min(Rg2DatasheetFriction(), mu)};
}

std::array<double, 5> PadPairFriction(double mu) {
  PB_CHECK(mu >= 0.0 && mu <= 5.0, "pad friction " << mu << " must be in [0, 5]");
  return {mu, mu, mu * kPadTorsionalLever, kPadRolling, kPadRolling};
}

}  // namespace pb
