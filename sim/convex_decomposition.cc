#include "sim/convex_decomposition.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

#include "pipeline/core/check.h"

namespace pb {

namespace {

enum : unsigned char { kEmpty = 0, kSurface = 1, kInterior = 2, kExterior = 3 };

struct Grid {
  Eigen::Vector3d origin;  // corner of voxel (0, 0, 0)
  double h = 0;
  int nx = 0, ny = 0, nz = 0;
  std::vector<unsigned char> state;
  std::vector<std::vector<Eigen::Vector3d>> samples;  // per surface voxel, up to kMaxSamples
  int Index(int i, int j, int k) const { return (k * ny + j) * nx + i; }
  Eigen::Vector3i Cell(int index) const { return {index % nx, (index / nx) % ny, index / (nx * ny)}; }
  Eigen::Vector3d Centre(int index) const {
    const Eigen::Vector3i c = Cell(index);
    return origin + h * (c.cast<double>() + Eigen::Vector3d::Constant(0.5));
  }
  bool Inside(int i, int j, int k) const { return i >= 0 && j >= 0 && k >= 0 && i < nx && j < ny && k < nz; }
};

constexpr int kMaxSamples = 6;

struct Part {
  std::vector<int> voxels;
  double volume = 0, hull_volume = 0;
  bool final = false;
  double Excess() const { return std::max(0.0, hull_volume - volume); }
  double Concavity() const { return hull_volume > 0 ? 1 - volume / hull_volume : 0; }
};

// The points whose hull stands for a set of voxels: the surface samples of its surface voxels
// and the corners of its interior voxels that border something outside the set (`member`).
template <class Member>
std::vector<Eigen::Vector3d> HullPoints(const Grid& g, const std::vector<int>& voxels, Member member, bool all_samples) {
  std::vector<Eigen::Vector3d> pts;
  static const int d6[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (int v : voxels) {
    const Eigen::Vector3i c = g.Cell(v);
    bool border = false;
    for (const auto& d : d6) {
      const int i = c.x() + d[0], j = c.y() + d[1], k = c.z() + d[2];
      if (!g.Inside(i, j, k) || !member(g.Index(i, j, k))) border = true;
    }
    if (!border) continue;
    if (g.state[v] == kSurface) {
      const auto& s = g.samples[v];
      if (all_samples) pts.insert(pts.end(), s.begin(), s.end());
      else if (!s.empty()) pts.push_back(s.front());
    } else {
      const Eigen::Vector3d o = g.origin + g.h * c.cast<double>();
      for (int q = 0; q < 8; ++q)
        if (all_samples || q == 0 || q == 7)
          pts.push_back(o + g.h * Eigen::Vector3d(q & 1, (q >> 1) & 1, (q >> 2) & 1));
    }
  }
  return pts;
}

double VoxelVolume(const Grid& g, const std::vector<int>& voxels) {
  double n = 0;
  for (int v : voxels) n += g.state[v] == kInterior ? 1.0 : 0.5;
  return n * g.h * g.h * g.h;
}

// Connected pieces (26-neighbourhood) of the voxels for which `member` holds.
template <class Member>
std::vector<std::vector<int>> Components(const Grid& g, const std::vector<int>& voxels, Member member,
                                         std::vector<int>& mark, int& stamp) {
  std::vector<std::vector<int>> out;
  ++stamp;
  for (int seed : voxels) {
    if (!member(seed) || mark[seed] == stamp) continue;
    std::vector<int> comp;
    std::deque<int> queue{seed};
    mark[seed] = stamp;
    while (!queue.empty()) {
      const int v = queue.front();
      queue.pop_front();
      comp.push_back(v);
      const Eigen::Vector3i c = g.Cell(v);
      for (int dk = -1; dk <= 1; ++dk)
        for (int dj = -1; dj <= 1; ++dj)
          for (int di = -1; di <= 1; ++di) {
            const int i = c.x() + di, j = c.y() + dj, k = c.z() + dk;
            if (!g.Inside(i, j, k)) continue;
            const int w = g.Index(i, j, k);
            if (mark[w] == stamp || !member(w)) continue;
            mark[w] = stamp;
            queue.push_back(w);
          }
    }
    out.push_back(std::move(comp));
  }
  return out;
}

}  // namespace

Decomposition DecomposeConvex(const std::vector<Eigen::Vector3d>& vertices,
                              const std::vector<std::array<int, 3>>& triangles, const DecompositionParams& p) {
  if (vertices.empty() || triangles.empty()) throw InputError("convex decomposition: the mesh has no triangles");
  PB_CHECK(p.voxels >= 4 && p.max_parts >= 1, "convex decomposition: voxels " << p.voxels << ", max_parts " << p.max_parts);
  Eigen::Vector3d lo = vertices[0], hi = vertices[0];
  for (const auto& v : vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  Grid g;
  g.h = (hi - lo).maxCoeff() / p.voxels;
  PB_CHECK(g.h > 0, "convex decomposition: the mesh has no extent");
  g.origin = lo - Eigen::Vector3d::Constant(g.h);
  g.nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / g.h)) + 3;
  g.ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / g.h)) + 3;
  g.nz = static_cast<int>(std::ceil((hi.z() - lo.z()) / g.h)) + 3;
  const int n = g.nx * g.ny * g.nz;
  g.state.assign(n, kEmpty);
  g.samples.assign(n, {});

  // 1. Surface voxels from points sampled on the triangles, at most half a voxel apart.
  auto add_sample = [&](const Eigen::Vector3d& q) {
    const Eigen::Vector3d c = (q - g.origin) / g.h;
    const int i = std::clamp(static_cast<int>(c.x()), 0, g.nx - 1), j = std::clamp(static_cast<int>(c.y()), 0, g.ny - 1),
              k = std::clamp(static_cast<int>(c.z()), 0, g.nz - 1);
    const int v = g.Index(i, j, k);
    g.state[v] = kSurface;
    if (static_cast<int>(g.samples[v].size()) < kMaxSamples) g.samples[v].push_back(q);
  };
  for (const auto& t : triangles) {
    const Eigen::Vector3d a = vertices[t[0]], b = vertices[t[1]], c = vertices[t[2]];
    const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    const int steps = std::max(1, static_cast<int>(std::ceil(longest / (g.h / 2))));
    for (int i = 0; i <= steps; ++i)
      for (int j = 0; i + j <= steps; ++j)
        add_sample(a + (b - a) * (double(i) / steps) + (c - a) * (double(j) / steps));
  }
  // 2. The outside by a flood fill from the padded corner; what it does not reach is inside.
  {
    std::deque<int> queue{0};
    g.state[0] = kExterior;
    while (!queue.empty()) {
      const Eigen::Vector3i c = g.Cell(queue.front());
      queue.pop_front();
      static const int d6[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
      for (const auto& d : d6) {
        const int i = c.x() + d[0], j = c.y() + d[1], k = c.z() + d[2];
        if (!g.Inside(i, j, k)) continue;
        const int w = g.Index(i, j, k);
        if (g.state[w] != kEmpty) continue;
        g.state[w] = kExterior;
        queue.push_back(w);
      }
    }
  }
  Decomposition out;
  std::vector<int> solid;
  for (int v = 0; v < n; ++v) {
    if (g.state[v] == kEmpty) g.state[v] = kInterior, out.closed = true;
    if (g.state[v] == kSurface || g.state[v] == kInterior) solid.push_back(v);
  }
  out.voxel_volume = VoxelVolume(g, solid);
  out.hull_volume = ConvexHullVolume(vertices);

  // 3. Split the part with the largest excess volume until all are convex enough.
  std::vector<int> label(n, -1), mark(n, 0);
  int stamp = 0;
  std::vector<Part> parts;
  auto add_part = [&](std::vector<int> voxels) {
    Part part;
    part.voxels = std::move(voxels);
    const int id = static_cast<int>(parts.size());
    for (int v : part.voxels) label[v] = id;
    part.volume = VoxelVolume(g, part.voxels);
    part.hull_volume = ConvexHullVolume(HullPoints(g, part.voxels, [&](int w) { return label[w] == id; }, false));
    part.final = part.hull_volume <= 0;
    parts.push_back(std::move(part));
  };
  for (auto& comp : Components(g, solid, [&](int w) { return g.state[w] == kSurface || g.state[w] == kInterior; }, mark, stamp))
    add_part(std::move(comp));
  while (static_cast<int>(parts.size()) < p.max_parts) {
    int worst = -1;
    for (int i = 0; i < static_cast<int>(parts.size()); ++i)
      if (!parts[i].final && parts[i].Concavity() > p.max_concavity &&
          (worst < 0 || parts[i].Excess() > parts[worst].Excess()))
        worst = i;
    if (worst < 0) break;
    Part& part = parts[worst];
    Eigen::Vector3i cmin = Eigen::Vector3i::Constant(1 << 30), cmax = -cmin;
    for (int v : part.voxels) cmin = cmin.cwiseMin(g.Cell(v)), cmax = cmax.cwiseMax(g.Cell(v));
    // Candidate planes: five positions along each axis between voxel layers.
    double best_cost = std::numeric_limits<double>::infinity();
    int best_axis = -1, best_cut = 0;
    for (int axis = 0; axis < 3; ++axis) {
      const int span = cmax[axis] - cmin[axis] + 1;
      if (span < 2) continue;
      for (int q = 1; q <= 5; ++q) {
        const int cut = cmin[axis] + std::max(1, std::min(span - 1, static_cast<int>(std::lround(span * q / 6.0))));
        std::vector<int> a, b;
        for (int v : part.voxels) (g.Cell(v)[axis] < cut ? a : b).push_back(v);
        if (a.empty() || b.empty()) continue;
        auto side = [&](int w, bool first) { return label[w] == worst && (g.Cell(w)[axis] < cut) == first; };
        const double ha = ConvexHullVolume(HullPoints(g, a, [&](int w) { return side(w, true); }, false));
        const double hb = ConvexHullVolume(HullPoints(g, b, [&](int w) { return side(w, false); }, false));
        const double cost = std::max(0.0, ha - VoxelVolume(g, a)) + std::max(0.0, hb - VoxelVolume(g, b));
        if (cost < best_cost) best_cost = cost, best_axis = axis, best_cut = cut;
      }
    }
    if (best_axis < 0 || best_cost >= part.Excess()) {
      part.final = true;  // too thin to cut, or no cut helps
      continue;
    }
    const int old = worst;
    const std::vector<int> voxels = part.voxels;
    std::vector<std::vector<int>> pieces;
    for (bool first : {true, false}) {
      auto member = [&](int w) { return label[w] == old && (g.Cell(w)[best_axis] < best_cut) == first; };
      for (auto& comp : Components(g, voxels, member, mark, stamp)) pieces.push_back(std::move(comp));
    }
    // The first piece takes the old part's place, the rest are appended.
    for (int v : voxels) label[v] = -1;
    std::vector<Part> keep;
    parts[old].voxels.clear();
    for (std::size_t i = 0; i < pieces.size(); ++i) {
      if (i == 0) {
        for (int v : pieces[0]) label[v] = old;
        parts[old].voxels = pieces[0];
        parts[old].volume = VoxelVolume(g, pieces[0]);
        parts[old].hull_volume =
            ConvexHullVolume(HullPoints(g, pieces[0], [&](int w) { return label[w] == old; }, false));
        parts[old].final = parts[old].hull_volume <= 0;
      } else {
        add_part(std::move(pieces[i]));
      }
    }
  }

  // 4. The hulls of the parts from their surface samples and interior corners.
  for (int id = 0; id < static_cast<int>(parts.size()); ++id) {
    const Part& part = parts[id];
    if (part.volume < p.min_part_fraction * out.voxel_volume) continue;
    ConvexHull hull = ComputeConvexHull(HullPoints(g, part.voxels, [&](int w) { return label[w] == id; }, true));
    if (!hull.ok()) continue;
    out.worst_concavity = std::max(out.worst_concavity, std::max(0.0, 1 - part.volume / hull.volume));
    out.parts.push_back(std::move(hull));
  }
  if (out.parts.empty()) throw InputError("convex decomposition: no part with volume (is the mesh flat?)");
  return out;
}

}  // namespace pb
