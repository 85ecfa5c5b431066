#include "sim/mesh_file.h"

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <cctype>
#include <cmath>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"

namespace pb {

MeshFile::~MeshFile() {
  if (scene_) aiReleaseImport(scene_);
}

MeshFile::MeshFile(MeshFile&& other) noexcept : scene_(other.scene_) { other.scene_ = nullptr; }

void CheckPlyHeader(std::string_view bytes, const std::string& what, bool named_ply) {
  if (!named_ply && bytes.substr(0, 3) != "ply") return;
  if (bytes.substr(0, 4) != "ply\n" && bytes.substr(0, 5) != "ply\r\n")
    throw InputError(what + ": PLY file whose first line is not 'ply'");
  // The header is ASCII lines up to end_header, also in binary PLY files.
  const std::string_view header = bytes.substr(0, std::min<std::size_t>(bytes.size(), 1 << 16));
  std::size_t pos = 0;
  while (pos < header.size()) {
    std::size_t nl = header.find('\n', pos);
    if (nl == std::string_view::npos) nl = header.size();
    std::string_view line = header.substr(pos, nl - pos);
    pos = nl + 1;
    // Trailing blanks and CR are allowed (assimp's own sample files have them).
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.remove_suffix(1);
    if (line == "end_header") return;
    if (line.substr(0, 8) != "element ") continue;
    const std::size_t sp = line.rfind(' ');
    const std::string_view name = line.substr(8, sp > 8 ? sp - 8 : 0);
    const std::string_view count_text = line.substr(sp + 1);
    bool digits = !count_text.empty() && count_text.size() <= 12;
    for (char c : count_text) digits = digits && std::isdigit(static_cast<unsigned char>(c));
    if (!digits) throw InputError(what + ": PLY header: element '" + std::string(name) + "' has no valid count");
    const std::size_t count = std::stoull(std::string(count_text));
    const std::size_t limit = name == "vertex" ? kMaxMeshVertices : kMaxMeshFaces;
    if (count > limit)
      throw InputError(what + ": PLY header declares " + std::to_string(count) + " elements '" + std::string(name) +
                       "', more than the limit of " + std::to_string(limit));
  }
  throw InputError(what + ": PLY header without end_header in its first 64 KiB");
}

namespace {

// What every later step and the scene rely on: meshes with vertices and faces, finite
// vertices, faces of at least one index, each naming a vertex of its mesh, and no polygon flag
// without a polygon (assimp's triangulation asserts on that: a PLY face line that reads as no
// index at all left a face of 0 indices and the flag set, and ended the process with SIGABRT).
void CheckScene(const aiScene* s, const std::string& what) {
  if (s->mNumMeshes == 0 || !s->mMeshes) throw InputError(what + ": holds no mesh");
  std::size_t vertices = 0, faces = 0;
  for (unsigned m = 0; m < s->mNumMeshes; ++m) {
    const aiMesh* am = s->mMeshes[m];
    if (!am || (am->mNumVertices > 0 && !am->mVertices) || (am->mNumFaces > 0 && !am->mFaces))
      throw InputError(what + ": mesh " + std::to_string(m) + " is malformed");
    vertices += am->mNumVertices;
    faces += am->mNumFaces;
    if (vertices > kMaxMeshVertices || faces > kMaxMeshFaces)
      throw InputError(what + ": more than " + std::to_string(kMaxMeshVertices) + " vertices or " +
                       std::to_string(kMaxMeshFaces) + " faces");
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      const aiVector3D& p = am->mVertices[v];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        throw InputError(what + ": vertex " + std::to_string(v) + " of mesh " + std::to_string(m) +
                         " is not finite");
    }
    bool polygon = false;
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices == 0 || !face.mIndices)
        throw InputError(what + ": face " + std::to_string(f) + " of mesh " + std::to_string(m) +
                         " has no vertex index");
      polygon = polygon || face.mNumIndices > 3;
      for (unsigned k = 0; k < face.mNumIndices; ++k)
        if (face.mIndices[k] >= am->mNumVertices)
          throw InputError(what + ": face " + std::to_string(f) + " of mesh " + std::to_string(m) + " refers to vertex " +
                           std::to_string(face.mIndices[k]) + " of " + std::to_string(am->mNumVertices));
    }
    if ((am->mPrimitiveTypes & aiPrimitiveType_POLYGON) && !polygon)
      throw InputError(what + ": mesh " + std::to_string(m) + " is marked as holding polygons but has none");
  }
}

MeshFile Import(std::string_view bytes, const std::string& hint, unsigned flags, const std::string& what) {
  MeshFile mesh(aiImportFileFromMemory(bytes.data(), static_cast<unsigned>(bytes.size()), flags, hint.c_str()));
  if (!mesh.scene()) {
    const std::string why = aiGetErrorString();
    throw InputError(what + ": cannot read: " + (why.empty() ? "assimp gave no reason" : why));
  }
  CheckScene(mesh.scene(), what);
  return mesh;
}

}  // namespace

MeshFile ParseMeshBytes(std::string_view bytes, const std::string& name, const std::string& where,
                        unsigned post_processing) {
  const std::string what = where + ": mesh " + name;
  std::string hint = std::filesystem::path(name).extension().string();
  if (!hint.empty()) hint.erase(0, 1);
  for (char& c : hint) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  CheckPlyHeader(bytes, what, hint == "ply");
  // The file as read, checked before any post-processing step reads its indices (assimp's
  // own validation does not refuse everything its steps assert on); then read again with the
  // steps asked for, and checked again.
  MeshFile raw = Import(bytes, hint, aiProcess_ValidateDataStructure, what);
  if ((post_processing & ~static_cast<unsigned>(aiProcess_ValidateDataStructure)) == 0) return raw;
  return Import(bytes, hint, post_processing | aiProcess_ValidateDataStructure, what);
}

MeshFile ReadMeshFile(const std::filesystem::path& file, const std::string& where, unsigned post_processing) {
  std::string bytes;
  try {
    bytes = ReadInputFile(file, "mesh file");
  } catch (const InputError& e) {
    throw InputError(where + ": " + e.what());
  }
  return ParseMeshBytes(bytes, file.string(), where, post_processing);
}

}  // namespace pb
