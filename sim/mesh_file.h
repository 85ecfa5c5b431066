// Mesh files of scenario objects (OBJ, STL, PLY), read and checked before anything uses them:
// the bytes through ReadInputFile (a regular file within the size limit, never a FIFO or a
// device), a PLY header's element counts against the limits before assimp allocates for them,
// assimp with aiProcess_ValidateDataStructure (which runs before every other post-processing
// step and rejects, among others, face indices out of range), and then by hand: at least one
// mesh, every face index in range, every vertex finite, the vertex and face counts within
// kMaxMeshVertices / kMaxMeshFaces. A bad mesh is an InputError naming `where` (the scenario's
// FILE:LINE: objects[i].mesh), never a crash inside assimp or MuJoCo.
#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

struct aiScene;

namespace pb {

// Per file: enough for scanned household objects (YCB's are below 100k faces), and a bound on
// what a scene compile spends on it (MuJoCo computes each mesh's convex hull with qhull).
inline constexpr std::size_t kMaxMeshVertices = 1'000'000;
inline constexpr std::size_t kMaxMeshFaces = 1'000'000;

// An imported and validated mesh file (the aiScene is released with it).
class MeshFile {
 public:
  explicit MeshFile(const aiScene* scene) : scene_(scene) {}
  ~MeshFile();
  MeshFile(MeshFile&&) noexcept;
  MeshFile(const MeshFile&) = delete;
  MeshFile& operator=(const MeshFile&) = delete;
  MeshFile& operator=(MeshFile&&) = delete;
  const aiScene* scene() const { return scene_; }

 private:
  const aiScene* scene_;
};

// Reads `file` with assimp's `post_processing` steps (aiProcess_* flags; validation is always
// added). Throws InputError "WHERE: mesh FILE: problem".
MeshFile ReadMeshFile(const std::filesystem::path& file, const std::string& where, unsigned post_processing);

// The same checks on bytes already in memory (`name` gives the format by its extension and is
// used in messages); for the fuzz target and tests.
MeshFile ParseMeshBytes(std::string_view bytes, const std::string& name, const std::string& where,
                        unsigned post_processing);

// A PLY file (named .ply, or its bytes starting with "ply", as assimp picks its reader) must
// start with the line "ply" and end its header within 64 KiB (assimp's PLY reader never
// returned on "ply\x02ply..."), and the element counts it declares must be within the limits
// (assimp reserves memory for them before it reads a vertex). Throws InputError; not a PLY:
// nothing to check.
void CheckPlyHeader(std::string_view bytes, const std::string& what, bool named_ply = false);

}  // namespace pb
