#include "sim/cell_geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "pipeline/core/check.h"

namespace pb {

CellGeometry CellGeometryFromScene(const SimScene& scene) {
  const mjModel* m = scene.model();
  const int base = mj_name2id(m, mjOBJ_BODY, "ur10_base");
  PB_CHECK(base >= 0, "the scene has no body ur10_base");
  const int robot_root = m->body_rootid[base];
  PB_CHECK(robot_root != 0, "ur10_base is the world body");

  // Contact bits the robot's geoms carry (MuJoCo: contact iff (contype_a & conaffinity_b) ||
  // (contype_b & conaffinity_a)).
  int robot_contype = 0, robot_conaffinity = 0;
  for (int g = 0; g < m->ngeom; ++g)
    if (m->body_rootid[m->geom_bodyid[g]] == robot_root)
      robot_contype |= m->geom_contype[g], robot_conaffinity |= m->geom_conaffinity[g];

  // World poses of the static geoms: the kinematics at qpos0 (they do not depend on qpos).
  std::unique_ptr<mjData, void (*)(mjData*)> d(mj_makeData(m), mj_deleteData);
  PB_CHECK(d, "mj_makeData failed");
  mj_kinematics(m, d.get());

  const Eigen::Isometry3d X_BW = scene.X_WB().inverse();
  CellGeometry cell;
  for (int g = 0; g < m->ngeom; ++g) {
    const int b = m->geom_bodyid[g];
    if (m->body_weldid[b] != 0 || m->body_rootid[b] == robot_root) continue;
    if (!(m->geom_contype[g] & robot_conaffinity) && !(m->geom_conaffinity[g] & robot_contype))
      continue;
    const char* raw = m->names + m->name_geomadr[g];
    const std::string name = *raw ? std::string(raw) : "geom" + std::to_string(g);
    Eigen::Isometry3d X_WG = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r) {
      X_WG.translation()[r] = d->geom_xpos[3 * g + r];
      for (int c = 0; c < 3; ++c) X_WG.linear()(r, c) = d->geom_xmat[9 * g + 3 * r + c];
    }
    const Eigen::Isometry3d X_BG = X_BW * X_WG;
    const mjtNum* size = m->geom_size + 3 * g;
    CellBox box;
    box.name = name;
    box.X_BO = X_BG;
    switch (m->geom_type[g]) {
      case mjGEOM_PLANE: {
        const Eigen::Vector3d n_B = X_BG.linear().col(2);
        if (n_B.z() < 1 - 1e-9)
          throw InputError(scene.scenario().file.string() + ": static plane '" + name +
                           "' is not horizontal in the robot base frame; the cell collision "
                           "check only knows a floor plane");
        cell.floor_z = std::max(cell.floor_z, X_BG.translation().z());
        continue;
      }
      case mjGEOM_BOX:
      case mjGEOM_ELLIPSOID:
        box.half_extents = {size[0], size[1], size[2]};
        break;
      case mjGEOM_SPHERE:
        box.half_extents = Eigen::Vector3d::Constant(size[0]);
        break;
      case mjGEOM_CYLINDER:
        box.half_extents = {size[0], size[0], size[1]};
        break;
      case mjGEOM_CAPSULE:
        box.half_extents = {size[0], size[0], size[1] + size[0]};
        break;
      case mjGEOM_MESH: {
        // Vertices are in the geom frame; their axis-aligned box there.
        const int mesh = m->geom_dataid[g];
        Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
        Eigen::Vector3d hi = -lo;
        for (int v = 0; v < m->mesh_vertnum[mesh]; ++v) {
          const float* p = m->mesh_vert + 3 * (m->mesh_vertadr[mesh] + v);
          const Eigen::Vector3d pv(p[0], p[1], p[2]);
          lo = lo.cwiseMin(pv), hi = hi.cwiseMax(pv);
        }
        PB_CHECK(m->mesh_vertnum[mesh] > 0, "mesh geom '" << name << "' has no vertices");
        box.half_extents = (hi - lo) / 2;
        box.X_BO = X_BG * Eigen::Translation3d((hi + lo) / 2);
        break;
      }
      default:
        throw InputError(scene.scenario().file.string() + ": static geom '" + name +
                         "' (MuJoCo geom type " + std::to_string(m->geom_type[g]) +
                         ") cannot be represented in the cell collision geometry");
    }
    cell.boxes.push_back(std::move(box));
  }
  return cell;
}

}  // namespace pb
