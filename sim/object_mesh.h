// Mesh objects as users have them: OBJ, STL, PLY, glTF (.gltf, .glb) and COLLADA (.dae) read
// through assimp, in the file's units and up axis, with the texture image of the object or of
// the mesh's own material, and several convex collision parts (MuJoCo 2.2.2 collides with each
// mesh geom's convex hull): the whole hull, one per sub-mesh, one per file, or a convex
// decomposition computed at load (sim/convex_decomposition.h).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "pipeline/campaign/scenario.h"
#include "sim/convex_hull.h"

namespace pb {

struct ObjectMesh {
  // The visual mesh, centred on its box, in the object frame (z up, m): OBJ text with texture
  // coordinates when textured, else binary STL; `visual_ext` is "obj" or "stl".
  std::vector<unsigned char> visual;
  std::string visual_ext;
  std::vector<unsigned char> texture_png;  // empty: untextured
  std::vector<ConvexHull> parts;           // convex collision parts, same frame
  std::vector<Eigen::Vector3d> vertices;   // the visual mesh's vertices (object frame)
  Eigen::Vector3d extent = Eigen::Vector3d::Zero();  // box size (m)
  double radius = 0;        // m, farthest vertex from the box centre
  double volume = 0;        // m^3: the closed mesh's own, else the parts'
  double hull_volume = 0;   // m^3, of the whole mesh
  int triangles = 0;
};

// Reads the object's mesh (o.shape must be mesh). Throws InputError starting with `where`
// (FILE:LINE: KEY) for a file assimp cannot read, no triangles, a flat mesh, a missing
// texture, or a collision part without volume.
ObjectMesh ImportObjectMesh(const ObjectConfig& o, const std::string& where);

}  // namespace pb
