#include "pipeline/pick/scene_obstacles.h"

#include <fcl/fcl.h>
#include <fcl/geometry/octree/octree.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>

#include "pipeline/core/check.h"

namespace pb {

namespace {

using Fcl = fcl::CollisionGeometry<double>;

// A part grown by `margin` (shrunk when negative, never below a tenth of a millimetre) as an
// FCL shape and its pose in B.
struct FclPart {
  std::shared_ptr<Fcl> geometry;
  Eigen::Isometry3d X_BP = Eigen::Isometry3d::Identity();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double radius = 0;  // bounding sphere, grown
};

Eigen::Isometry3d AxisPose(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = 0.5 * (p0 + p1);
  const Eigen::Vector3d d = p1 - p0;
  if (d.norm() > 1e-12)
    X.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d.normalized()).toRotationMatrix();
  return X;
}

FclPart MakeFclPart(const CollisionPrimitive& g, double margin) {
  constexpr double kMin = 1e-4;
  FclPart p;
  switch (g.shape) {
    case CollisionShape::kCapsule: {
      const double len = (g.p1 - g.p0).norm();
      p.geometry = std::make_shared<fcl::Capsuled>(std::max(kMin, g.radius + margin), std::max(kMin, len));
      p.X_BP = AxisPose(g.p0, g.p1);
      break;
    }
    case CollisionShape::kCylinder: {
      const double len = (g.p1 - g.p0).norm();
      p.geometry = std::make_shared<fcl::Cylinderd>(std::max(kMin, g.radius + margin), std::max(kMin, len + 2 * margin));
      p.X_BP = AxisPose(g.p0, g.p1);
      break;
    }
    case CollisionShape::kBox: {
      const Eigen::Vector3d full = (2.0 * (g.half_extents.array() + margin)).max(kMin).matrix();
      p.geometry = std::make_shared<fcl::Boxd>(full.x(), full.y(), full.z());
      p.X_BP = g.X_AP;
      break;
    }
  }
  p.centre = g.BoundingCentre();
  p.radius = g.BoundingRadius() + std::max(0.0, margin);
  return p;
}

// A known object as an FCL shape in its frame O (a mesh as the box of its hull points).
struct FclObject {
  std::string name;
  std::shared_ptr<Fcl> geometry;
  Eigen::Isometry3d X_BG = Eigen::Isometry3d::Identity();  // shape centre in B
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double radius = 0;
};

FclObject MakeFclObject(const TrueObject& o) {
  FclObject f;
  f.name = o.name;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  switch (o.shape) {
    case Shape::kSphere:
      f.geometry = std::make_shared<fcl::Sphered>(o.radius);
      f.radius = o.radius;
      break;
    case Shape::kCylinder:
      f.geometry = std::make_shared<fcl::Cylinderd>(o.radius, o.height);
      f.radius = std::hypot(o.radius, o.height / 2);
      break;
    case Shape::kBox:
      f.geometry = std::make_shared<fcl::Boxd>(o.size.x(), o.size.y(), o.size.z());
      f.radius = 0.5 * o.size.norm();
      break;
    case Shape::kMesh:
    case Shape::kUnknown: {
      // The box of the hull points (a concave mesh is covered, not matched).
      Eigen::Vector3d lo = -0.5 * o.size, hi = 0.5 * o.size;
      if (o.surface_points && !o.surface_points->empty()) {
        lo = hi = o.surface_points->front();
        for (const auto& p : *o.surface_points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
      }
      offset = 0.5 * (lo + hi);
      const Eigen::Vector3d full = (hi - lo).cwiseMax(1e-4);
      f.geometry = std::make_shared<fcl::Boxd>(full.x(), full.y(), full.z());
      f.radius = 0.5 * full.norm();
      break;
    }
  }
  f.X_BG = o.X_BO * Eigen::Translation3d(offset);
  f.centre = f.X_BG.translation();
  return f;
}

unsigned long long PackKey(const octomap::OcTreeKey& k) {
  return static_cast<unsigned long long>(k[0]) | (static_cast<unsigned long long>(k[1]) << 16) |
         (static_cast<unsigned long long>(k[2]) << 32);
}

octomap::OcTreeKey UnpackKey(unsigned long long v) {
  return octomap::OcTreeKey(static_cast<octomap::key_type>(v & 0xffff), static_cast<octomap::key_type>((v >> 16) & 0xffff),
                            static_cast<octomap::key_type>((v >> 32) & 0xffff));
}

constexpr float kFreeLogOdds = -2.0f;

}  // namespace

bool OrientedBox::Contains(const Eigen::Vector3d& p_B, double tol) const {
  const Eigen::Vector3d p = X_BO.inverse() * p_B;
  return (p.cwiseAbs().array() <= half.array() + tol).all();
}

struct SceneObstacles::Impl {
  std::shared_ptr<octomap::OcTree> tree;  // nullptr: no map
  std::shared_ptr<fcl::OcTreed> fcl_tree;
  Eigen::Vector3d map_lo = Eigen::Vector3d::Zero(), map_hi = Eigen::Vector3d::Zero();  // occupied bbx
  int occupied = 0;
  double resolution = 0;
  std::vector<TrueObject> known;
  std::vector<FclObject> known_fcl;
};

SceneObstacles::SceneObstacles() : impl_(std::make_unique<Impl>()) {}
SceneObstacles::~SceneObstacles() = default;
SceneObstacles::SceneObstacles(SceneObstacles&&) noexcept = default;
SceneObstacles& SceneObstacles::operator=(SceneObstacles&&) noexcept = default;

SceneObstacles SceneObstacles::FromFrame(const RgbdFrame& frame, const PickCell& cell, const SceneMapConfig& cfg) {
  PB_CHECK(cfg.resolution > 0 && cfg.stride >= 1 && cfg.board_clearance >= 0,
           "SceneMapConfig: resolution " << cfg.resolution << ", stride " << cfg.stride << ", board_clearance "
                                         << cfg.board_clearance);
  const CameraIntrinsics& k = frame.intrinsics;
  if (frame.depth.type() != CV_32FC1 || frame.depth.cols != k.width || frame.depth.rows != k.height)
    throw InputError("scene map: frame '" + frame.camera_name + "': depth must be CV_32FC1 of the intrinsics' size");
  SceneObstacles s;
  Impl& m = *s.impl_;
  m.resolution = cfg.resolution;
  m.tree = std::make_shared<octomap::OcTree>(cfg.resolution);
  const Eigen::Isometry3d X_NC = cell.X_BN.inverse() * frame.X_BC;
  const Eigen::Vector3d& in = cell.bin_interior;
  const double bc = cfg.board_clearance;
  for (int v = 0; v < k.height; v += cfg.stride) {
    const float* row = frame.depth.ptr<float>(v);
    for (int u = 0; u < k.width; u += cfg.stride) {
      const double z = row[u];
      if (!(z > 0) || !std::isfinite(z)) continue;
      const Eigen::Vector3d p_C((u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z);
      const Eigen::Vector3d p_N = X_NC * p_C;
      if (std::abs(p_N.x()) > in.x() / 2 - bc || std::abs(p_N.y()) > in.y() / 2 - bc || p_N.z() < bc ||
          p_N.z() > in.z() - bc)
        continue;
      const Eigen::Vector3d p_B = cell.X_BN * p_N;
      m.tree->updateNode(octomap::point3d(p_B.x(), p_B.y(), p_B.z()), true, /*lazy_eval=*/true);
    }
  }
  m.tree->updateInnerOccupancy();
  bool first = true;
  for (auto it = m.tree->begin_leafs(); it != m.tree->end_leafs(); ++it) {
    if (!m.tree->isNodeOccupied(*it)) continue;
    ++m.occupied;
    const Eigen::Vector3d c(it.getX(), it.getY(), it.getZ());
    const double h = it.getSize() / 2;
    if (first) m.map_lo = c.array() - h, m.map_hi = c.array() + h, first = false;
    m.map_lo = m.map_lo.cwiseMin((c.array() - h).matrix());
    m.map_hi = m.map_hi.cwiseMax((c.array() + h).matrix());
  }
  if (m.occupied > 0) m.fcl_tree = std::make_shared<fcl::OcTreed>(std::static_pointer_cast<const octomap::OcTree>(m.tree));
  else m.tree.reset();
  return s;
}

void SceneObstacles::SetKnownObjects(std::vector<TrueObject> objects) {
  impl_->known = std::move(objects);
  impl_->known_fcl.clear();
  for (const TrueObject& o : impl_->known) impl_->known_fcl.push_back(MakeFclObject(o));
}

const std::vector<TrueObject>& SceneObstacles::known_objects() const { return impl_->known; }
int SceneObstacles::occupied_voxels() const { return impl_->occupied; }
double SceneObstacles::resolution() const { return impl_->resolution; }

std::vector<Eigen::Vector3d> SceneObstacles::OccupiedCentres() const {
  std::vector<Eigen::Vector3d> out;
  if (!impl_->tree) return out;
  for (auto it = impl_->tree->begin_leafs(); it != impl_->tree->end_leafs(); ++it)
    if (impl_->tree->isNodeOccupied(*it)) out.emplace_back(it.getX(), it.getY(), it.getZ());
  return out;
}

SceneObstacles::TargetExclusion::TargetExclusion(SceneObstacles& scene, const std::vector<OrientedBox>& regions,
                                                 std::string target, bool drop_known_target)
    : scene_(scene) {
  PB_CHECK(scene_.excluded_known_.empty() && !scene_.exclusion_live_,
           "scene obstacles: target exclusions must not overlap");
  scene_.exclusion_live_ = true;
  if (drop_known_target) scene_.excluded_known_.push_back(std::move(target));
  octomap::OcTree* tree = scene_.impl_->tree.get();
  if (!tree) return;
  for (const OrientedBox& region : regions) {
    // The region's box in B.
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner((c & 1 ? 1 : -1) * region.half.x(), (c & 2 ? 1 : -1) * region.half.y(),
                                   (c & 4 ? 1 : -1) * region.half.z());
      const Eigen::Vector3d p = region.X_BO * corner;
      lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    }
    for (auto it = tree->begin_leafs_bbx(octomap::point3d(lo.x(), lo.y(), lo.z()), octomap::point3d(hi.x(), hi.y(), hi.z()));
         it != tree->end_leafs_bbx(); ++it) {
      if (!tree->isNodeOccupied(*it)) continue;
      if (!region.Contains(Eigen::Vector3d(it.getX(), it.getY(), it.getZ()))) continue;
      saved_.emplace_back(PackKey(it.getKey()), it->getLogOdds());
      // Inner nodes keep their (now too high) occupancy: FCL then descends into them and
      // finds the free leaf, which is slower but right.
      it->setLogOdds(kFreeLogOdds);
    }
  }
}

SceneObstacles::TargetExclusion::~TargetExclusion() {
  scene_.excluded_known_.clear();
  scene_.exclusion_live_ = false;
  octomap::OcTree* tree = scene_.impl_->tree.get();
  if (!tree) return;
  for (const auto& [key, value] : saved_)
    if (octomap::OcTreeNode* n = tree->search(UnpackKey(key))) n->setLogOdds(value);
}

namespace {

bool Skipped(const std::string& name, const std::vector<std::string>& a, const std::vector<std::string>& b) {
  return std::find(a.begin(), a.end(), name) != a.end() || std::find(b.begin(), b.end(), name) != b.end();
}

// The sphere (centre c, radius r) reaches the box [lo, hi] grown by `grow`.
bool SphereNearBox(const Eigen::Vector3d& c, double r, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double grow) {
  const Eigen::Vector3d d = (lo.array() - c.array()).max(0.0).max(c.array() - hi.array()).matrix();
  return d.norm() <= r + grow;
}

}  // namespace

SceneHit SceneObstacles::Check(const std::vector<PlacedPart>& parts, double margin,
                               const std::vector<std::string>& skip_known) const {
  SceneHit hit;
  const Impl& m = *impl_;
  fcl::CollisionRequestd request;
  for (const PlacedPart& part : parts) {
    const FclPart p = MakeFclPart(part.geometry, margin);
    auto check = [&](const std::shared_ptr<Fcl>& other, const Eigen::Isometry3d& X_BO, const std::string& name) {
      fcl::CollisionObjectd a(p.geometry, p.X_BP), b(other, X_BO);
      fcl::CollisionResultd result;
      fcl::collide(&a, &b, request, result);
      if (!result.isCollision()) return false;
      hit.collides = true;
      hit.part = part.name;
      hit.obstacle = name;
      return true;
    };
    if (m.fcl_tree && SphereNearBox(p.centre, p.radius, m.map_lo, m.map_hi, 0.0) &&
        check(m.fcl_tree, Eigen::Isometry3d::Identity(), "observed scene"))
      return hit;
    for (const FclObject& o : m.known_fcl) {
      if (Skipped(o.name, skip_known, excluded_known_)) continue;
      if ((p.centre - o.centre).norm() > p.radius + o.radius) continue;
      if (check(o.geometry, o.X_BG, o.name)) return hit;
    }
  }
  return hit;
}

double SceneObstacles::Clearance(const std::vector<PlacedPart>& parts, double cap,
                                 const std::vector<std::string>& skip_known) const {
  const Impl& m = *impl_;
  double best = cap;
  fcl::DistanceRequestd request;
  for (const PlacedPart& part : parts) {
    const FclPart p = MakeFclPart(part.geometry, 0.0);
    auto distance = [&](const std::shared_ptr<Fcl>& other, const Eigen::Isometry3d& X_BO) {
      fcl::CollisionObjectd a(p.geometry, p.X_BP), b(other, X_BO);
      fcl::DistanceResultd result;
      result.min_distance = best;
      fcl::distance(&a, &b, request, result);
      best = std::clamp(result.min_distance, 0.0, best);
    };
    if (m.fcl_tree && SphereNearBox(p.centre, p.radius, m.map_lo, m.map_hi, best)) distance(m.fcl_tree, Eigen::Isometry3d::Identity());
    for (const FclObject& o : m.known_fcl) {
      if (Skipped(o.name, skip_known, excluded_known_)) continue;
      if ((p.centre - o.centre).norm() > p.radius + o.radius + best) continue;
      distance(o.geometry, o.X_BG);
    }
    if (best <= 0) return 0;
  }
  return best;
}

std::vector<PlacedPart> PlaceRobot(const RobotCollisionModel& robot, const Ur10Joints& q, double opening) {
  const std::vector<CollisionPrimitive> placed = robot.PlaceParts(q, opening);
  std::vector<PlacedPart> out;
  out.reserve(placed.size());
  for (std::size_t i = 0; i < placed.size(); ++i) out.push_back({robot.parts[i].name, placed[i]});
  return out;
}

}  // namespace pb
