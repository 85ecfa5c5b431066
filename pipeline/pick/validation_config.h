// The `validation:` section of a cell file: what `pickbench validate` checks a cell against
// before the real arm moves (pipeline/validation/) - the test objects and their poses, the
// grid over the bin floor, and the thresholds of the go/no-go table. Units: m, rad.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/core/config.h"
#include "pipeline/core/shape.h"

namespace pb {

// A primitive test object: placed on the bin floor at every grid point and heading, in each
// of its poses (standing: object z up; lying: object z horizontal, along the bin's y axis at
// heading 0).
struct ValidationObject {
  std::string name;
  Shape shape = Shape::kBox;
  Eigen::Vector3d size{0.06, 0.06, 0.10};  // box: full extents x, y, z (m)
  double radius = 0.03;                    // cylinder, sphere (m)
  double height = 0.10;                    // cylinder length along its axis (m)
  double mass = 0.2;                       // kg (the simulated picks)
  std::vector<std::string> poses{"standing", "lying"};

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("name", name);
    v("shape", shape);
    v("size", size, Between(0.005, 1.0));
    v("radius", radius, Between(0.003, 0.5));
    v("height", height, Between(0.005, 1.0));
    v("mass", mass, Between(0.001, 10.0));
    v("poses", poses, Count{1, 2});
  }
  void Validate(const ConfigCheck& c) const {
    c.Require(!name.empty(), "name", "every test object needs a name");
    c.Require(shape == Shape::kBox || shape == Shape::kCylinder || shape == Shape::kSphere, "shape",
              "test objects are primitives: box, cylinder or sphere");
    for (const auto& p : poses)
      c.Require(p == "standing" || p == "lying", "poses", "each pose is standing or lying, got '" + p + "'");
    c.Require(!(shape == Shape::kSphere && poses.size() > 1), "poses", "a sphere has one pose (standing)");
  }
};

inline std::vector<ValidationObject> DefaultValidationObjects() {
  ValidationObject box;
  box.name = "box";
  ValidationObject can;
  can.name = "cylinder";
  can.shape = Shape::kCylinder;
  ValidationObject ball;
  ball.name = "sphere";
  ball.shape = Shape::kSphere;
  ball.radius = 0.035;
  ball.mass = 0.15;
  ball.poses = {"standing"};
  return {box, can, ball};
}

struct ValidationConfig {
  std::vector<ValidationObject> objects = DefaultValidationObjects();
  double grid_step = 0.05;   // m, between grid points over the bin floor
  int headings = 2;          // headings per grid point, evenly over [0, pi) (a sphere: 1)
  int sim_stride = 3;        // a simulated pick at every sim_stride-th grid point (heading 0); 0: none
  // Oracle handles tried per sample, best first, and IK branches of each staging pose: fewer
  // than the pick cycle's (pick.max_handles, pick.max_branches) so that a map takes seconds;
  // the map can then only call a sample unreachable that the pick cycle would reach, never
  // the other way round (the simulated picks measure how often).
  int max_handles = 16;
  int max_branches = 2;
  // Go/no-go thresholds.
  double min_pickable = 0.5;           // fraction of the floor pickable, per object pose
  double min_sim_agreement = 0.8;      // simulated picks that succeed where the map says feasible
  double max_depth_residual = 0.01;    // m, median |recorded - rendered| on the rack and bin surfaces
  double max_mount_error = 0.01;       // m, estimated camera mount (or base) translation error
  double max_mount_rotation = 0.0175;  // rad (1 deg), estimated rotation error
  std::filesystem::path suite;         // the cell's own suite for the pipeline's thresholds; "" none

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("objects", objects, Count{1, 32});
    v("grid_step", grid_step, Between(0.005, 0.2));
    v("headings", headings, Between(1, 36));
    v("sim_stride", sim_stride, Between(0, 100));
    v("max_handles", max_handles, Between(1, 10000));
    v("max_branches", max_branches, Between(1, 8));
    v("min_pickable", min_pickable, Between(0.0, 1.0));
    v("min_sim_agreement", min_sim_agreement, Between(0.0, 1.0));
    v("max_depth_residual", max_depth_residual, Above(0.0));
    v("max_mount_error", max_mount_error, Above(0.0));
    v("max_mount_rotation", max_mount_rotation, Above(0.0));
    v("suite", suite);
  }
};

}  // namespace pb
