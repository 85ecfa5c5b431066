#include "pipeline/campaign/scenario.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>

#include "pipeline/campaign/object_library.h"
#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"

namespace pb {

void MeshScale::FromYaml(const ConfigReader& r, const YAML::Node& n, const std::string& key, MeshScale& out) {
  if (n.IsScalar()) {
    double k = 0;
    r.ReadValue(n, key, k);
    out.value = Eigen::Vector3d::Constant(k);
  } else if (n.IsSequence()) {
    r.ReadValue(n, key, out.value);
  } else {
    r.Fail(n, key, "expected a number or a list of 3 numbers");
  }
  for (int i = 0; i < 3; ++i)
    if (!(out.value[i] > 0)) r.Fail(n, key, "must be > 0");
}

double MetresPer(MeshUnits units) {
  switch (units) {
    case MeshUnits::kM: return 1.0;
    case MeshUnits::kCm: return 0.01;
    case MeshUnits::kMm: return 0.001;
    case MeshUnits::kInch: return 0.0254;
  }
  return 1.0;
}

namespace {

std::string LowerExtension(const std::filesystem::path& p) {
  std::string lower;
  for (char ch : p.extension().string()) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return lower;
}

bool IsMeshFormat(const std::string& ext) {
  for (const char* e : {".obj", ".stl", ".ply", ".gltf", ".glb", ".dae"})
    if (ext == e) return true;
  return false;
}

void RequireFile(const ConfigCheck& c, const char* key, const std::filesystem::path& file, const char* what) {
  // A regular file (never a FIFO, a device, a folder or a link loop: core/file_io.h).
  const std::string problem = InputFileProblem(file);
  c.Require(problem.empty(), key,
            problem == "no such file"
                ? std::string(what) + " not found: " + file.lexically_normal().string() +
                      (file.is_absolute() ? "" : " (relative to the working directory)")
                : std::string(what) + " " + file.string() + ": " + problem);
}

}  // namespace

void TextureConfig::Validate(const ConfigCheck& c) const {
  if (type != TextureType::kImage) {
    c.Require(!c.Has("file"), "file", "only for type image");
    return;
  }
  if (!c.Has("file")) return;  // a mesh's own texture (checked when the mesh is read)
  RequireFile(c, "file", file, "texture image");
  const std::string ext = LowerExtension(file);
  c.Require(ext == ".png" || ext == ".jpg" || ext == ".jpeg", "file",
            "unsupported image format '" + file.extension().string() + "' (png, jpg)");
}

void CollisionConfig::Validate(const ConfigCheck& c) const {
  if (mode == CollisionMode::kFiles) {
    c.Require(!files.empty(), "files", "mode files needs a list of mesh files, one convex part each");
    for (const auto& f : files) {
      RequireFile(c, "files", f, "collision part");
      c.Require(IsMeshFormat(LowerExtension(f)), "files",
                "unsupported mesh format '" + f.extension().string() + "' (obj, stl, ply, gltf, glb, dae)");
    }
  } else {
    c.Require(!c.Has("files"), "files", "only for mode files");
  }
  if (mode != CollisionMode::kDecompose)
    for (const char* k : {"max_parts", "voxels", "max_concavity"})
      c.Require(!c.Has(k), k, "only for mode decompose");
}

void ObjectConfig::Validate(const ConfigCheck& c) const {
  c.Require(c.Has("name"), "name", "every object needs a name");
  c.Require(!name.empty(), "name", "must not be empty");
  for (char ch : name)
    c.Require(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-', "name",
              "use letters, digits, '_' and '-' only");
  c.Require(name.size() <= 64, "name", "at most 64 characters");
  c.Require(!(c.Has("material") && c.Has("friction")), "material",
            "give either material or friction, not both (a material sets the friction)");
  c.Require(!(c.Has("mass") && c.Has("density")), "density",
            "give either mass or density, not both (a density sets the mass from the volume)");
  c.Require(c.Has("shape"), "shape", "missing (box, cylinder, sphere or mesh)");
  const std::string s = ToString(shape);
  auto forbid = [&](const char* key) { c.Require(!c.Has(key), key, "not used by shape '" + s + "'"); };
  auto require = [&](const char* key) { c.Require(c.Has(key), key, "required for shape '" + s + "'"); };
  if (shape != Shape::kMesh)
    for (const char* k : {"mesh", "scale", "units", "up_axis", "collision"}) forbid(k);
  switch (shape) {
    case Shape::kBox:
      require("size"), forbid("radius"), forbid("height");
      break;
    case Shape::kCylinder:
      require("radius"), require("height"), forbid("size");
      break;
    case Shape::kSphere:
      require("radius"), forbid("size"), forbid("height");
      break;
    case Shape::kMesh: {
      require("mesh"), forbid("size"), forbid("radius"), forbid("height");
      RequireFile(c, "mesh", mesh_file, "mesh file");
      c.Require(IsMeshFormat(LowerExtension(mesh_file)), "mesh",
                "unsupported mesh format '" + mesh_file.extension().string() + "' (obj, stl, ply, gltf, glb, dae)");
      break;
    }
    case Shape::kUnknown:
      c.Fail("shape", "missing (box, cylinder, sphere or mesh)");
  }
  if (texture.type == TextureType::kImage && texture.file.empty())
    c.Require(shape == Shape::kMesh, "texture.file",
              "texture type image needs a file (only a mesh may use its own material's texture)");
}

void IntRange::FromYaml(const ConfigReader& r, const YAML::Node& n, const std::string& key, IntRange& out) {
  if (n.IsSequence()) {
    if (n.size() != 2) r.Fail(n, key, "expected a number or a range [lo, hi]");
    r.ReadValue(n[0], key + "[0]", out.lo);
    r.ReadValue(n[1], key + "[1]", out.hi);
  } else {
    r.ReadValue(n, key, out.lo);
    out.hi = out.lo;
  }
  if (out.lo < 1 || out.hi > 200 || out.lo > out.hi)
    r.Fail(n, key, "must be a count in [1, 200], or a range [lo, hi] with 1 <= lo <= hi <= 200");
}

void ObjectDraw::Validate(const ConfigCheck& c) const {
  c.Require(c.Has("from"), "from", "required: the library file (or a shipped library's name) to draw from");
  c.Require(!(pick == DrawPick::kAll && c.Has("count")), "count", "pick all takes every entry; no count");
}

void ObjectItem::FromYaml(const ConfigReader& r, const YAML::Node& n, const std::string& key, ObjectItem& out) {
  if (!n.IsMap()) r.Fail(n, key, "expected an object (a mapping with name and shape) or a draw ({from: LIBRARY})");
  if (n["from"]) {
    ObjectDraw d;
    r.Read(n, key, d);
    d.library_file = ResolveLibraryPath(d.from, r.file());
    try {
      d.library = LoadObjectLibrary(d.library_file);
    } catch (const InputError& e) {
      r.Fail(n["from"], key + ".from", std::string("cannot use the library: ") + e.what());
    }
    for (const auto& name : d.names)
      if (!d.library->Find(name)) r.Fail(n["names"], key + ".names", "no entry '" + name + "' in " + d.library_file.string());
    const int entries = d.names.empty() ? static_cast<int>(d.library->objects.size()) : static_cast<int>(d.names.size());
    if (d.count.hi > entries)
      r.Fail(n["count"], key + ".count",
             "draws distinct entries, but " + d.library_file.string() + " offers only " + std::to_string(entries));
    if (d.pick == DrawPick::kAll) d.count = {entries, entries};
    out.draw = std::move(d);
  } else {
    ObjectConfig o;
    r.Read(n, key, o);
    o.source_line = n.Mark().line >= 0 ? n.Mark().line + 1 : 0;
    o.friction_given = n["friction"].IsDefined();
    o.appearance = ObjectAppearance(o);
    out.object = std::move(o);
  }
}

nlohmann::json ObjectItem::ToJson() const {
  return object ? ConfigToJson(*object) : draw ? ConfigToJson(*draw) : nlohmann::json(nullptr);
}

void ObjectList::FromYaml(const ConfigReader& r, const YAML::Node& n, const std::string& key, ObjectList& out) {
  out.items.clear();
  if (n.IsMap()) {
    if (!n["from"]) r.Fail(n, key, "expected a list of objects, or a draw from a library ({from: LIBRARY, count: N})");
    ObjectItem item;
    ObjectItem::FromYaml(r, n, key, item);
    out.items.push_back(std::move(item));
  } else if (n.IsSequence()) {
    r.ReadValue(n, key, out.items);
  } else {
    r.Fail(n, key, "expected a list of objects, or a draw from a library ({from: LIBRARY, count: N})");
  }
  if (out.items.empty()) r.Fail(n, key, "a scenario needs at least one object");
}

nlohmann::json ObjectList::ToJson() const {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& i : items) a.push_back(i.ToJson());
  return a;
}

namespace {

// Half extents of the object's axis-aligned box in its own frame (meshes: checked once loaded).
Eigen::Vector3d LocalHalfExtents(const ObjectConfig& o) {
  switch (o.shape) {
    case Shape::kBox: return o.size / 2;
    case Shape::kCylinder: return {o.radius, o.radius, o.height / 2};
    case Shape::kSphere: return Eigen::Vector3d::Constant(o.radius);
    default: return Eigen::Vector3d::Zero();
  }
}

std::string Num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// The bounding sphere of a dropped or packed object must fit between the walls and under the
// bin above; "" when it does, else why not.
std::string RandomPlacementFit(const Scenario& s, const ObjectConfig& o) {
  const RackConfig& rk = s.cell.rack;
  const double d = 2 * LocalHalfExtents(o).norm();
  const double room = std::min({rk.bin_width, rk.bin_depth}) - 2 * s.placement.margin;
  if (d <= room && d <= rk.bin_height - s.placement.drop_height) return "";
  return "object '" + o.name + "' (bounding diameter " + Num(d) +
         " m) does not fit in the bin to be placed at random (bin " + Num(rk.bin_depth) + " x " +
         Num(rk.bin_width) + " x " + Num(rk.bin_height) + " m)";
}

// Checks across the scenario: unique names, poses where placement needs them, each object fits
// in the bin, the target exists.
void CheckScenario(const Scenario& s, const YAML::Node& root, const ConfigReader& r) {
  const YAML::Node objects = root["objects"];
  if (!objects) r.Fail(root, "objects", "a scenario needs at least one object");
  if (objects.IsSequence() && objects.size() > kMaxObjects)
    r.Fail(objects, "objects",
           "expected 1 to " + std::to_string(kMaxObjects) + " entries, got " + std::to_string(objects.size()));
  std::set<std::string> names;
  const RackConfig& rk = s.cell.rack;
  const Eigen::Vector3d interior_half(rk.bin_depth / 2, rk.bin_width / 2, rk.bin_height / 2);
  const bool single_draw = objects.IsMap();
  for (std::size_t i = 0; i < s.object_list.items.size(); ++i) {
    const ObjectItem& item = s.object_list.items[i];
    const YAML::Node node = single_draw ? objects : objects[i];
    const std::string p = single_draw ? "objects" : "objects[" + std::to_string(i) + "]";
    if (item.draw) {
      if (s.placement.mode == PlacementMode::kExplicit)
        r.Fail(node, p, "objects drawn from a library have no pose: use placement.mode drop or packed");
      for (const LibraryEntry& e : item.draw->library->objects) {
        if (!item.draw->names.empty() &&
            std::find(item.draw->names.begin(), item.draw->names.end(), e.object.name) == item.draw->names.end())
          continue;
        if (e.object.shape == Shape::kMesh) continue;  // checked once the mesh is loaded
        if (const std::string why = RandomPlacementFit(s, e.Largest()); !why.empty())
          r.Fail(node, p, why + " (" + item.draw->library_file.string() + ":" + std::to_string(e.source_line) + ")");
      }
      continue;
    }
    const ObjectConfig& o = *item.object;
    if (!names.insert(o.name).second) r.Fail(node["name"], p + ".name", "duplicate object name '" + o.name + "'");
    if (s.placement.mode == PlacementMode::kExplicit && !o.pose)
      r.Fail(node, p + ".pose", "required when placement.mode is explicit");
    if (o.shape == Shape::kMesh) continue;
    // Explicit: its posed box must lie inside the interior. Dropped or packed: its bounding
    // sphere must fit between the walls and under the bin above.
    const Eigen::Vector3d h = LocalHalfExtents(o);
    if (o.pose && s.placement.mode == PlacementMode::kExplicit) {
      const Eigen::Vector3d ext = RotationFromRpy(o.pose->rpy).cwiseAbs() * h;
      const Eigen::Vector3d c = o.pose->xyz - Eigen::Vector3d(0, 0, rk.bin_height / 2);
      for (int k = 0; k < 3; ++k)
        if (std::abs(c[k]) + ext[k] > interior_half[k] + 1e-3)
          r.Fail(node["pose"], p + ".pose",
                 "object '" + o.name + "' does not fit inside the bin at this pose (axis " + "xyz"[k] +
                     " reaches " + Num(std::abs(c[k]) + ext[k]) + " m from the bin centre, interior half size " +
                     Num(interior_half[k]) + " m)");
    } else if (const std::string why = RandomPlacementFit(s, o); !why.empty()) {
      r.Fail(node, p, why);
    }
  }
  if (!s.target.random() && !names.count(s.target.name))
    r.Fail(root["target"], "target",
           "no object named '" + s.target.name + "' (name an object of the scenario's own list, or use random)");
  try {
    (void)ResolveObjects(s, s.seed);
  } catch (const InputError& e) {
    r.Fail(objects, "objects", e.what());
  }
}

}  // namespace

Scenario ParseScenario(const std::string& yaml_text, const std::filesystem::path& file,
                       const std::filesystem::path& cell_override) {
  Scenario s;
  s.file = file;
  s.name = file.stem().string();
  const YAML::Node root = ParseYamlText(yaml_text, file);
  std::map<std::string, int> lines;
  ConfigReader r(file, &lines);
  if (!root.IsDefined() || root.IsNull()) r.Fail(root, "(top level)", "the file is empty");
  if (!root.IsMap()) r.Fail(root, "(top level)", "expected a mapping of scenario keys");
  // The cell first: the scenario's own sections then override its keys.
  s.cell_file = DefaultCellPath();
  if (!cell_override.empty()) {
    s.cell_file = cell_override;
    s.cell = LoadCell(s.cell_file, &s.sources);
  } else if (const YAML::Node c = root["cell"]) {
    std::string name;
    r.ReadValue(c, "cell", name);
    // A bare name is a shipped cell (models/cells/NAME.yaml); a path is relative to the scenario.
    s.cell_file = ResolveCellPath(name);
    if (s.cell_file == std::filesystem::path(name) && s.cell_file.is_relative())
      s.cell_file = file.parent_path() / name;
    try {
      s.cell = LoadCell(s.cell_file, &s.sources);
    } catch (const InputError& e) {
      r.Fail(c, "cell", std::string("cannot use the cell file: ") + e.what());
    }
  } else {
    s.cell = LoadCell(s.cell_file, &s.sources);
  }
  const std::filesystem::path resolved_cell = s.cell_file;
  r.Read(root, "", s);
  s.cell_file = resolved_cell;  // Read() resolved it again against the scenario's folder
  s.sources.Add(file, lines);
  for (LightConfig& l : s.lights) l.dir.normalize();
  CheckScenario(s, root, r);
  s.objects = ResolveObjects(s, s.seed);
  return s;
}

Scenario LoadScenario(const std::filesystem::path& file, const std::filesystem::path& cell) {
  return ParseScenario(ReadConfigFile(file, "scenario file"), file, cell);
}

}  // namespace pb
