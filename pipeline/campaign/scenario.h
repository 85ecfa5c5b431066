// Scenario files: a cell (models/cells/*.yaml, with any of its keys overridden), the objects,
// how they are placed, the lights, the physics, the target of a pick, how it is scored and how
// a campaign uses it - plain config structs with defaults (units in the comments), each field
// listed once (pipeline/core/config.h).
//
// LoadScenario() reads the cell file the scenario names (`cell:`, default
// models/cells/default.yaml), then the scenario on top of it: its `rack`, `robot`, `camera`,
// `gripper`, `pick` and `safety` sections override the cell's keys one by one. Unknown keys,
// wrong types and values out of range throw pb::InputError "FILE:LINE: KEY: problem".
// scenarios/README.md documents every key; a test keeps the two in step.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/config.h"
#include "pipeline/core/pose.h"
#include "pipeline/core/shape.h"
#include "pipeline/pick/cell_file.h"

namespace pb {

// A spot light (MuJoCo's default 45 deg cut-off) or a directional light.
struct LightConfig {
  Eigen::Vector3d pos{0.1, -0.4, 1.7};     // m, world
  Eigen::Vector3d dir{0.9, 0.4, -0.85};    // direction (normalised on load)
  double diffuse = 0.6;                    // 0-1 intensity of the diffuse term
  double specular = 0.1;                   // 0-1
  bool directional = false;
  bool castshadow = true;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("pos", pos);
    v("dir", dir);
    v("diffuse", diffuse, Between(0.0, 1.0));
    v("specular", specular, Between(0.0, 1.0));
    v("directional", directional);
    v("castshadow", castshadow);
  }
  void Validate(const ConfigCheck& c) const {
    c.Require(dir.norm() > 1e-9, "dir", "must not be zero");
  }
};

// Seeded variation of the lights per render: intensity scaled by 1 + U(-intensity, intensity)
// and position moved by U(-position, position) on each axis.
struct LightVariationConfig {
  double intensity = 0.0;  // fraction
  double position = 0.0;   // m
  double ambient = 0.25;   // 0-1, global ambient light

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("intensity", intensity, Between(0.0, 0.9));
    v("position", position, Between(0.0, 1.0));
    v("ambient", ambient, Between(0.0, 1.0));
  }
};

enum class TextureType { kNone, kChecker, kStripes, kImage };
inline constexpr std::array<std::pair<const char*, TextureType>, 4> ConfigEnumNames(TextureType) {
  return {{{"none", TextureType::kNone}, {"checker", TextureType::kChecker}, {"stripes", TextureType::kStripes},
           {"image", TextureType::kImage}}};
}

struct TextureConfig {
  TextureType type = TextureType::kNone;
  Eigen::Vector3d color2{1.0, 1.0, 1.0};  // RGB 0-1, the texture's second colour
  double scale = 4.0;                     // pattern repeats per object
  // image: a PNG or JPEG file (resolved against the file that names it); on a mesh without a
  // file, the diffuse texture its own material names (OBJ .mtl, glTF, DAE).
  std::filesystem::path file;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("type", type);
    v("color2", color2, Between(0.0, 1.0));
    v("scale", scale, Between(0.5, 64.0));
    v("file", file);
  }
  void Validate(const ConfigCheck& c) const;
};

// How a mesh object collides: MuJoCo 2.2.2 collides with each mesh geom's convex hull, so a
// concave object (a mug, a torus) needs several convex parts.
//   hull:      one part, the convex hull of the whole mesh (a mug then behaves like its hull)
//   submeshes: each sub-mesh of the file is one convex part (how authored models often come)
//   files:     the hull of each file of `files` is one part (same scale, units and up axis)
//   decompose: an approximate convex decomposition computed at load (sim/convex_decomposition.h)
enum class CollisionMode { kHull, kSubmeshes, kFiles, kDecompose };
inline constexpr std::array<std::pair<const char*, CollisionMode>, 4> ConfigEnumNames(CollisionMode) {
  return {{{"hull", CollisionMode::kHull}, {"submeshes", CollisionMode::kSubmeshes},
           {"files", CollisionMode::kFiles}, {"decompose", CollisionMode::kDecompose}}};
}

struct CollisionConfig {
  CollisionMode mode = CollisionMode::kHull;
  std::vector<std::filesystem::path> files;  // files: one convex part each
  int max_parts = 12;                        // decompose: at most this many parts
  int voxels = 40;                           // decompose: voxels along the longest side
  double max_concavity = 0.04;               // decompose: a part is split while 1 - volume / hull volume exceeds this

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("mode", mode);
    v("files", files);
    v("max_parts", max_parts, Between(1, 64));
    v("voxels", voxels, Between(8, 128));
    v("max_concavity", max_concavity, Between(0.001, 0.5));
  }
  void Validate(const ConfigCheck& c) const;
};

// Length unit of a mesh file's coordinates (multiplies `scale`). glTF is metres by its
// specification; assimp already converts a COLLADA file's <unit> to metres (tests/sim/generated_meshes_test.cc).
enum class MeshUnits { kM, kCm, kMm, kInch };
inline constexpr std::array<std::pair<const char*, MeshUnits>, 4> ConfigEnumNames(MeshUnits) {
  return {{{"m", MeshUnits::kM}, {"cm", MeshUnits::kCm}, {"mm", MeshUnits::kMm}, {"inch", MeshUnits::kInch}}};
}
double MetresPer(MeshUnits units);

// Which axis of a mesh file points up (becomes the object's z). auto: y for glTF and COLLADA
// (assimp hands both over y-up), z for OBJ, STL and PLY.
enum class UpAxis { kAuto, kX, kY, kZ, kMinusX, kMinusY, kMinusZ };
inline constexpr std::array<std::pair<const char*, UpAxis>, 7> ConfigEnumNames(UpAxis) {
  return {{{"auto", UpAxis::kAuto}, {"x", UpAxis::kX}, {"y", UpAxis::kY}, {"z", UpAxis::kZ},
           {"-x", UpAxis::kMinusX}, {"-y", UpAxis::kMinusY}, {"-z", UpAxis::kMinusZ}}};
}

// A mesh's scale: one number for all axes, or a list of three.
struct MeshScale {
  Eigen::Vector3d value{1, 1, 1};
  static void FromYaml(const ConfigReader& r, const YAML::Node& n, const std::string& key, MeshScale& out);
  nlohmann::json ToJson() const { return {value.x(), value.y(), value.z()}; }
};

struct ObjectConfig {
  std::string name;
  Shape shape = Shape::kBox;
  Eigen::Vector3d size{0.06, 0.06, 0.10};  // box: full extents x, y, z (m)
  double radius = 0.03;                    // cylinder, sphere (m)
  double height = 0.10;                    // cylinder length along its axis (m)
  std::filesystem::path mesh_file;         // mesh: OBJ, STL, PLY, glTF, DAE, resolved against the file's dir
  MeshScale mesh_scale;                    // mesh: scale per axis
  MeshUnits units = MeshUnits::kM;         // mesh: unit of the file's coordinates
  UpAxis up_axis = UpAxis::kAuto;          // mesh: the file's up axis
  CollisionConfig collision;               // mesh: convex parts
  double mass = 0.2;                       // kg
  std::optional<double> density;           // kg/m^3, instead of mass: mass = density x volume
  double friction = 0.8;                   // sliding friction coefficient
  std::string material;                    // contact material (sim/contact_material.h); "" = friction
  Eigen::Vector3d color{0.8, 0.2, 0.2};    // RGB 0-1
  TextureConfig texture;
  std::optional<PoseConfig> pose;          // bin frame; required for explicit placement
  int source_line = 0;                     // line of the object in the scenario file (errors)
  bool friction_given = false;             // the file set `friction` (not only its default)
  // What a perception model of this object was trained on (shape, sizes, colours, texture,
  // mesh content; for a library draw, the entry and its ranges), as compact JSON text: a
  // model trained on another object of the same name is told apart by it
  // (pipeline/campaign/object_library.h ObjectAppearance).
  std::string appearance;
  double friction_scale = 1.0;             // factor on the friction (perturbed runs), not a file key

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("name", name);
    v("shape", shape);
    v("size", size, Above(0.0));
    v("radius", radius, Above(0.0));
    v("height", height, Above(0.0));
    v("mesh", mesh_file);
    v("scale", mesh_scale);
    v("units", units);
    v("up_axis", up_axis);
    v("collision", collision);
    v("mass", mass, Between(0.001, 10.0));
    v("density", density, Between(1.0, 25000.0));
    v("friction", friction, Between(0.0, 5.0));
    v("material", material);
    v("color", color, Between(0.0, 1.0));
    v("texture", texture);
    v("pose", pose);
  }
  // Each shape takes its own size keys and no others, so a typo never goes unnoticed.
  void Validate(const ConfigCheck& c) const;
};

// A whole number or a range [lo, hi] of them (a library draw's `count`).
struct IntRange {
  int lo = 1, hi = 1;
  static void FromYaml(const ConfigReader& r, const YAML::Node& n, const std::string& key, IntRange& out);
  nlohmann::json ToJson() const { return lo == hi ? nlohmann::json(lo) : nlohmann::json{lo, hi}; }
};

class ObjectLibrary;  // pipeline/campaign/object_library.h

// random: `count` distinct entries drawn by the seed (each with its seeded size and colour);
// all: every entry once, in the library's order (no `count`).
enum class DrawPick { kRandom, kAll };
inline constexpr std::array<std::pair<const char*, DrawPick>, 2> ConfigEnumNames(DrawPick) {
  return {{{"random", DrawPick::kRandom}, {"all", DrawPick::kAll}}};
}

// Objects drawn from an object library: `{from: LIBRARY, count: [6, 10], pick: random}`.
struct ObjectDraw {
  std::string from;                 // a library file (relative to the scenario) or a shipped library's name
  IntRange count;                   // how many objects, drawn by the scene seed in [lo, hi]
  DrawPick pick = DrawPick::kRandom;
  std::vector<std::string> names;   // only these entries of the library (default: all)
  std::shared_ptr<const ObjectLibrary> library;  // loaded with the scenario
  std::filesystem::path library_file;            // where it was read from

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("from", from);
    v("count", count);
    v("pick", pick);
    v("names", names);
  }
  void Validate(const ConfigCheck& c) const;
};

// One entry of a scenario's `objects`: an object, or a draw from a library.
struct ObjectItem {
  std::optional<ObjectConfig> object;
  std::optional<ObjectDraw> draw;
  static void FromYaml(const ConfigReader& r, const YAML::Node& n, const std::string& key, ObjectItem& out);
  nlohmann::json ToJson() const;
};

// A scenario's `objects`: a list of objects and draws, or a single draw (a mapping with `from`).
struct ObjectList {
  std::vector<ObjectItem> items;
  bool HasDraws() const {
    for (const auto& i : items)
      if (i.draw) return true;
    return false;
  }
  static void FromYaml(const ConfigReader& r, const YAML::Node& n, const std::string& key, ObjectList& out);
  nlohmann::json ToJson() const;
};

// explicit: each object at its pose. drop: a pile, dropped one by one at random poses.
// packed: standing upright (object z up) at random positions and headings, as in the
// "packed" scenes of the VGN protocol.
enum class PlacementMode { kExplicit, kDrop, kPacked };
inline constexpr std::array<std::pair<const char*, PlacementMode>, 3> ConfigEnumNames(PlacementMode) {
  return {{{"explicit", PlacementMode::kExplicit}, {"drop", PlacementMode::kDrop}, {"packed", PlacementMode::kPacked}}};
}

struct PlacementConfig {
  PlacementMode mode = PlacementMode::kExplicit;
  double drop_height = 0.05;     // m, clearance of the lowest spawn above the bin floor
  double margin = 0.01;          // m, kept free from the walls when spawning
  double settle_time = 3.0;      // s, longest simulated settle before giving up
  double rest_speed = 0.01;      // m/s, an object is at rest below this speed ...
  // rad/s, ... and this angular speed (or rest_speed over the object's bounding radius, when
  // that is larger: a small object turning slowly moves its surface less) ...
  double rest_angular = 0.1;
  double rest_duration = 0.25;   // s, ... held for this long
  double max_penetration = 0.003;  // m, deepest interpenetration accepted at spawn
  // Sleep, as physics engines put resting bodies to sleep (MuJoCo 2.2.2 has none): from this
  // long after the last object was placed (s), an object slower than sleep_speed (m/s, any
  // point of it) has its velocity damped with time constant sleep_damping (s), so that a
  // mesh or a thin bottle that rocks just above the rest speeds comes to rest where it lies.
  // Only while the scene settles, never during a pick. sleep_after 0: from the start.
  double sleep_after = 1.0;
  double sleep_speed = 0.05;
  double sleep_damping = 0.05;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("mode", mode);
    v("drop_height", drop_height, Between(0.0, 1.0));
    v("margin", margin, Between(0.0, 0.2));
    v("settle_time", settle_time, Between(0.01, 60.0));
    v("rest_speed", rest_speed, Above(0.0));
    v("rest_angular", rest_angular, Above(0.0));
    v("rest_duration", rest_duration, Between(0.0, 10.0));
    v("max_penetration", max_penetration, Between(0.0, 0.05));
    v("sleep_after", sleep_after, Between(0.0, 60.0));
    v("sleep_speed", sleep_speed, Between(0.0, 10.0));
    v("sleep_damping", sleep_damping, Between(0.001, 10.0));
  }
};

struct PhysicsConfig {
  double timestep = 0.002;           // s
  // Euler: MuJoCo integrates joint damping implicitly in Euler, which is all the stiff parts
  // of the arm servo and the fingers need (see models/rg2.xml), at less cost than implicit.
  std::string integrator = "Euler";  // Euler | RK4 | implicit
  std::string cone = "elliptic";     // pyramidal | elliptic
  double impratio = 10.0;            // frictional-to-normal impedance ratio
  int iterations = 50;               // constraint solver iterations

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("timestep", timestep, Between(1e-4, 0.01));
    v("integrator", integrator, OneOf{{"Euler", "RK4", "implicit"}});
    v("cone", cone, OneOf{{"pyramidal", "elliptic"}});
    v("impratio", impratio, Between(1.0, 100.0));
    v("iterations", iterations, Between(1, 1000));
  }
};

// How a campaign (`pickbench run`) uses the scenario.
struct CampaignConfig {
  // Clear the bin, VGN protocol: each trial is a round of picks from the same settled scene
  // (a lifted object is removed) until the bin is clear, no grasp is found or two picks in a
  // row fail. Every pick is one record.
  bool declutter = false;
  int max_picks = 0;  // picks per round at most; 0: 2 x objects + 1 (the protocol's own bound)

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("declutter", declutter);
    v("max_picks", max_picks, Between(0, 1000));
  }
};

// The target of a pick: an object's name, or `random`, drawn by the seed among the objects
// that show at least min_visible of their surface to the wrist camera in the settled scene.
// Written as a plain name (`target: random`) or as a map (`target: {name: random,
// min_visible: 0.5}`).
struct TargetConfig {
  static constexpr const char* kScalarKey = "name";
  std::string name = "random";
  // Fraction of an object's silhouette (its whole projected surface, unoccluded) that the
  // camera must see of it: a random target is drawn among such objects; a named target that
  // shows less is the scenario's error (outcome target_hidden), not the planner's.
  double min_visible = 0.3;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("name", name);
    v("min_visible", min_visible, Between(0.0, 1.0));
  }
  bool random() const { return name == "random"; }
};

// The most objects a scenario may hold. The simulator's constraint buffers grow with the square
// of the object count (MuJoCo 2.2.2 allocates njmax x njmax, see sim/scene.cc): 100 objects
// need about 330 MB of them per worker, on top of the ~200 MB a worker takes anyway, and a
// 0.4 m bin holds no more small objects than that. (About 1000 textured objects would also
// pass MuJoCo's renderer's texture limit.)
inline constexpr std::size_t kMaxObjects = 100;

struct Scenario {
  std::filesystem::path file;  // where it was read from (for errors and mesh paths)
  std::string name;            // default: the file's stem
  std::string description;
  unsigned long long seed = 0;  // scene seed: drop poses, random target, light variation, noise
  // The name campaign seeds derive from (default: `name`), so that a variant of a scenario
  // under another name can keep its scenes, or a copy get new ones.
  std::string seed_name;
  std::filesystem::path cell_file;  // the cell it builds on (resolved path)
  CellConfig cell;                  // that cell with the scenario's overrides
  // Default: a key light over the robot's left shoulder that casts shadows, and a fill.
  std::vector<LightConfig> lights{
      LightConfig{},
      LightConfig{{0.1, 0.5, 1.3}, {0.9, -0.5, -0.45}, 0.3, 0.0, false, false}};
  LightVariationConfig light_variation;
  // The file's `objects` entries, and the objects they give for the scenario's own `seed`
  // (library draws are drawn again for each scene seed: ScenarioForSeed in object_library.h).
  ObjectList object_list;
  std::vector<ObjectConfig> objects;
  PlacementConfig placement;
  PhysicsConfig physics;
  TargetConfig target;
  ScoreConfig scoring;
  CampaignConfig campaign;
  ConfigSources sources;  // where every key was read (the cell file or the scenario)

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("name", name);
    v("description", description);
    v("seed", seed);
    v("seed_name", seed_name);
    v("cell", cell_file);
    v("rack", cell.rack);
    v("robot", cell.robot);
    v("camera", cell.camera);
    v("gripper", cell.gripper);
    v("pick", cell.pick);
    v("safety", cell.safety);
    v("lights", lights, Count{1, 8});
    v("light_variation", light_variation);
    v("objects", object_list);
    v("placement", placement);
    v("physics", physics);
    v("target", target);
    v("scoring", scoring);
    v("campaign", campaign);
  }

  // "FILE:LINE: KEY" for a key path (the nearest enclosing key that has a line), in the file
  // that set it (the scenario, or its cell file).
  std::string Where(const std::string& key) const { return sources.Where(key, file); }
  const std::string& SeedName() const { return seed_name.empty() ? name : seed_name; }
};

// Reads and validates a scenario file. Throws pb::InputError naming file, line and key. With
// `cell`, that cell file is used instead of the scenario's own `cell:` (--cell); the
// scenario's overrides still apply on top of it.
Scenario LoadScenario(const std::filesystem::path& file, const std::filesystem::path& cell = {});
// Same, from text; `file` is used in messages and to resolve relative paths.
Scenario ParseScenario(const std::string& yaml_text, const std::filesystem::path& file,
                       const std::filesystem::path& cell = {});

}  // namespace pb
