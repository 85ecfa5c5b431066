// Mesh objects as users have them, on Debian's assimp-testmodels: OBJ, STL, PLY, glTF and COLLADA
// files load in their units and up axis, a textured glTF and the COLLADA duck carry their own
// texture image, a concave mesh gets several convex collision parts (a roll of tape keeps its hole,
// where its single hull would fill it), and a mug of convex pieces settles in the bin and is seen
// by the wrist camera. Skipped without assimp-testmodels (tools/setup installs it).
#include <gtest/gtest.h>

#include <fstream>

#include "pipeline/campaign/object_library.h"
#include "pipeline/core/check.h"
#include "sim/convex_decomposition.h"
#include "sim/object_mesh.h"
#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "sim/truth.h"
#include "tests/test_data.h"

namespace pb {
namespace {

const std::filesystem::path kModels = "/usr/share/assimp/models";

ObjectConfig MeshObject(const std::filesystem::path& file) {
  ObjectConfig o;
  o.name = file.stem().string();  // (a literal trips GCC 12 -Wrestrict, a false positive)
  o.shape = Shape::kMesh;
  o.mesh_file = file;
  return o;
}

// Whether p lies inside the convex hull (every face's outward normal sees it behind).
bool InsideHull(const ConvexHull& h, const Eigen::Vector3d& p) {
  for (const auto& t : h.triangles) {
    const Eigen::Vector3d a = h.vertices[t[0]], n = (h.vertices[t[1]] - a).cross(h.vertices[t[2]] - a);
    if (n.dot(p - a) > 1e-9) return false;
  }
  return true;
}

TEST(MeshObjects, EveryFormatLoadsInItsUnitsAndUpAxis) {
  if (!std::filesystem::exists(kModels)) GTEST_SKIP() << "assimp-testmodels is not installed";
  for (const char* f : {"OBJ/box.obj", "STL/sphereWithHole.stl", "PLY/cube.ply", "glTF2/BoxTextured-glTF/BoxTextured.gltf",
                        "Collada/duck.dae"}) {
    ObjectConfig o = MeshObject(kModels / f);
    const ObjectMesh m = ImportObjectMesh(o, f);
    EXPECT_GT(m.triangles, 4) << f;
    EXPECT_GT(m.extent.minCoeff(), 0.0) << f;
    EXPECT_FALSE(m.parts.empty()) << f;
    EXPECT_GT(m.volume, 0.0) << f;
    // Units scale every length.
    o.units = MeshUnits::kMm;
    const ObjectMesh mm = ImportObjectMesh(o, f);
    EXPECT_NEAR(mm.extent.x(), m.extent.x() * 0.001, 1e-9 + 1e-6 * m.extent.x()) << f;
  }
  // The duck (COLLADA, y up in assimp's hands): auto puts its height on z; forcing z leaves it on y.
  ObjectConfig duck = MeshObject(kModels / "Collada/duck.dae");
  const ObjectMesh upright = ImportObjectMesh(duck, "duck");
  duck.up_axis = UpAxis::kZ;
  const ObjectMesh lying = ImportObjectMesh(duck, "duck");
  EXPECT_NEAR(upright.extent.z(), lying.extent.y(), 1e-6 * upright.extent.maxCoeff());
  EXPECT_NEAR(upright.extent.y(), lying.extent.z(), 1e-6 * upright.extent.maxCoeff());
}

TEST(MeshObjects, TexturesComeFromTheObjectOrTheMeshsOwnMaterial) {
  if (!std::filesystem::exists(kModels)) GTEST_SKIP() << "assimp-testmodels is not installed";
  for (const char* f : {"glTF2/BoxTextured-glTF/BoxTextured.gltf", "Collada/duck.dae"}) {
    ObjectConfig o = MeshObject(kModels / f);
    o.texture.type = TextureType::kImage;
    const ObjectMesh m = ImportObjectMesh(o, f);
    EXPECT_EQ(m.visual_ext, "obj") << f;  // with texture coordinates
    EXPECT_GT(m.texture_png.size(), 1000u) << f;
  }
  ObjectConfig plain = MeshObject(kModels / "STL/sphereWithHole.stl");
  plain.texture.type = TextureType::kImage;
  EXPECT_THROW(ImportObjectMesh(plain, "stl"), InputError);  // an STL has no texture coordinates
}

TEST(MeshObjects, AConcaveMeshGetsConvexPartsThatKeepItsHole) {
  ObjectConfig tape = MeshObject(testing::RepoPath("models/objects/tape_roll.obj"));
  const ObjectMesh hull = ImportObjectMesh(tape, "tape");
  ASSERT_EQ(hull.parts.size(), 1u);
  EXPECT_TRUE(InsideHull(hull.parts[0], Eigen::Vector3d::Zero()));  // its hull fills the hole
  tape.collision.mode = CollisionMode::kSubmeshes;
  const ObjectMesh pieces = ImportObjectMesh(tape, "tape");
  EXPECT_EQ(pieces.parts.size(), 12u);
  tape.collision.mode = CollisionMode::kDecompose;
  const ObjectMesh decomposed = ImportObjectMesh(tape, "tape");
  EXPECT_GE(decomposed.parts.size(), 4u);
  EXPECT_LE(decomposed.parts.size(), 12u);
  for (const ObjectMesh* m : {&pieces, &decomposed})
    for (const auto& p : m->parts) EXPECT_FALSE(InsideHull(p, Eigen::Vector3d::Zero())) << "a part fills the hole";
  // The parts' volume is near the ring's (pi (R^2 - r^2) h), far below its hull's.
  const double ring = M_PI * (0.05 * 0.05 - 0.038 * 0.038) * 0.048;
  double parts = 0;
  for (const auto& p : decomposed.parts) parts += p.volume;
  EXPECT_LT(parts, 1.6 * ring);
  EXPECT_GT(hull.parts[0].volume, 2.0 * ring);
}

TEST(MeshObjects, MeshesOfConvexPiecesSettleInTheBinAndAreSeen) {
  const auto dir = testing::ScratchDir("mesh_objects_settle");
  const Scenario sc = ParseScenario(R"(placement: {mode: drop, rest_angular: 0.2, settle_time: 4}
objects: {from: household, names: [mug, tape_roll, bracket], pick: all}
)", dir / "meshes.yaml");
  ASSERT_EQ(sc.objects.size(), 3u);
  auto scene = SimScene::Build(sc);
  // One visual geom and one colliding geom per piece, every one of them the object's instance;
  // the physics model has the colliding ones only.
  const mjModel* vm = scene->visual_model();
  int mug_geoms = 0;
  for (int g = 0; g < vm->ngeom; ++g) mug_geoms += scene->visual_geom_instance()[g] == 1;
  EXPECT_EQ(mug_geoms, 1 + 12 + 1 + 4);  // visual, wall sectors, bottom, handle sectors
  const mjModel* m = scene->model();
  int mug_colliders = 0;
  for (int g = 0; g < m->ngeom; ++g) mug_colliders += scene->geom_instance()[g] == 1;
  EXPECT_EQ(mug_colliders, 12 + 1 + 4);
  SimState state(scene);
  PlaceAndSettle(state, 3);
  Renderer renderer(*scene);
  const RgbdFrame frame = renderer.Render(state, scene->wrist_camera_id(), VaryLights(sc, *std::make_unique<std::mt19937_64>(1)));
  const auto truth = ComputeTruth(state, frame);
  int seen = 0;
  for (const auto& t : truth) seen += t.visible_pixels > 300;
  EXPECT_GE(seen, 2);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(scene->bin().Contains(state.ObjectPose(i).translation(), 0.01));
}

}  // namespace
}  // namespace pb
