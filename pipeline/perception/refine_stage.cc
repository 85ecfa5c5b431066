#include "pipeline/perception/refine_stage.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include <opencv2/imgproc.hpp>

#include "pipeline/core/check.h"
#include "pipeline/perception/planner_support.h"

namespace pb {

namespace {


struct CellKey {
  long x, y, z;
  bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct CellHash {
  std::size_t operator()(const CellKey& k) const {
    return static_cast<std::size_t>(k.x * 73856093L ^ k.y * 19349663L ^ k.z * 83492791L);
  }
};
CellKey Cell(const Eigen::Vector3d& p, double size) {
  return {static_cast<long>(std::floor(p.x() / size)), static_cast<long>(std::floor(p.y() / size)),
          static_cast<long>(std::floor(p.z() / size))};
}

}  // namespace

void ValidateParams(const RefineParams& p) {
  PB_CHECK(p.alpha >= 0.0 && p.alpha <= 1.0, "RefineParams.alpha = " << p.alpha << " (need [0, 1])");
  const PromptRegionParams& r = p.region;
  PB_CHECK(r.seed_search_px >= 0 && r.normal_step_px >= 1,
           "PromptRegionParams: seed_search_px " << r.seed_search_px << ", normal_step_px " << r.normal_step_px);
  PB_CHECK(r.crop_radius > 0.0 && r.min_points >= 20,
           "PromptRegionParams: crop_radius " << r.crop_radius << ", min_points " << r.min_points << " (need >= 20)");
  ValidateParams(r.hole_fill);
  ValidateParams(r.segmentation);
  PB_CHECK(p.voxel > 0.0 && p.density_radius > 0.0 && p.density_ratio >= 0.0,
           "RefineParams filters: voxel " << p.voxel << ", density radius " << p.density_radius << ", ratio "
                                          << p.density_ratio);
  PB_CHECK(p.max_normal_angle > 0.0 && p.max_normal_angle <= 3.1416,
           "RefineParams.max_normal_angle = " << p.max_normal_angle);
  PB_CHECK(p.max_prompts >= 1, "RefineParams.max_prompts = " << p.max_prompts);
  PB_CHECK(p.no_centroid_distance >= 0.0 && p.width_margin >= 0.0 && p.scene_stride >= 1,
           "RefineParams: no_centroid_distance " << p.no_centroid_distance << ", width_margin "
                                                 << p.width_margin << ", scene_stride " << p.scene_stride);
  ValidateParams(p.fit);
  ValidateParams(p.clearance);
}

RefineRegion GrowPromptRegion(const RgbdFrame& frame, int u0, int v0, const RefineParams& P) {
  ValidateParams(P);
  const PromptRegionParams& R = P.region;
  RefineRegion out;
  const int W = frame.depth.cols, H = frame.depth.rows;
  if (u0 < 0 || v0 < 0 || u0 >= W || v0 >= H) {
    std::ostringstream os;
    os << "the prompt pixel (" << u0 << ", " << v0 << ") lies outside the " << W << "x" << H << " image";
    out.reason = os.str();
    return out;
  }
  // The nearest pixel with depth, within seed_search_px.
  int su = -1, sv = -1;
  for (int r = 0; r <= R.seed_search_px && su < 0; ++r)
    for (int dv = -r; dv <= r && su < 0; ++dv)
      for (int du = -r; du <= r; ++du) {
        if (std::max(std::abs(du), std::abs(dv)) != r) continue;
        const int u = u0 + du, v = v0 + dv;
        if (u < 0 || v < 0 || u >= W || v >= H || !ValidDepth(frame.depth.at<float>(v, u))) continue;
        su = u;
        sv = v;
        break;
      }
  if (su < 0) {
    out.reason = "no depth within " + std::to_string(R.seed_search_px) + " px of the prompt pixel";
    return out;
  }
  out.seed_pixel = sv * W + su;
  const CameraIntrinsics& k = frame.intrinsics;
  const float z_seed = frame.depth.at<float>(sv, su);
  // The window around the seed, segmented on colour and depth; the seed's segment.
  const int hu = static_cast<int>(std::ceil(R.crop_radius * k.fx / z_seed));
  const int hv = static_cast<int>(std::ceil(R.crop_radius * k.fy / z_seed));
  const cv::Rect win = cv::Rect(su - hu, sv - hv, 2 * hu + 1, 2 * hv + 1) & cv::Rect(0, 0, W, H);
  const DepthSegmentation seg = SegmentRgbdCrop(frame, win, R.hole_fill, R.segmentation);
  if (!seg.ok()) {
    out.reason = "prompt segmentation: " + seg.reason;
    return out;
  }
  const int seed_label = seg.labels.at<int>(sv - win.y, su - win.x);
  for (const DepthSegment& s : seg.segments)
    if (s.label == seed_label)
      for (int idx : s.pixels)
        if (ValidDepth(frame.depth.at<float>(idx / W, idx % W))) out.pixels.push_back(idx);
  auto normal = [&](int u, int v) { return PixelNormal(frame, u, v, R.normal_step_px); };
  if (static_cast<int>(out.pixels.size()) < R.min_points) {
    out.reason = "the prompt region has " + std::to_string(out.pixels.size()) + " px (need >= " +
                 std::to_string(R.min_points) + ")";
    return out;
  }
  // IV.C post-processing. Downsampling: the mean point and normal per voxel.
  struct Voxel {
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
    int count = 0, normals = 0;
  };
  std::unordered_map<CellKey, Voxel, CellHash> voxels;
  for (int idx : out.pixels) {
    const int u = idx % W, v = idx / W;
    const Eigen::Vector3d p = k.Backproject(u, v, frame.depth.at<float>(v, u));
    Voxel& vx = voxels[Cell(p, P.voxel)];
    vx.p += p;
    ++vx.count;
    const Eigen::Vector3d n = normal(u, v);
    if (n.allFinite()) {
      vx.n += n;
      ++vx.normals;
    }
  }
  std::vector<Eigen::Vector3d> pts, nrm;
  for (auto& [key, vx] : voxels) {
    if (vx.normals == 0 || !(vx.n.norm() > 1e-9)) continue;
    pts.push_back(vx.p / vx.count);
    nrm.push_back(vx.n.normalized());
  }
  // Outlier removal: points with a lower local density than the average (neighbour counts
  // within density_radius, from a hash grid of that cell size).
  std::unordered_map<CellKey, std::vector<int>, CellHash> grid;
  for (std::size_t i = 0; i < pts.size(); ++i) grid[Cell(pts[i], P.density_radius)].push_back(static_cast<int>(i));
  std::vector<int> density(pts.size(), 0);
  const double r2 = P.density_radius * P.density_radius;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const CellKey c = Cell(pts[i], P.density_radius);
    for (long dx = -1; dx <= 1; ++dx)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find({c.x + dx, c.y + dy, c.z + dz});
          if (it == grid.end()) continue;
          for (int j : it->second) density[i] += (pts[static_cast<std::size_t>(j)] - pts[i]).squaredNorm() <= r2;
        }
  }
  const double mean_density =
      pts.empty() ? 0.0 : std::accumulate(density.begin(), density.end(), 0.0) / static_cast<double>(pts.size());
  const double cos_view = std::cos(P.max_normal_angle);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (density[i] < P.density_ratio * mean_density) continue;
    // Normal filtering: keep surfaces that face the camera (normal near -z of C).
    if (-nrm[i].z() < cos_view) continue;
    out.points.push_back(pts[i]);
    out.normals.push_back(nrm[i]);
  }
  if (out.points.size() < 20) {
    out.reason = "post-processing left " + std::to_string(out.points.size()) + " point(s) of " +
                 std::to_string(pts.size()) + " voxels (need >= 20)";
    return out;
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : out.points) mean += p;
  out.match = MatchPrimitive(out.points, out.normals, mean.normalized(), P.fit);
  if (!out.match.ok()) out.reason = out.match.reason;
  return out;
}

std::vector<GraspHandle> RefineHandles(const RgbdFrame& frame, const std::vector<GraspHandle>& handles,
                                       const GripperSpec& g, const RefineParams& P, RefineDebug* debug) {
  ValidateParams(P);
  PB_CHECK(debug != nullptr, "RefineHandles: debug must not be null");
  const int n = static_cast<int>(handles.size());
  debug->regions.clear();
  debug->region_of.assign(static_cast<std::size_t>(n), -1);
  debug->q.assign(static_cast<std::size_t>(n), 0.0);
  debug->dist.assign(static_cast<std::size_t>(n), P.no_centroid_distance);
  debug->moved.assign(static_cast<std::size_t>(n), 0.0);
  if (n == 0) return {};
  const int W = frame.depth.cols, H = frame.depth.rows;
  const Eigen::Isometry3d X_CB = frame.X_BC.inverse();
  std::vector<int> label(static_cast<std::size_t>(W) * static_cast<std::size_t>(H), -1);
  // Step 1-3 per prompt.
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p_B = handles[static_cast<std::size_t>(i)].position();
    if (!p_B.allFinite()) continue;
    const Eigen::Vector3d p_C = X_CB * p_B;
    if (!(p_C.z() > 0.05)) continue;
    const Eigen::Vector2d px = frame.intrinsics.Project(p_C);
    const long u = std::lround(px.x()), v = std::lround(px.y());
    if (u < 0 || v < 0 || u >= W || v >= H) continue;
    const int at = label[static_cast<std::size_t>(v * W + u)];
    if (at >= 0) {
      debug->region_of[static_cast<std::size_t>(i)] = at;
      continue;
    }
    if (static_cast<int>(debug->regions.size()) >= P.max_prompts) continue;
    RefineRegion r = GrowPromptRegion(frame, static_cast<int>(u), static_cast<int>(v), P);
    const int id = static_cast<int>(debug->regions.size());
    for (int idx : r.pixels)
      if (label[static_cast<std::size_t>(idx)] < 0) label[static_cast<std::size_t>(idx)] = id;
    debug->region_of[static_cast<std::size_t>(i)] = id;
    debug->regions.push_back(std::move(r));
  }
  // Q normalised over the handles of this frame.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& h : handles)
    if (std::isfinite(h.score)) {
      lo = std::min(lo, h.score);
      hi = std::max(hi, h.score);
    }
  const SceneCloud scene = MakeSceneCloud(frame, P.scene_stride);
  const double max_span = g.max_opening - 2 * P.width_margin;
  struct Out {
    GraspHandle h;
    double score;
  };
  std::vector<Out> outs;
  for (int i = 0; i < n; ++i) {
    GraspHandle h = handles[static_cast<std::size_t>(i)];
    const double q = !std::isfinite(h.score) ? 0.0 : hi > lo ? (h.score - lo) / (hi - lo) : 1.0;
    debug->q[static_cast<std::size_t>(i)] = q;
    const int ri = debug->region_of[static_cast<std::size_t>(i)];
    double dist = P.no_centroid_distance;
    if (ri >= 0 && debug->regions[static_cast<std::size_t>(ri)].ok()) {
      const FittedPrimitive& prim = debug->regions[static_cast<std::size_t>(ri)].match.best;
      const Eigen::Vector3d c_B = frame.X_BC * prim.centroid;
      const double size = std::max(prim.Size(), 0.01);
      // Step 5: slide the pads along the tool's x axis (across the pads: along the object)
      // towards the centroid. Along the closing axis y the pads centre themselves on the
      // span the planner measured (and a one-sided view leaves the fitted centroid's depth
      // uncertain); along the approach the planner's insertion depth stays.
      const Eigen::Vector3d x = h.X_BT.linear().col(0), y = h.X_BT.linear().col(1);
      const Eigen::Vector3d delta = c_B - h.position();
      const Eigen::Vector3d move = delta.dot(x) * x;
      const double span = prim.SpanAlong(X_CB.linear() * y);
      const double width = span <= max_span ? std::max(h.width, span) : h.width;
      const double opening = std::min(g.max_opening, width + 2 * P.clearance.opening_margin);
      const SceneCloud local = LocalScene(scene, c_B, size + P.clearance.scene_radius);
      if (h.shape == Shape::kUnknown) h.shape = prim.shape;
      // The planner's own pose stays a candidate (scored by its own distance): a re-centred
      // pose may be one the arm cannot reach, and the pick cycle then falls back to it.
      const double dist0 = (h.position() - c_B).norm() / size;
      for (double f : {1.0, 0.5, 0.25}) {
        if ((f * move).norm() < 1e-4) break;
        Eigen::Isometry3d X = h.X_BT;
        X.translation() += f * move;
        if (!HandleIsClear(X, opening, local, g, P.clearance)) continue;
        GraspHandle moved = h;
        moved.X_BT = X;
        moved.width = width;
        debug->moved[static_cast<std::size_t>(i)] = (f * move).norm();
        dist = (moved.position() - c_B).norm() / size;
        moved.score = P.alpha * q - (1.0 - P.alpha) * dist;
        outs.push_back({moved, moved.score});
        break;
      }
      h.score = P.alpha * q - (1.0 - P.alpha) * dist0;
      outs.push_back({h, h.score});
      if (debug->moved[static_cast<std::size_t>(i)] == 0.0) dist = dist0;
      debug->dist[static_cast<std::size_t>(i)] = dist;
      continue;
    }
    debug->dist[static_cast<std::size_t>(i)] = dist;
    h.score = P.alpha * q - (1.0 - P.alpha) * dist;
    outs.push_back({h, h.score});
  }
  std::stable_sort(outs.begin(), outs.end(), [](const Out& a, const Out& b) { return a.score > b.score; });
  std::vector<GraspHandle> result;
  for (const Out& o : outs) result.push_back(o.h);
  return result;
}

RefinePlanner::RefinePlanner(std::unique_ptr<GraspPlanner> inner, RefineParams params)
    : inner_(std::move(inner)), params_(std::move(params)) {
  PB_CHECK(inner_ != nullptr, "RefinePlanner: no inner planner");
  ValidateParams(params_);
}

PlanResult RefinePlanner::Plan(const RgbdFrame& frame, const std::string& target, const GripperSpec& gripper,
                               std::mt19937_64& rng) {
  debug_ = RefineDebug{};
  PlanResult out = inner_->Plan(frame, target, gripper, rng);
  debug_.inner = out;
  if (out.handles.empty() || !FrameProblem(frame).empty()) return out;
  StageClock clock(&out);
  out.handles = RefineHandles(frame, out.handles, gripper, params_, &debug_);
  clock.Mark("refine");
  for (auto& h : out.handles) h.planner = name();
  if (out.detected_shape == Shape::kUnknown && !debug_.regions.empty() && debug_.regions.front().ok())
    out.detected_shape = debug_.regions.front().match.best.shape;
  return out;
}

}  // namespace pb
