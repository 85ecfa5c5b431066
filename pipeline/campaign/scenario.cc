#include "pipeline/campaign/scenario.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>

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

void ObjectConfig::Validate(const ConfigCheck& c) const {
  c.Require(c.Has("name"), "name", "every object needs a name");
  c.Require(!name.empty(), "name", "must not be empty");
  for (char ch : name)
    c.Require(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-', "name",
              "use letters, digits, '_' and '-' only");
  c.Require(name.size() <= 64, "name", "at most 64 characters");
  c.Require(!(c.Has("material") && c.Has("friction")), "material",
            "give either material or friction, not both (a material sets the friction)");
  c.Require(c.Has("shape"), "shape", "missing (box, cylinder, sphere or mesh)");
  const std::string s = ToString(shape);
  auto forbid = [&](const char* key) { c.Require(!c.Has(key), key, "not used by shape '" + s + "'"); };
  auto require = [&](const char* key) { c.Require(c.Has(key), key, "required for shape '" + s + "'"); };
  switch (shape) {
    case Shape::kBox:
      require("size"), forbid("radius"), forbid("height"), forbid("mesh"), forbid("scale");
      break;
    case Shape::kCylinder:
      require("radius"), require("height"), forbid("size"), forbid("mesh"), forbid("scale");
      break;
    case Shape::kSphere:
      require("radius"), forbid("size"), forbid("height"), forbid("mesh"), forbid("scale");
      break;
    case Shape::kMesh: {
      require("mesh"), forbid("size"), forbid("radius"), forbid("height");
      const std::string problem = InputFileProblem(mesh_file);
      c.Require(problem.empty(), "mesh",
                problem == "no such file" ? "mesh file not found: " + mesh_file.string()
                                          : "mesh file " + mesh_file.string() + ": " + problem);
      std::string lower;
      for (char ch : mesh_file.extension().string())
        lower += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      c.Require(lower == ".obj" || lower == ".stl" || lower == ".ply", "mesh",
                "unsupported mesh format '" + mesh_file.extension().string() + "' (obj, stl, ply)");
      break;
    }
    case Shape::kUnknown:
      c.Fail("shape", "missing (box, cylinder, sphere or mesh)");
  }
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

// Checks across the scenario: unique names, poses where placement needs them, each object fits
// in the bin, the target exists.
void CheckScenario(const Scenario& s, const YAML::Node& root, const ConfigReader& r) {
  const YAML::Node objects = root["objects"];
  if (!objects) r.Fail(root, "objects", "a scenario needs at least one object");
  std::set<std::string> names;
  const RackConfig& rk = s.cell.rack;
  const Eigen::Vector3d interior_half(rk.bin_depth / 2, rk.bin_width / 2, rk.bin_height / 2);
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    const ObjectConfig& o = s.objects[i];
    const std::string p = "objects[" + std::to_string(i) + "]";
    if (!names.insert(o.name).second) r.Fail(objects[i]["name"], p + ".name", "duplicate object name '" + o.name + "'");
    if (s.placement.mode == PlacementMode::kExplicit && !o.pose)
      r.Fail(objects[i], p + ".pose", "required when placement.mode is explicit");
    if (o.shape == Shape::kMesh) continue;
    // Explicit: its posed box must lie inside the interior. Dropped or packed: its bounding
    // sphere must fit between the walls and under the bin above.
    const Eigen::Vector3d h = LocalHalfExtents(o);
    if (o.pose && s.placement.mode == PlacementMode::kExplicit) {
      const Eigen::Vector3d ext = RotationFromRpy(o.pose->rpy).cwiseAbs() * h;
      const Eigen::Vector3d c = o.pose->xyz - Eigen::Vector3d(0, 0, rk.bin_height / 2);
      for (int k = 0; k < 3; ++k)
        if (std::abs(c[k]) + ext[k] > interior_half[k] + 1e-3)
          r.Fail(objects[i]["pose"], p + ".pose",
                 "object '" + o.name + "' does not fit inside the bin at this pose (axis " + "xyz"[k] +
                     " reaches " + Num(std::abs(c[k]) + ext[k]) + " m from the bin centre, interior half size " +
                     Num(interior_half[k]) + " m)");
    } else {
      const double d = 2 * h.norm();
      const double room = std::min({rk.bin_width, rk.bin_depth}) - 2 * s.placement.margin;
      if (d > room || d > rk.bin_height - s.placement.drop_height)
        r.Fail(objects[i], p,
               "object '" + o.name + "' (bounding diameter " + Num(d) +
                   " m) does not fit in the bin to be placed at random (bin " + Num(rk.bin_depth) + " x " +
                   Num(rk.bin_width) + " x " + Num(rk.bin_height) + " m)");
    }
  }
  if (s.target != "random" && !names.count(s.target))
    r.Fail(root["target"], "target", "no object named '" + s.target + "' (or use random)");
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
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    const std::string key = "objects[" + std::to_string(i) + "]";
    s.objects[i].source_line = lines[key];
    s.objects[i].friction_given = lines.count(key + ".friction") > 0;
  }
  for (LightConfig& l : s.lights) l.dir.normalize();
  CheckScenario(s, root, r);
  return s;
}

Scenario LoadScenario(const std::filesystem::path& file, const std::filesystem::path& cell) {
  return ParseScenario(ReadConfigFile(file, "scenario file"), file, cell);
}

}  // namespace pb
