#include "sim/object_mesh.h"

#include <assimp/cimport.h>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "sim/convex_decomposition.h"
#include "sim/mesh_file.h"

namespace pb {

namespace {

struct RawMesh {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector2d> uv;
  std::vector<std::array<int, 3>> tri;
};

struct RawScene {
  std::vector<RawMesh> meshes;
  bool has_uv = false;
  std::filesystem::path texture_file;          // a texture file the materials name
  std::vector<unsigned char> embedded_texture; // or an embedded one (glb), compressed image bytes
};

std::string LowerExt(const std::filesystem::path& p) {
  std::string s;
  for (char c : p.extension().string()) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

void Walk(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent, RawScene& out) {
  const aiMatrix4x4 X = parent * node->mTransformation;
  for (unsigned k = 0; k < node->mNumMeshes; ++k) {
    const aiMesh* mesh = scene->mMeshes[node->mMeshes[k]];
    if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    RawMesh m;
    m.v.reserve(mesh->mNumVertices);
    for (unsigned i = 0; i < mesh->mNumVertices; ++i) {
      const aiVector3D p = X * mesh->mVertices[i];
      m.v.emplace_back(p.x, p.y, p.z);
      if (mesh->mTextureCoords[0]) m.uv.emplace_back(mesh->mTextureCoords[0][i].x, mesh->mTextureCoords[0][i].y);
      else m.uv.emplace_back(0, 0);
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices == 3)
        m.tri.push_back({static_cast<int>(face.mIndices[0]), static_cast<int>(face.mIndices[1]),
                         static_cast<int>(face.mIndices[2])});
    }
    if (m.tri.empty()) continue;
    if (mesh->mTextureCoords[0]) out.has_uv = true;
    // The first texture a material names is the object's.
    if (out.texture_file.empty() && out.embedded_texture.empty() && mesh->mMaterialIndex < scene->mNumMaterials) {
      const aiMaterial* mat = scene->mMaterials[mesh->mMaterialIndex];
      aiString path;
      for (aiTextureType type : {aiTextureType_DIFFUSE, aiTextureType_BASE_COLOR}) {
        if (aiGetMaterialTexture(mat, type, 0, &path, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr) != AI_SUCCESS)
          continue;
        const std::string p = path.C_Str();
        if (!p.empty() && p[0] == '*') {
          const int index = std::atoi(p.c_str() + 1);
          if (index >= 0 && index < static_cast<int>(scene->mNumTextures) && scene->mTextures[index]->mHeight == 0) {
            const auto* bytes = reinterpret_cast<const unsigned char*>(scene->mTextures[index]->pcData);
            out.embedded_texture.assign(bytes, bytes + scene->mTextures[index]->mWidth);
          }
        } else if (!p.empty()) {
          out.texture_file = p;
        }
        break;
      }
    }
    out.meshes.push_back(std::move(m));
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) Walk(scene, node->mChildren[c], X, out);
}

RawScene LoadRaw(const std::filesystem::path& file, const std::string& where) {
  // Self-contained formats are first read and checked from their bytes (sim/mesh_file.h: the
  // file's kind and size, a PLY header's counts before assimp allocates for them, face indices,
  // finite vertices); glTF and COLLADA reference other files and are read from disk below, with
  // assimp's own validation.
  std::string ext = file.extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (ext == ".ply" || ext == ".stl" || ext == ".obj") ReadMeshFile(file, where, aiProcess_Triangulate);
  const aiScene* scene =
      aiImportFile(file.string().c_str(), aiProcess_ValidateDataStructure | aiProcess_Triangulate |
                                              aiProcess_JoinIdenticalVertices | aiProcess_SortByPType);
  if (!scene || !scene->mRootNode) {
    const std::string why = aiGetErrorString();
    if (scene) aiReleaseImport(scene);
    throw InputError(where + ": cannot read mesh " + file.lexically_normal().string() + ": " +
                     (why.empty() ? "assimp returned no scene" : why));
  }
  RawScene out;
  Walk(scene, scene->mRootNode, aiMatrix4x4(), out);
  aiReleaseImport(scene);
  if (out.meshes.empty())
    throw InputError(where + ": mesh " + file.lexically_normal().string() + " has no triangles");
  if (!out.texture_file.empty() && out.texture_file.is_relative())
    out.texture_file = (file.parent_path() / out.texture_file).lexically_normal();
  return out;
}

// The rotation that turns the file's up axis into z.
Eigen::Matrix3d UpRotation(UpAxis up, const std::filesystem::path& file) {
  if (up == UpAxis::kAuto) {
    const std::string ext = LowerExt(file);
    up = ext == ".gltf" || ext == ".glb" || ext == ".dae" ? UpAxis::kY : UpAxis::kZ;
  }
  Eigen::Matrix3d R;
  switch (up) {
    case UpAxis::kX: R << 0, 1, 0, 0, 0, 1, 1, 0, 0; break;        // x -> z, y -> x, z -> y
    case UpAxis::kY: R << 1, 0, 0, 0, 0, -1, 0, 1, 0; break;       // y -> z, z -> -y
    case UpAxis::kMinusX: R << 0, 0, 1, 0, 1, 0, -1, 0, 0; break;  // -x -> z
    case UpAxis::kMinusY: R << 1, 0, 0, 0, 0, 1, 0, -1, 0; break;  // -y -> z
    case UpAxis::kMinusZ: R << 1, 0, 0, 0, -1, 0, 0, 0, -1; break; // -z -> z
    default: R.setIdentity();
  }
  return R;
}

void Transform(RawScene& raw, const Eigen::Matrix3d& R, const Eigen::Vector3d& scale) {
  for (auto& m : raw.meshes)
    for (auto& p : m.v) p = R * p.cwiseProduct(scale);
}

std::vector<Eigen::Vector3d> AllVertices(const RawScene& raw) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& m : raw.meshes) out.insert(out.end(), m.v.begin(), m.v.end());
  return out;
}

// Whether every edge (vertices welded by position) is shared by exactly two triangles.
bool Watertight(const std::vector<Eigen::Vector3d>& v, const std::vector<std::array<int, 3>>& tri, double tol) {
  std::map<std::array<long long, 3>, int> weld;
  std::vector<int> id(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::array<long long, 3> key{std::llround(v[i].x() / tol), std::llround(v[i].y() / tol),
                                       std::llround(v[i].z() / tol)};
    id[i] = weld.emplace(key, static_cast<int>(weld.size())).first->second;
  }
  std::map<std::pair<int, int>, int> edges;
  for (const auto& t : tri)
    for (int k = 0; k < 3; ++k) {
      const int a = id[t[k]], b = id[t[(k + 1) % 3]];
      if (a == b) continue;
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
  for (const auto& [e, count] : edges)
    if (count != 2) return false;
  return !edges.empty();
}

std::string Obj(const std::vector<Eigen::Vector3d>& v, const std::vector<Eigen::Vector2d>& uv,
                const std::vector<std::array<int, 3>>& tri) {
  std::string s;
  s.reserve(v.size() * 60 + tri.size() * 30);
  char line[160];
  for (const auto& p : v) {
    std::snprintf(line, sizeof line, "v %.7g %.7g %.7g\n", p.x(), p.y(), p.z());
    s += line;
  }
  for (const auto& t : uv) {
    std::snprintf(line, sizeof line, "vt %.7g %.7g\n", t.x(), t.y());
    s += line;
  }
  for (const auto& t : tri) {
    std::snprintf(line, sizeof line, "f %d/%d %d/%d %d/%d\n", t[0] + 1, t[0] + 1, t[1] + 1, t[1] + 1, t[2] + 1, t[2] + 1);
    s += line;
  }
  return s;
}

// Truevision TGA, which OpenCV does not read but many COLLADA and OBJ models use: uncompressed or
// run-length encoded true colour (types 2, 10), 24 or 32 bits, either row order (written here
// from the format's description; no Debian library of the project reads it).
cv::Mat DecodeTga(const std::vector<unsigned char>& b) {
  if (b.size() < 18) return {};
  const int id = b[0], type = b[2], w = b[12] | (b[13] << 8), h = b[14] | (b[15] << 8), bpp = b[16];
  const bool top_down = b[17] & 0x20;
  if ((type != 2 && type != 10) || (bpp != 24 && bpp != 32) || w <= 0 || h <= 0 || b[1] != 0) return {};
  const int n = bpp / 8;
  std::size_t at = 18 + id;
  std::vector<unsigned char> px(static_cast<std::size_t>(w) * h * n);
  if (type == 2) {
    if (at + px.size() > b.size()) return {};
    std::copy(b.begin() + static_cast<std::ptrdiff_t>(at), b.begin() + static_cast<std::ptrdiff_t>(at + px.size()), px.begin());
  } else {
    std::size_t out = 0;
    while (out < px.size()) {
      if (at >= b.size()) return {};
      const int head = b[at++], count = (head & 0x7f) + 1;
      if (head & 0x80) {
        if (at + n > b.size()) return {};
        for (int k = 0; k < count && out < px.size(); ++k, out += n) std::copy(&b[at], &b[at] + n, &px[out]);
        at += n;
      } else {
        if (at + static_cast<std::size_t>(count) * n > b.size()) return {};
        for (int k = 0; k < count * n && out < px.size(); ++k) px[out++] = b[at++];
      }
    }
  }
  cv::Mat img(h, w, CV_8UC3);
  for (int r = 0; r < h; ++r) {
    const int src = top_down ? r : h - 1 - r;
    for (int c = 0; c < w; ++c) {
      const unsigned char* p = &px[(static_cast<std::size_t>(src) * w + c) * n];
      img.at<cv::Vec3b>(r, c) = cv::Vec3b(p[0], p[1], p[2]);  // stored B, G, R: OpenCV's order
    }
  }
  return img;
}

std::vector<unsigned char> ToPng(const std::vector<unsigned char>& image_bytes, const std::string& what,
                                 const std::string& where) {
  cv::Mat img = cv::imdecode(image_bytes, cv::IMREAD_COLOR);
  if (img.empty()) img = DecodeTga(image_bytes);
  if (img.empty()) throw InputError(where + ": cannot decode the texture image " + what);
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", img, png)) throw InputError(where + ": cannot encode the texture " + what + " as PNG");
  return png;
}

std::string DecompositionKey(const ObjectConfig& o, const Eigen::Vector3d& scale) {
  std::error_code ec;
  std::ostringstream k;
  k << o.mesh_file.lexically_normal().string() << "|" << std::filesystem::file_size(o.mesh_file, ec) << "|"
    << std::filesystem::last_write_time(o.mesh_file, ec).time_since_epoch().count() << "|" << scale.transpose()
    << "|" << static_cast<int>(o.up_axis) << "|" << o.collision.voxels << "|" << o.collision.max_parts << "|"
    << o.collision.max_concavity;
  return k.str();
}

}  // namespace

ObjectMesh ImportObjectMesh(const ObjectConfig& o, const std::string& where) {
  PB_CHECK(o.shape == Shape::kMesh, "ImportObjectMesh on a " << ToString(o.shape));
  const Eigen::Vector3d scale = o.mesh_scale.value * MetresPer(o.units);
  const Eigen::Matrix3d R = UpRotation(o.up_axis, o.mesh_file);
  RawScene raw = LoadRaw(o.mesh_file, where);
  Transform(raw, R, scale);
  const std::string name = o.mesh_file.lexically_normal().string();

  // One visual mesh of all sub-meshes, centred on its box.
  ObjectMesh out;
  std::vector<Eigen::Vector2d> uv;
  std::vector<std::array<int, 3>> tri;
  for (const auto& m : raw.meshes) {
    const int base = static_cast<int>(out.vertices.size());
    out.vertices.insert(out.vertices.end(), m.v.begin(), m.v.end());
    uv.insert(uv.end(), m.uv.begin(), m.uv.end());
    for (const auto& t : m.tri) tri.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
  if (tri.size() < 4) throw InputError(where + ": mesh " + name + " has fewer than 4 triangles");
  Eigen::Vector3d lo = out.vertices[0], hi = out.vertices[0];
  for (const auto& v : out.vertices) {
    if (!v.allFinite()) throw InputError(where + ": mesh " + name + " has NaN or infinite vertices");
    lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  }
  const Eigen::Vector3d centre = (lo + hi) / 2;
  out.extent = hi - lo;
  if (out.extent.minCoeff() < 1e-4) {
    std::ostringstream os;
    os << where << ": mesh " << name << " is flat or tiny (extent " << out.extent.transpose()
       << " m after scale and units); check scale, units and up_axis";
    throw InputError(os.str());
  }
  for (auto& v : out.vertices) {
    v -= centre;
    out.radius = std::max(out.radius, v.norm());
  }
  for (auto& m : raw.meshes)
    for (auto& v : m.v) v -= centre;
  out.triangles = static_cast<int>(tri.size());

  // The texture: the object's own image, else (type image without a file) the mesh's.
  if (o.texture.type == TextureType::kImage) {
    if (!raw.has_uv)
      throw InputError(where + ": mesh " + name + " has no texture coordinates, so it cannot carry texture.type image");
    std::vector<unsigned char> bytes;
    std::string what;
    if (!o.texture.file.empty()) {
      const std::string text = ReadInputFile(o.texture.file, "texture image");
      bytes.assign(text.begin(), text.end());
      what = o.texture.file.string();
    } else if (!raw.embedded_texture.empty()) {
      bytes = raw.embedded_texture;
      what = "embedded in " + name;
    } else if (!raw.texture_file.empty()) {
      std::error_code ec;
      if (!std::filesystem::is_regular_file(raw.texture_file, ec))
        throw InputError(where + ": the material of " + name + " names the texture " + raw.texture_file.string() +
                         ", which does not exist");
      const std::string text = ReadInputFile(raw.texture_file, "texture image");
      bytes.assign(text.begin(), text.end());
      what = raw.texture_file.string();
    } else {
      throw InputError(where + ": texture.type image without a file, and the materials of " + name +
                       " name no texture; give texture.file");
    }
    out.texture_png = ToPng(bytes, what, where);
    const std::string obj = Obj(out.vertices, uv, tri);
    out.visual.assign(obj.begin(), obj.end());
    out.visual_ext = "obj";
  } else {
    out.visual = ToBinaryStl(out.vertices, tri);
    out.visual_ext = "stl";
  }

  // The collision parts.
  std::string why;
  const ConvexHull whole = ComputeConvexHull(out.vertices, &why);
  if (!whole.ok()) throw InputError(where + ": mesh " + name + " spans no volume: " + why);
  out.hull_volume = whole.volume;
  switch (o.collision.mode) {
    case CollisionMode::kHull:
      out.parts.push_back(whole);
      break;
    case CollisionMode::kSubmeshes:
      for (std::size_t i = 0; i < raw.meshes.size(); ++i) {
        ConvexHull h = ComputeConvexHull(raw.meshes[i].v, &why);
        if (!h.ok())
          throw InputError(where + ": sub-mesh " + std::to_string(i) + " of " + name +
                           " spans no volume and cannot be a collision part (" + why + ")");
        out.parts.push_back(std::move(h));
      }
      break;
    case CollisionMode::kFiles:
      for (const auto& f : o.collision.files) {
        RawScene part = LoadRaw(f, where);
        Transform(part, R, scale);
        std::vector<Eigen::Vector3d> pts = AllVertices(part);
        for (auto& p : pts) p -= centre;
        ConvexHull h = ComputeConvexHull(pts, &why);
        if (!h.ok())
          throw InputError(where + ": collision part " + f.string() + " spans no volume (" + why + ")");
        out.parts.push_back(std::move(h));
      }
      break;
    case CollisionMode::kDecompose: {
      // Computed once per process and file (a campaign's workers build the same scene often).
      static std::mutex mutex;
      static std::map<std::string, std::vector<ConvexHull>> cache;
      const std::string k = DecompositionKey(o, scale);
      std::lock_guard<std::mutex> lock(mutex);
      auto it = cache.find(k);
      if (it == cache.end()) {
        DecompositionParams p;
        p.voxels = o.collision.voxels;
        p.max_parts = o.collision.max_parts;
        p.max_concavity = o.collision.max_concavity;
        Decomposition d;
        try {
          d = DecomposeConvex(out.vertices, tri, p);
        } catch (const InputError& e) {
          throw InputError(where + ": " + name + ": " + e.what());
        }
        spdlog::debug("{}: {} convex parts (worst concavity {:.3f}, closed {})", name, d.parts.size(),
                      d.worst_concavity, d.closed);
        it = cache.emplace(k, std::move(d.parts)).first;
      }
      out.parts = it->second;
      break;
    }
  }
  double parts_volume = 0;
  for (const auto& p : out.parts) parts_volume += p.volume;
  out.volume = parts_volume;
  // A closed mesh has its own volume (the parts of a decomposition overlap or miss a little).
  if (Watertight(out.vertices, tri, 1e-7 + 1e-6 * out.extent.maxCoeff())) {
    double v = 0;
    for (const auto& t : tri) v += out.vertices[t[0]].dot(out.vertices[t[1]].cross(out.vertices[t[2]])) / 6;
    if (std::abs(v) > 1e-12 && std::abs(v) <= out.hull_volume * 1.001) out.volume = std::abs(v);
  }
  return out;
}

}  // namespace pb
