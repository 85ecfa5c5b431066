#include "sim/convex_hull.h"

#include <cstdio>
#include <cstring>
#include <mutex>

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

namespace pb {

namespace {

// Qhull reports problems on a FILE*; they are turned into `why` here, not printed.
FILE* NullFile() {
  static FILE* f = std::fopen("/dev/null", "w");
  return f;
}

template <class Visit>
bool RunQhull(const std::vector<Eigen::Vector3d>& points, std::string* why, Visit visit) {
  if (points.size() < 4) {
    if (why) *why = "fewer than 4 points";
    return false;
  }
  std::vector<coordT> coords(points.size() * 3);
  for (std::size_t i = 0; i < points.size(); ++i)
    for (int k = 0; k < 3; ++k) coords[3 * i + k] = points[i][k];
  qhT qh_qh;
  qhT* qh = &qh_qh;
  qh_zero(qh, NullFile());
  char options[] = "qhull Qt";
  const int exitcode = qh_new_qhull(qh, 3, static_cast<int>(points.size()), coords.data(), False, options,
                                    nullptr, NullFile());
  bool ok = exitcode == 0;
  if (ok) {
    qh_getarea(qh, qh->facet_list);
    visit(qh);
  } else if (why) {
    *why = "qhull error " + std::to_string(exitcode) + " (the points are flat or collinear)";
  }
  qh_freeqhull(qh, !qh_ALL);
  int curlong = 0, totlong = 0;
  qh_memfreeshort(qh, &curlong, &totlong);
  return ok;
}

}  // namespace

ConvexHull ComputeConvexHull(const std::vector<Eigen::Vector3d>& points, std::string* why) {
  ConvexHull hull;
  RunQhull(points, why, [&](qhT* qh) {
    hull.volume = qh->totvol;
    std::vector<int> index(points.size(), -1);
    facetT* facet;
    FORALLfacets {
      std::array<int, 3> tri{};
      int n = 0;
      vertexT *vertex, **vertexp;
      FOREACHvertex_(facet->vertices) {
        if (n == 3) break;
        const int id = qh_pointid(qh, vertex->point);
        if (index[id] < 0) {
          index[id] = static_cast<int>(hull.vertices.size());
          hull.vertices.push_back(points[id]);
        }
        tri[n++] = index[id];
      }
      if (n != 3) continue;
      // Orient counter-clockwise seen from outside (along the facet's outward normal).
      const Eigen::Vector3d a = hull.vertices[tri[0]], b = hull.vertices[tri[1]], c = hull.vertices[tri[2]];
      const Eigen::Vector3d nrm(facet->normal[0], facet->normal[1], facet->normal[2]);
      if ((b - a).cross(c - a).dot(nrm) < 0) std::swap(tri[1], tri[2]);
      hull.triangles.push_back(tri);
    }
  });
  if (!hull.ok() && why && why->empty()) *why = "the points span no volume";
  return hull;
}

double ConvexHullVolume(const std::vector<Eigen::Vector3d>& points) {
  double v = 0;
  RunQhull(points, nullptr, [&](qhT* qh) { v = qh->totvol; });
  return v;
}

std::vector<unsigned char> ToBinaryStl(const std::vector<Eigen::Vector3d>& v,
                                       const std::vector<std::array<int, 3>>& tris) {
  // 80-byte header, uint32 count, then 50 bytes per triangle (normal, 3 corners, attribute).
  std::vector<unsigned char> out(84 + 50 * tris.size(), 0);
  const std::uint32_t count = static_cast<std::uint32_t>(tris.size());
  std::memcpy(out.data() + 80, &count, 4);
  std::size_t at = 84;
  for (const auto& t : tris) {
    const Eigen::Vector3f a = v[t[0]].cast<float>(), b = v[t[1]].cast<float>(), c = v[t[2]].cast<float>();
    Eigen::Vector3f n = (b - a).cross(c - a);
    if (n.norm() > 0) n.normalize();
    const float f[12] = {n.x(), n.y(), n.z(), a.x(), a.y(), a.z(), b.x(), b.y(), b.z(), c.x(), c.y(), c.z()};
    std::memcpy(out.data() + at, f, sizeof f);
    at += 50;
  }
  return out;
}

}  // namespace pb
