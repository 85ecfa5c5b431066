// Mesh files written by the test itself (no downloaded models): one box of known size
// 120 x 60 x 30 mm written as OBJ in millimetres, binary STL in inches, ASCII PLY with x up,
// glTF 2.0 (y up, metres, a .bin buffer) and COLLADA (centimetres declared in <unit>, both
// Y_UP and Z_UP), each read back into the object frame (z up, metres) with its sizes on the
// right axes; and an L of two boxes whose convex parts (per sub-mesh, per file, decomposed)
// leave its inner corner empty where the single hull fills it.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "pipeline/core/check.h"
#include "sim/object_mesh.h"
#include "tests/test_data.h"

namespace pb {
namespace {

using V = Eigen::Vector3d;
const V kSize(0.12, 0.06, 0.03);  // m, object frame: x long, y wide, z up

struct Tris {
  std::vector<V> v;
  std::vector<std::array<int, 3>> f;  // counter-clockwise seen from outside
};

// A box from lo to hi (12 triangles, outward).
Tris Box(const V& lo, const V& hi) {
  Tris t;
  for (int i = 0; i < 8; ++i) t.v.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  const int q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : q) t.f.push_back({f[0], f[1], f[2]}), t.f.push_back({f[0], f[2], f[3]});
  return t;
}

// The points of t in a file's axes: object (X, Y, Z) with the up axis `up` of the file.
Tris InFileAxes(Tris t, char up, double per_metre) {
  for (auto& p : t.v) {
    const V o = p * per_metre;
    if (up == 'y') p = V(o.x(), o.z(), -o.y());  // the file's y is up; its z points to -Y
    else if (up == 'x') p = V(o.z(), o.x(), o.y());
    else p = o;
  }
  return t;
}

void WriteObj(const std::filesystem::path& f, const std::vector<Tris>& parts) {
  std::ofstream o(f);
  int base = 1;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    o << "o part" << k << "\n";
    for (const auto& p : parts[k].v) o << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
    for (const auto& t : parts[k].f) o << "f " << t[0] + base << " " << t[1] + base << " " << t[2] + base << "\n";
    base += static_cast<int>(parts[k].v.size());
  }
}

void WriteBinaryStl(const std::filesystem::path& f, const Tris& t) {
  std::ofstream o(f, std::ios::binary);
  char header[80] = "pickbench test box";
  o.write(header, 80);
  const std::uint32_t n = static_cast<std::uint32_t>(t.f.size());
  o.write(reinterpret_cast<const char*>(&n), 4);
  for (const auto& tri : t.f) {
    const V nrm = (t.v[tri[1]] - t.v[tri[0]]).cross(t.v[tri[2]] - t.v[tri[0]]).normalized();
    float w[12] = {float(nrm.x()), float(nrm.y()), float(nrm.z())};
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) w[3 + 3 * k + a] = static_cast<float>(t.v[tri[k]][a]);
    o.write(reinterpret_cast<const char*>(w), sizeof w);
    const std::uint16_t attr = 0;
    o.write(reinterpret_cast<const char*>(&attr), 2);
  }
}

void WritePly(const std::filesystem::path& f, const Tris& t) {
  std::ofstream o(f);
  o << "ply\nformat ascii 1.0\nelement vertex " << t.v.size() << "\nproperty float x\nproperty float y\n"
    << "property float z\nelement face " << t.f.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& p : t.v) o << p.x() << " " << p.y() << " " << p.z() << "\n";
  for (const auto& tri : t.f) o << "3 " << tri[0] << " " << tri[1] << " " << tri[2] << "\n";
}

// glTF 2.0: one mesh per part, float positions and uint16 indices in one .bin buffer.
void WriteGltf(const std::filesystem::path& f, const std::vector<Tris>& parts) {
  std::string bin;
  std::string meshes, accessors, views, nodes;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const Tris& t = parts[k];
    V lo = t.v[0], hi = t.v[0];
    for (const auto& p : t.v) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    const std::size_t pos_at = bin.size();
    for (const auto& p : t.v)
      for (int a = 0; a < 3; ++a) {
        const float x = static_cast<float>(p[a]);
        bin.append(reinterpret_cast<const char*>(&x), 4);
      }
    const std::size_t idx_at = bin.size();
    for (const auto& tri : t.f)
      for (int i : tri) {
        const std::uint16_t x = static_cast<std::uint16_t>(i);
        bin.append(reinterpret_cast<const char*>(&x), 2);
      }
    while (bin.size() % 4) bin += '\0';
    const std::string s = std::to_string(k);
    auto c = [](const V& x) {
      return "[" + std::to_string(static_cast<float>(x.x())) + "," + std::to_string(static_cast<float>(x.y())) + "," +
             std::to_string(static_cast<float>(x.z())) + "]";
    };
    if (k) meshes += ",", accessors += ",", views += ",", nodes += ",";
    views += "{\"buffer\":0,\"byteOffset\":" + std::to_string(pos_at) + ",\"byteLength\":" +
             std::to_string(12 * t.v.size()) + "},{\"buffer\":0,\"byteOffset\":" + std::to_string(idx_at) +
             ",\"byteLength\":" + std::to_string(6 * t.f.size()) + "}";
    accessors += "{\"bufferView\":" + std::to_string(2 * k) + ",\"componentType\":5126,\"count\":" +
                 std::to_string(t.v.size()) + ",\"type\":\"VEC3\",\"min\":" + c(lo) + ",\"max\":" + c(hi) +
                 "},{\"bufferView\":" + std::to_string(2 * k + 1) + ",\"componentType\":5123,\"count\":" +
                 std::to_string(3 * t.f.size()) + ",\"type\":\"SCALAR\"}";
    meshes += "{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(2 * k) +
              "},\"indices\":" + std::to_string(2 * k + 1) + "}]}";
    nodes += "{\"mesh\":" + s + "}";
  }
  std::string node_list;
  for (std::size_t k = 0; k < parts.size(); ++k) node_list += (k ? "," : "") + std::to_string(k);
  const std::filesystem::path bin_file = f.parent_path() / (f.stem().string() + ".bin");
  std::ofstream(bin_file, std::ios::binary) << bin;
  std::ofstream(f) << "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[" << node_list
                   << "]}],\"nodes\":[" << nodes << "],\"meshes\":[" << meshes << "],\"accessors\":[" << accessors
                   << "],\"bufferViews\":[" << views << "],\"buffers\":[{\"uri\":\"" << bin_file.filename().string()
                   << "\",\"byteLength\":" << bin.size() << "}]}";
}

// COLLADA 1.4 with the file's <unit> and <up_axis>.
void WriteDae(const std::filesystem::path& f, const Tris& t, double metre_per_unit, const char* up_axis) {
  std::ofstream o(f);
  o << "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
       "<COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" version=\"1.4.1\">\n"
    << "<asset><unit meter=\"" << metre_per_unit << "\"/><up_axis>" << up_axis << "</up_axis></asset>\n"
    << "<library_geometries><geometry id=\"g\"><mesh><source id=\"p\"><float_array id=\"pa\" count=\""
    << 3 * t.v.size() << "\">";
  for (const auto& p : t.v) o << p.x() << " " << p.y() << " " << p.z() << " ";
  o << "</float_array><technique_common><accessor source=\"#pa\" count=\"" << t.v.size()
    << "\" stride=\"3\"><param name=\"X\" type=\"float\"/><param name=\"Y\" type=\"float\"/>"
       "<param name=\"Z\" type=\"float\"/></accessor></technique_common></source>"
       "<vertices id=\"v\"><input semantic=\"POSITION\" source=\"#p\"/></vertices><triangles count=\""
    << t.f.size() << "\"><input semantic=\"VERTEX\" source=\"#v\" offset=\"0\"/><p>";
  for (const auto& tri : t.f) o << tri[0] << " " << tri[1] << " " << tri[2] << " ";
  o << "</p></triangles></mesh></geometry></library_geometries>\n"
       "<library_visual_scenes><visual_scene id=\"s\"><node id=\"n\"><instance_geometry url=\"#g\"/></node>"
       "</visual_scene></library_visual_scenes><scene><instance_visual_scene url=\"#s\"/></scene></COLLADA>\n";
}

ObjectConfig MeshObject(const std::filesystem::path& file, MeshUnits units = MeshUnits::kM, UpAxis up = UpAxis::kAuto) {
  ObjectConfig o;
  o.name = file.stem().string();
  o.shape = Shape::kMesh;
  o.mesh_file = file;
  o.units = units;
  o.up_axis = up;
  return o;
}

void ExpectBox(const ObjectMesh& m, const std::string& what) {
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(m.extent[a], kSize[a], 1e-5) << what << " axis " << a;
  EXPECT_NEAR(m.volume, kSize.prod(), 1e-3 * kSize.prod()) << what;  // closed: its own volume
  ASSERT_EQ(m.parts.size(), 1u) << what;
  EXPECT_NEAR(m.parts[0].volume, kSize.prod(), 1e-3 * kSize.prod()) << what;
  EXPECT_EQ(m.triangles, 12) << what;
}

TEST(GeneratedMeshes, EachFormatReadsInItsUnitsAndUpAxis) {
  const auto dir = testing::ScratchDir("generated_meshes");
  const Tris box = Box(V::Zero(), kSize);
  WriteObj(dir / "box_mm.obj", {InFileAxes(box, 'z', 1000)});
  WriteBinaryStl(dir / "box_inch.stl", InFileAxes(box, 'z', 1 / 0.0254));
  WritePly(dir / "box_xup.ply", InFileAxes(box, 'x', 1));
  WriteGltf(dir / "box.gltf", {InFileAxes(box, 'y', 1)});
  WriteDae(dir / "box_yup.dae", InFileAxes(box, 'y', 100), 0.01, "Y_UP");
  WriteDae(dir / "box_zup.dae", InFileAxes(box, 'z', 100), 0.01, "Z_UP");

  ExpectBox(ImportObjectMesh(MeshObject(dir / "box_mm.obj", MeshUnits::kMm), "obj"), "OBJ in mm");
  ExpectBox(ImportObjectMesh(MeshObject(dir / "box_inch.stl", MeshUnits::kInch), "stl"), "STL in inches");
  ExpectBox(ImportObjectMesh(MeshObject(dir / "box_xup.ply", MeshUnits::kM, UpAxis::kX), "ply"), "PLY x up");
  ExpectBox(ImportObjectMesh(MeshObject(dir / "box.gltf"), "gltf"), "glTF (y up by its specification)");
  // assimp applies COLLADA's <unit> and hands a Z_UP file over y up: units m, up_axis auto.
  ExpectBox(ImportObjectMesh(MeshObject(dir / "box_yup.dae"), "dae"), "COLLADA Y_UP in cm");
  ExpectBox(ImportObjectMesh(MeshObject(dir / "box_zup.dae"), "dae"), "COLLADA Z_UP in cm");

  // The wrong units or up axis give another size, and a mesh that ends up flat or tiny is an error.
  const ObjectMesh lying = ImportObjectMesh(MeshObject(dir / "box.gltf", MeshUnits::kM, UpAxis::kZ), "gltf");
  EXPECT_NEAR(lying.extent.z(), kSize.y(), 1e-5);
  EXPECT_NEAR(lying.extent.y(), kSize.z(), 1e-5);
  try {
    ImportObjectMesh(MeshObject(dir / "box.gltf", MeshUnits::kMm), "s.yaml:4: objects[0]");
    ADD_FAILURE() << "a 0.12 mm box was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("s.yaml:4: objects[0]"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("units"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "broken.obj") << "v 0 0 0\nthis is not OBJ\n";
  EXPECT_THROW(ImportObjectMesh(MeshObject(dir / "broken.obj"), "broken"), InputError);
}

// Whether p lies inside the convex hull.
bool InsideHull(const ConvexHull& h, const V& p) {
  for (const auto& t : h.triangles) {
    const V a = h.vertices[t[0]], n = (h.vertices[t[1]] - a).cross(h.vertices[t[2]] - a);
    if (n.dot(p - a) > 1e-9) return false;
  }
  return true;
}

TEST(GeneratedMeshes, AnLShapeCollidesThroughPartsThatLeaveItsCornerEmpty) {
  const auto dir = testing::ScratchDir("generated_meshes_l");
  // An L in the xy plane, 100 x 100 mm, arms 30 mm wide, 40 mm high: two boxes.
  const Tris a = Box(V(0, 0, 0), V(0.1, 0.03, 0.04)), b = Box(V(0, 0.03, 0), V(0.03, 0.1, 0.04));
  WriteGltf(dir / "l.gltf", {InFileAxes(a, 'y', 1), InFileAxes(b, 'y', 1)});
  WriteObj(dir / "l.obj", {a, b});
  WriteObj(dir / "arm_a.obj", {a});
  WriteObj(dir / "arm_b.obj", {b});
  // A point of the L's empty corner inside its hull (which cuts the corner along x + y = 130 mm),
  // 20 mm from both arms, in the object frame (centred on the L's box: 50, 50, 20 mm).
  const V corner = V(0.05, 0.05, 0.02) - V(0.05, 0.05, 0.02);
  const double l_volume = (0.1 * 0.03 + 0.03 * 0.07) * 0.04;

  ObjectConfig hull = MeshObject(dir / "l.gltf");
  const ObjectMesh whole = ImportObjectMesh(hull, "hull");
  ASSERT_EQ(whole.parts.size(), 1u);
  EXPECT_TRUE(InsideHull(whole.parts[0], corner)) << "the hull of an L covers its corner";

  ObjectConfig sub = MeshObject(dir / "l.gltf");
  sub.collision.mode = CollisionMode::kSubmeshes;
  ObjectConfig files = MeshObject(dir / "l.obj");
  files.collision.mode = CollisionMode::kFiles;
  files.collision.files = {dir / "arm_a.obj", dir / "arm_b.obj"};
  ObjectConfig decompose = MeshObject(dir / "l.obj");
  decompose.collision.mode = CollisionMode::kDecompose;
  for (const auto& [what, o] : {std::pair<std::string, const ObjectConfig*>{"submeshes", &sub}, {"files", &files},
                                {"decompose", &decompose}}) {
    const ObjectMesh m = ImportObjectMesh(*o, "parts");
    EXPECT_GE(m.parts.size(), 2u) << what;
    double parts = 0;
    for (const auto& p : m.parts) {
      EXPECT_FALSE(InsideHull(p, corner)) << what << ": a part fills the corner";
      parts += p.volume;
    }
    EXPECT_NEAR(parts, l_volume, 0.25 * l_volume) << what;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(m.extent[k], k == 2 ? 0.04 : 0.1, 1e-5) << what;
  }
  EXPECT_EQ(ImportObjectMesh(sub, "sub").parts.size(), 2u);
  EXPECT_EQ(ImportObjectMesh(files, "files").parts.size(), 2u);
}

}  // namespace
}  // namespace pb
