// An approximate convex decomposition of a triangle mesh, computed at load, for concave mesh
// objects (MuJoCo 2.2.2 collides with each mesh geom's convex hull). Debian 12 packages neither
// V-HACD nor CoACD, so this is written here, after the idea of V-HACD (voxelise, then cut
// recursively with planes where the hull is emptiest), much simplified:
//
//   1. voxelise: surface voxels from points sampled on every triangle, interior voxels by a
//      flood fill from outside (an open mesh has none; its parts then hug its surface);
//   2. the concavity of a part is its hull's excess volume, hull volume - voxel volume;
//   3. the part with the largest excess is cut by the axis-aligned plane (five positions per
//      axis) that leaves the least excess in its two halves, each half split further into its
//      connected pieces, until every part's 1 - volume / hull volume is below max_concavity or
//      there are max_parts parts;
//   4. each part's hull is built from the surface samples and interior voxel corners it holds,
//      so the parts follow the true surface, not the voxel staircase.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "sim/convex_hull.h"

namespace pb {

struct DecompositionParams {
  int voxels = 40;              // along the longest side of the mesh's box
  int max_parts = 12;
  double max_concavity = 0.04;  // a part is final when 1 - volume / hull volume is below this
  double min_part_fraction = 0.002;  // pieces with less of the total volume are dropped
};

struct Decomposition {
  std::vector<ConvexHull> parts;
  double voxel_volume = 0;      // m^3, the solid's volume on the voxel grid (interior + half the surface)
  double hull_volume = 0;       // m^3, the whole mesh's hull
  bool closed = false;          // the flood fill found an interior
  double worst_concavity = 0;   // of the final parts
};

// vertices and triangles of the mesh (m). Throws InputError for an empty mesh.
Decomposition DecomposeConvex(const std::vector<Eigen::Vector3d>& vertices,
                              const std::vector<std::array<int, 3>>& triangles, const DecompositionParams& params);

}  // namespace pb
