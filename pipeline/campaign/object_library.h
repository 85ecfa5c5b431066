// Object libraries: a YAML file of objects (shape or mesh, size ranges, mass or density,
// material or friction, colour palette or texture) that scenarios draw from,
//
//   objects: {from: household, count: [6, 10], pick: random}
//
// or, mixed with explicit objects, `objects: [{name: mug, shape: mesh, ...}, {from: ...}]`.
// The draw (which entries, their sizes and colours) is a function of the scene seed alone, on
// its own random stream (RngStream::kObjects), so every planner of a campaign sees the same
// objects and a campaign's scenes vary over the library. scenarios/README.md documents the
// keys; scenarios/libraries/household.yaml is the shipped library.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "pipeline/campaign/scenario.h"

namespace pb {

// A number or a range [lo, hi] of numbers, drawn uniformly.
struct NumberRange {
  double lo = 1, hi = 1;
  static void FromYaml(const ConfigReader& r, const YAML::Node& n, const std::string& key, NumberRange& out);
  nlohmann::json ToJson() const { return lo == hi ? nlohmann::json(lo) : nlohmann::json{lo, hi}; }
  double Draw(std::mt19937_64& rng) const;
};

// One object of a library: every key of a scenario object (its nominal values), plus how its
// draws vary.
struct LibraryEntry {
  ObjectConfig object;
  NumberRange size_scale;       // every length of the object (sizes, radius, height, mesh scale) times U(lo, hi)
  double size_jitter = 0;       // then each axis (box: x, y, z; cylinder: radius, height) times 1 + U(-j, j)
  std::vector<Eigen::Vector3d> colors;  // a palette: one is drawn (default: the object's color)
  double color_jitter = 0;      // each channel + U(-j, j), clamped to [0, 1]
  std::optional<NumberRange> mass_range;  // kg, instead of mass or density
  double weight = 1;            // relative chance to be drawn
  int source_line = 0;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    object.Fields(v);
    v("size_scale", size_scale);
    v("size_jitter", size_jitter, Between(0.0, 0.5));
    v("colors", colors);
    v("color_jitter", color_jitter, Between(0.0, 0.5));
    v("mass_range", mass_range);
    v("weight", weight, AboveUpTo(0.0, 1000.0));
  }
  void Validate(const ConfigCheck& c) const;
  // The largest object this entry can give (every range at its top), for the fit checks.
  ObjectConfig Largest() const;
};

struct ObjectLibrary {
  std::filesystem::path file;
  std::string name;         // default: the file's stem
  std::string description;
  std::vector<LibraryEntry> objects;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("name", name);
    v("description", description);
    v("objects", objects, Count{1});
  }
  const LibraryEntry* Find(const std::string& name) const;
};

// The shipped libraries' folder (scenarios/libraries of this source tree).
std::filesystem::path ShippedLibrariesDir();
// `from` of a draw: a path relative to `relative_to`'s folder, or a shipped library's name
// (scenarios/libraries/NAME.yaml).
std::filesystem::path ResolveLibraryPath(const std::string& from, const std::filesystem::path& relative_to);

// Reads a library strictly (unknown keys, bad values, duplicate names: InputError naming the
// file, line and key). Loaded once per process and path.
std::shared_ptr<const ObjectLibrary> LoadObjectLibrary(const std::filesystem::path& file);

// One draw of an entry: the entry's object with its size, colour and mass drawn from `rng`.
ObjectConfig DrawEntry(const LibraryEntry& entry, std::mt19937_64& rng);

// The scenario's objects for one scene seed: the explicit objects as they are and every draw
// drawn from the seed, in the order of the file's entries. Throws InputError (naming the
// scenario's `objects` key) when two objects get the same name.
std::vector<ObjectConfig> ResolveObjects(const Scenario& scenario, std::uint64_t seed);
// The scenario with `objects` resolved for `seed` (a copy; the same objects when it has no draws).
Scenario ScenarioForSeed(const Scenario& scenario, std::uint64_t seed);

// Every object a scenario can show: its explicit objects and every entry its draws can pick
// (nominal sizes and colours), each once; with the largest sizes when `largest`.
std::vector<ObjectConfig> CandidateObjects(const Scenario& scenario, bool largest = false);
// The same with the library entry of each drawn one (nullptr for an explicit object).
struct CandidateEntry {
  ObjectConfig object;
  const LibraryEntry* entry = nullptr;
};
std::vector<CandidateEntry> CandidateEntries(const Scenario& scenario);

// What a perception model of an object depends on, as compact JSON text: shape, sizes, colour,
// texture and a hash of the mesh and texture files' contents (not mass or friction). A drawn
// object's appearance is its library entry's, ranges included, so that a model trained over
// the draws of an entry serves every draw of it.
std::string ObjectAppearance(const ObjectConfig& object);
std::string EntryAppearance(const LibraryEntry& entry);

}  // namespace pb
