// The known cell geometry of a simulated scene, for the collision check of
// pipeline/cell_collision.h: the static world geoms the robot can touch (rack boards, pedestal,
// floor), read from the compiled model and expressed in the robot base frame B. Only the
// simulator builds it this way; a real cell loads the same CellGeometry from its configuration.
#pragma once

#include "pipeline/robot/cell_collision.h"
#include "sim/scene.h"

namespace pb {

// Every geom welded to the world that is not part of the robot and that the robot's collision
// geoms can touch under MuJoCo's contype/conaffinity rule (so never the objects, which move,
// nor the bin's hidden floor plane, which only objects touch). Boxes stay boxes; cylinders,
// spheres, capsules, ellipsoids and meshes become their bounding boxes (conservative); the
// horizontal planes give floor_z (the highest one). Throws InputError on a static geom it
// cannot represent (a tilted plane, a height field).
CellGeometry CellGeometryFromScene(const SimScene& scene);

}  // namespace pb
