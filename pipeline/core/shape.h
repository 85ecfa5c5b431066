// The shape of an object: what a scenario says it is (box, cylinder, sphere or a mesh) and what
// perception makes of it (a primitive, or unknown). One enum for both, so that a true and a
// detected shape compare directly.
#pragma once

#include <array>
#include <string>
#include <utility>

namespace pb {

enum class Shape { kUnknown, kBox, kCylinder, kSphere, kMesh };

inline std::string ToString(Shape shape) {
  switch (shape) {
    case Shape::kUnknown: return "unknown";
    case Shape::kBox: return "box";
    case Shape::kCylinder: return "cylinder";
    case Shape::kSphere: return "sphere";
    case Shape::kMesh: return "mesh";
  }
  return "unknown";
}

// The names a config file uses for an object's shape (unknown is not one of them).
inline constexpr std::array<std::pair<const char*, Shape>, 4> ConfigEnumNames(Shape) {
  return {{{"box", Shape::kBox}, {"cylinder", Shape::kCylinder}, {"sphere", Shape::kSphere},
           {"mesh", Shape::kMesh}}};
}

// The shape named `name` ("unknown" for anything else).
inline Shape ShapeFromString(const std::string& name) {
  for (const auto& [n, s] : ConfigEnumNames(Shape{}))
    if (name == n) return s;
  return Shape::kUnknown;
}

}  // namespace pb
