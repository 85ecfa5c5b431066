// Contact materials: the friction an object's geom gets, and the friction of its contacts with
// the RG2's pads, so that the friction a scenario gives an object is the friction the grasp
// sees (MuJoCo's own rule, the larger coefficient of the two geoms, would let the pads' value
// win over every object's).
//
// What MuJoCo 2.2.2 offers (checked against libmujoco 2.2.2, see models/README.md): geoms of
// equal priority combine friction by the element-wise maximum; solmix mixes only solref and
// solimp, not friction; a geom of higher priority imposes all its own parameters; an explicit
// <contact><pair> carries its own friction, condim, solref and solimp and replaces the dynamic
// contact of the same two geoms (no duplicate contacts). So the scene builder adds one explicit
// pair per pad and object with the coefficient below, and every other contact of the object
// (shelves, other objects) keeps MuJoCo's maximum rule with the object's geom friction.
//
// The rule for a pad and an object: mu = min(mu_RG2, mu_object), where
//   mu_RG2 = m_rated g / (2 F_max) = 2 kg * 9.81 m/s^2 / (2 * 40 N) = 0.245
// is the coefficient the OnRobot RG2 datasheet implies (rated friction-grip payload 2 kg at the
// 40 N maximum grip force; two pads), and mu_object is the object's coefficient: its material's
// (table below) or its `friction` value. The datasheet figure is what OnRobot promises on its
// reference workpiece, safety margin included; a real pad on a grippy object may do better, so
// taking the lower value errs towards the real cell failing, never towards a simulated success
// the real cell would not repeat: a simulated grasp holds no more than the datasheet promises,
// and a slippery object (coefficient below 0.245) holds only what its own coefficient gives.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace pb {

// OnRobot RG2 datasheet: rated payload with a friction grip (kg) at the maximum grip force.
inline constexpr double kRg2RatedFrictionPayload = 2.0;  // kg
// The sliding coefficient the rated payload implies at the maximum force (0.245).
double Rg2DatasheetFriction();

// A material class: its sliding coefficient against the usual counterparts in a bin (wooden
// shelves, other packaging), used as the geom friction and, capped by mu_RG2, at the pads.
struct ContactMaterial {
  const char* name;
  double friction;     // 1, static sliding coefficient
  const char* source;  // where the figure comes from
};

// The built-in materials: cardboard, plastic, glass, metal, rubber.
const std::vector<ContactMaterial>& ContactMaterials();
// "cardboard, plastic, glass, metal, rubber", for error messages and the docs.
std::string ContactMaterialNames();

// The coefficients of one object's contacts.
struct ObjectFriction {
  double geom = 0;  // the object's geom friction (contacts other than the pads)
  double pad = 0;   // its contacts with each RG2 pad (explicit pairs)
};

// material: a name of ContactMaterials(), or "" to use `friction` (the scenario's value);
// friction_given: the scenario set `friction`. A material and a friction value together, or an
// unknown material, is bad input: pb::InputError starting with `where` (file:line: key).
ObjectFriction ResolveObjectFriction(const std::string& material, double friction,
                                     bool friction_given, const std::string& where);

// Friction of a pad pair as MuJoCo's 5 numbers: sliding (2), torsional, rolling (2). The
// torsional coefficient (m) is mu times the lever of a uniform pressure over the disc inscribed
// in the 25 mm wide pad, (2/3) 12.5 mm; rolling 0.1 mm as on the pads' own geoms.
std::array<double, 5> PadPairFriction(double mu);

// Contact parameters of the pad pairs, the pads' own (models/rg2.xml, class rg2_pad).
inline constexpr int kPadPairCondim = 4;
inline constexpr const char* kPadPairSolref = "0.004 1";
inline constexpr const char* kPadPairSolimp = "0.99 0.999 0.001";
// The collision geoms of the two pads in models/rg2.xml.
inline constexpr const char* kRg2PadGeoms[2] = {"rg2_left_pad_col", "rg2_right_pad_col"};

}  // namespace pb
