#include "pipeline/campaign/object_library.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <mutex>
#include <numeric>
#include <set>

#include "pipeline/campaign/suite.h"
#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/random.h"

namespace pb {

void NumberRange::FromYaml(const ConfigReader& r, const YAML::Node& n, const std::string& key, NumberRange& out) {
  if (n.IsSequence()) {
    if (n.size() != 2) r.Fail(n, key, "expected a number or a range [lo, hi]");
    r.ReadValue(n[0], key + "[0]", out.lo);
    r.ReadValue(n[1], key + "[1]", out.hi);
  } else {
    r.ReadValue(n, key, out.lo);
    out.hi = out.lo;
  }
  if (!(out.lo > 0) || out.lo > out.hi) r.Fail(n, key, "expected 0 < lo <= hi");
}

double NumberRange::Draw(std::mt19937_64& rng) const {
  // One draw whatever the range, so that the streams stay aligned when a range collapses.
  const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
  return lo + (hi - lo) * u;
}

void LibraryEntry::Validate(const ConfigCheck& c) const {
  object.Validate(c);
  c.Require(!c.Has("pose"), "pose", "a library object has no pose (scenarios drop or pack what they draw)");
  c.Require(!(mass_range && (c.Has("mass") || c.Has("density"))), "mass_range",
            "give one of mass, density and mass_range");
  if (mass_range)
    c.Require(mass_range->lo >= 0.001 && mass_range->hi <= 10.0, "mass_range", "must lie in [0.001, 10] kg");
  c.Require(size_scale.lo >= 0.2 && size_scale.hi <= 5.0, "size_scale", "must lie in [0.2, 5]");
  c.Require(!(c.Has("colors") && c.Has("color")), "colors", "give either color or a palette of colors");
  for (const auto& col : colors)
    c.Require(col.minCoeff() >= 0 && col.maxCoeff() <= 1, "colors", "every component must be in [0, 1]");
}

namespace {

ObjectConfig Scaled(const ObjectConfig& o, double k, const Eigen::Vector3d& axis) {
  ObjectConfig out = o;
  switch (o.shape) {
    case Shape::kBox: out.size = (o.size * k).cwiseProduct(axis); break;
    case Shape::kCylinder: out.radius = o.radius * k * axis.x(), out.height = o.height * k * axis.z(); break;
    case Shape::kSphere: out.radius = o.radius * k * axis.x(); break;
    case Shape::kMesh: out.mesh_scale.value = (o.mesh_scale.value * k).cwiseProduct(axis); break;
    case Shape::kUnknown: break;
  }
  return out;
}

}  // namespace

ObjectConfig LibraryEntry::Largest() const {
  ObjectConfig o = Scaled(object, size_scale.hi, Eigen::Vector3d::Constant(1 + size_jitter));
  if (mass_range) o.mass = mass_range->hi;
  return o;
}

const LibraryEntry* ObjectLibrary::Find(const std::string& n) const {
  for (const auto& e : objects)
    if (e.object.name == n) return &e;
  return nullptr;
}

std::filesystem::path ShippedLibrariesDir() {
  return std::filesystem::path(PICKBENCH_MODELS_DIR).parent_path() / "scenarios" / "libraries";
}

std::filesystem::path ResolveLibraryPath(const std::string& from, const std::filesystem::path& relative_to) {
  const std::filesystem::path p(from);
  const bool bare = p.extension().empty() && !p.has_parent_path();
  if (bare) return ShippedLibrariesDir() / (from + ".yaml");
  return (p.is_relative() ? relative_to.parent_path() / p : p).lexically_normal();
}

std::shared_ptr<const ObjectLibrary> LoadObjectLibrary(const std::filesystem::path& file) {
  static std::mutex mutex;
  static std::map<std::string, std::shared_ptr<const ObjectLibrary>> cache;
  const std::string key = file.lexically_normal().string();
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (auto it = cache.find(key); it != cache.end()) return it->second;
  }
  auto lib = std::make_shared<ObjectLibrary>();
  lib->file = file;
  lib->name = file.stem().string();
  const YAML::Node root = ParseYamlText(ReadConfigFile(file, "object library"), file);
  std::map<std::string, int> lines;
  ConfigReader r(file, &lines);
  if (!root.IsDefined() || root.IsNull()) r.Fail(root, "(top level)", "the file is empty");
  r.Read(root, "", *lib);
  std::set<std::string> names;
  for (std::size_t i = 0; i < lib->objects.size(); ++i) {
    const std::string k = "objects[" + std::to_string(i) + "]";
    LibraryEntry& e = lib->objects[i];
    e.source_line = lines[k];
    e.object.source_line = lines[k];
    e.object.friction_given = lines.count(k + ".friction") > 0;
    if (!names.insert(e.object.name).second)
      r.Fail(root["objects"][i]["name"], k + ".name", "duplicate object name '" + e.object.name + "'");
    e.object.appearance = EntryAppearance(e);
  }
  std::lock_guard<std::mutex> lock(mutex);
  return cache[key] = lib;
}

ObjectConfig DrawEntry(const LibraryEntry& e, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  // A fixed number of draws per entry whatever its ranges, so that one entry's keys never shift
  // the next entry's values.
  const double k = e.size_scale.Draw(rng);
  const double jx = u(rng), jy = u(rng), jz = u(rng);
  const double pick = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
  const double cr = u(rng), cg = u(rng), cb = u(rng);
  const double m = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
  Eigen::Vector3d axis(1 + e.size_jitter * jx, 1 + e.size_jitter * jy, 1 + e.size_jitter * jz);
  if (e.object.shape == Shape::kSphere) axis.setConstant(axis.x());
  if (e.object.shape == Shape::kMesh) axis.setConstant(axis.x());  // a mesh keeps its proportions
  ObjectConfig o = Scaled(e.object, k, axis);
  if (!e.colors.empty()) {
    const std::size_t i = std::min(e.colors.size() - 1, static_cast<std::size_t>(pick * e.colors.size()));
    o.color = e.colors[i];
  }
  o.color = (o.color + e.color_jitter * Eigen::Vector3d(cr, cg, cb)).cwiseMax(0.0).cwiseMin(1.0);
  if (e.mass_range) o.mass = e.mass_range->lo + (e.mass_range->hi - e.mass_range->lo) * m;
  o.appearance = e.object.appearance;
  return o;
}

std::vector<ObjectConfig> ResolveObjects(const Scenario& s, std::uint64_t seed) {
  std::vector<ObjectConfig> out;
  std::set<std::string> names;
  for (const ObjectItem& item : s.object_list.items)
    if (item.object) names.insert(item.object->name);
  std::mt19937_64 rng = DeriveRng(seed, RngStream::kObjects);
  for (std::size_t d = 0; d < s.object_list.items.size(); ++d) {
    const ObjectItem& item = s.object_list.items[d];
    if (item.object) {
      out.push_back(*item.object);
      continue;
    }
    const ObjectDraw& draw = *item.draw;
    // The candidates: the draw's entries not already in the scene (an explicit object or an
    // earlier draw of the same name).
    std::vector<const LibraryEntry*> pool;
    for (const LibraryEntry& e : draw.library->objects) {
      if (!draw.names.empty() && std::find(draw.names.begin(), draw.names.end(), e.object.name) == draw.names.end())
        continue;
      pool.push_back(&e);
    }
    std::vector<const LibraryEntry*> chosen;
    if (draw.pick == DrawPick::kAll) {
      chosen = pool;
    } else {
      const int count = std::uniform_int_distribution<int>(draw.count.lo, draw.count.hi)(rng);
      std::vector<const LibraryEntry*> left;
      for (const LibraryEntry* e : pool)
        if (!names.count(e->object.name)) left.push_back(e);
      if (static_cast<int>(left.size()) < count)
        throw InputError("draw " + std::to_string(d) + " from " + draw.library_file.string() + " wants " +
                         std::to_string(count) + " distinct objects but only " + std::to_string(left.size()) +
                         " of its entries are not already in the scenario");
      // Weighted draws without replacement, in the library's order afterwards (stable names).
      for (int k = 0; k < count; ++k) {
        double total = 0;
        for (const LibraryEntry* e : left) total += e->weight;
        double x = std::uniform_real_distribution<double>(0.0, total)(rng);
        std::size_t pick = 0;
        for (; pick + 1 < left.size(); ++pick) {
          if (x < left[pick]->weight) break;
          x -= left[pick]->weight;
        }
        chosen.push_back(left[pick]);
        left.erase(left.begin() + static_cast<std::ptrdiff_t>(pick));
      }
      std::sort(chosen.begin(), chosen.end());  // entries live in one vector: address order = file order
    }
    for (const LibraryEntry* e : chosen) {
      if (!names.insert(e->object.name).second && draw.pick == DrawPick::kAll)
        throw InputError("draw " + std::to_string(d) + " from " + draw.library_file.string() + " gives '" +
                         e->object.name + "', which is already an object of the scenario");
      std::mt19937_64 erng = DeriveRng(seed, RngStream::kObjects, StableHash(e->object.name) ^ (d + 1));
      out.push_back(DrawEntry(*e, erng));
    }
  }
  return out;
}

Scenario ScenarioForSeed(const Scenario& s, std::uint64_t seed) {
  Scenario out = s;
  if (s.object_list.HasDraws()) out.objects = ResolveObjects(s, seed);
  return out;
}

std::vector<CandidateEntry> CandidateEntries(const Scenario& s) {
  std::vector<CandidateEntry> out;
  std::set<std::string> names;
  for (const ObjectItem& item : s.object_list.items) {
    if (item.object) {
      if (names.insert(item.object->name).second) out.push_back({*item.object, nullptr});
      continue;
    }
    for (const LibraryEntry& e : item.draw->library->objects) {
      if (!item.draw->names.empty() &&
          std::find(item.draw->names.begin(), item.draw->names.end(), e.object.name) == item.draw->names.end())
        continue;
      if (names.insert(e.object.name).second) out.push_back({e.object, &e});
    }
  }
  return out;
}

std::vector<ObjectConfig> CandidateObjects(const Scenario& s, bool largest) {
  std::vector<ObjectConfig> out;
  for (const CandidateEntry& c : CandidateEntries(s)) out.push_back(largest && c.entry ? c.entry->Largest() : c.object);
  return out;
}

namespace {

std::string FileDigest(const std::filesystem::path& file) {
  std::error_code ec;
  if (file.empty() || !std::filesystem::is_regular_file(file, ec)) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%016llx",
                static_cast<unsigned long long>(StableHash(ReadInputFile(file, "appearance digest"))));
  return buf;
}

double Round(double v) { return std::round(v * 1e6) / 1e6; }
nlohmann::json Vec(const Eigen::Vector3d& v) { return {Round(v.x()), Round(v.y()), Round(v.z())}; }

nlohmann::json AppearanceJson(const ObjectConfig& o) {
  nlohmann::json j = {{"shape", ToString(o.shape)}, {"color", Vec(o.color)}};
  switch (o.shape) {
    case Shape::kBox: j["size"] = Vec(o.size); break;
    case Shape::kCylinder: j["radius"] = Round(o.radius), j["height"] = Round(o.height); break;
    case Shape::kSphere: j["radius"] = Round(o.radius); break;
    case Shape::kMesh:
      j["mesh"] = o.mesh_file.filename().string();
      j["mesh_digest"] = FileDigest(o.mesh_file);
      j["scale"] = Vec(o.mesh_scale.value * MetresPer(o.units));
      j["up_axis"] = JsonFieldWriter::ValueToJson(o.up_axis);
      break;
    case Shape::kUnknown: break;
  }
  if (o.texture.type != TextureType::kNone) {
    j["texture"] = {{"type", JsonFieldWriter::ValueToJson(o.texture.type)},
                    {"color2", Vec(o.texture.color2)},
                    {"scale", Round(o.texture.scale)}};
    if (!o.texture.file.empty()) j["texture"]["file_digest"] = FileDigest(o.texture.file);
  }
  return j;
}

}  // namespace

std::string ObjectAppearance(const ObjectConfig& o) { return AppearanceJson(o).dump(); }

std::string EntryAppearance(const LibraryEntry& e) {
  nlohmann::json j = AppearanceJson(e.object);
  if (e.size_scale.lo != 1 || e.size_scale.hi != 1) j["size_scale"] = e.size_scale.ToJson();
  if (e.size_jitter > 0) j["size_jitter"] = Round(e.size_jitter);
  if (!e.colors.empty()) {
    nlohmann::json c = nlohmann::json::array();
    for (const auto& col : e.colors) c.push_back(Vec(col));
    j["colors"] = c;
    j.erase("color");
  }
  if (e.color_jitter > 0) j["color_jitter"] = Round(e.color_jitter);
  return j.dump();
}

}  // namespace pb
