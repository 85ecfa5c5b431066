// Convex hulls of point sets (Debian's libqhull, reentrant API) as closed, outward-facing
// triangle meshes with their volume: the collision parts of mesh objects and the concavity
// measure of the convex decomposition.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace pb {

struct ConvexHull {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;  // counter-clockwise seen from outside
  double volume = 0;                          // m^3
  bool ok() const { return !triangles.empty() && volume > 0; }
};

// The hull of `points`; a hull with no triangles (and `why` set) when the points are fewer
// than 4 or all lie in a plane or a line.
ConvexHull ComputeConvexHull(const std::vector<Eigen::Vector3d>& points, std::string* why = nullptr);
// Only the hull's volume (cheaper: no mesh is built); 0 for degenerate input.
double ConvexHullVolume(const std::vector<Eigen::Vector3d>& points);

// Binary STL of a triangle mesh, what MuJoCo 2.2.2 reads.
std::vector<unsigned char> ToBinaryStl(const std::vector<Eigen::Vector3d>& vertices,
                                       const std::vector<std::array<int, 3>>& triangles);

}  // namespace pb
