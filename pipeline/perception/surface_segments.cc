#include "pipeline/perception/surface_segments.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <pcl/features/integral_image_normal.h>
#include <pcl/segmentation/comparator.h>
#include <pcl/segmentation/organized_connected_component_segmentation.h>
#include <sstream>
#include <unordered_map>

#include "pipeline/core/check.h"
#include "pipeline/perception/taubin.h"

namespace pb {

namespace {

constexpr double kPi = 3.14159265358979323846;

void CheckFrame(const RgbdFrame& frame, const char* who) {
  const CameraIntrinsics& k = frame.intrinsics;
  std::ostringstream err;
  if (frame.depth.type() != CV_32FC1) {
    err << "depth must be CV_32FC1 (metres), got " << cv::typeToString(frame.depth.type());
  } else if (frame.depth.cols != k.width || frame.depth.rows != k.height) {
    err << "depth is " << frame.depth.cols << "x" << frame.depth.rows << " but the intrinsics say "
        << k.width << "x" << k.height;
  } else if (!(k.fx > 0.0) || !(k.fy > 0.0)) {
    err << "focal lengths must be positive, got fx = " << k.fx << ", fy = " << k.fy;
  } else {
    return;
  }
  throw InputError(std::string(who) + ": frame '" + frame.camera_name + "': " + err.str());
}

bool Finite(const pcl::PointXYZ& p) { return std::isfinite(p.z); }
bool Finite(const pcl::Normal& n) { return std::isfinite(n.normal_z); }

Eigen::Vector3f Vec(const pcl::PointXYZ& p) { return {p.x, p.y, p.z}; }
Eigen::Vector3f Vec(const pcl::Normal& n) { return {n.normal_x, n.normal_y, n.normal_z}; }

// Whether two neighbouring ROI entries belong to one smooth surface: both have normals, the
// normals differ by less than the angle threshold and the points are close in 3D.
struct SmoothNeighbours {
  const OrganizedGeometry* g = nullptr;
  float min_dot = 0.0f;
  float max_jump_per_m = 0.0f;
  float max_variation = 1.0f;
  const std::vector<std::uint8_t>* near_edge = nullptr;  // per ROI index, 1 = skip
  bool operator()(int i, int j) const {
    if (near_edge && ((*near_edge)[static_cast<std::size_t>(i)] ||
                      (*near_edge)[static_cast<std::size_t>(j)]))
      return false;
    const pcl::Normal& ni = (*g->normals)[static_cast<std::size_t>(i)];
    const pcl::Normal& nj = (*g->normals)[static_cast<std::size_t>(j)];
    if (!Finite(ni) || !Finite(nj)) return false;
    if (!(ni.curvature <= max_variation) || !(nj.curvature <= max_variation)) return false;
    const pcl::PointXYZ& pi = (*g->points)[static_cast<std::size_t>(i)];
    const pcl::PointXYZ& pj = (*g->points)[static_cast<std::size_t>(j)];
    if (!Finite(pi) || !Finite(pj)) return false;
    if (Vec(ni).dot(Vec(nj)) < min_dot) return false;
    return (Vec(pi) - Vec(pj)).norm() < max_jump_per_m * std::min(pi.z, pj.z);
  }
};

// PCL's organised connected-component labelling calls this for 4-neighbours; pixels outside
// the box never join anything, so segments stay inside it.
class BoxNormalComparator : public pcl::Comparator<pcl::PointXYZ> {
 public:
  BoxNormalComparator(const OrganizedGeometry& g, const SmoothNeighbours& smooth)
      : g_(g), smooth_(smooth) {}
  bool compare(int i, int j) const override {
    return InBox(i) && InBox(j) && smooth_(i, j);
  }

 private:
  bool InBox(int i) const {
    const int u = g_.roi.x + i % g_.roi.width, v = g_.roi.y + i / g_.roi.width;
    return g_.box.contains(cv::Point(u, v));
  }
  const OrganizedGeometry& g_;
  SmoothNeighbours smooth_;
};

double Quantile(std::vector<double>& v, double q) {
  const auto k = static_cast<std::ptrdiff_t>(std::lround(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<std::size_t>(k)];
}

double Span(std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  return Quantile(v, 0.995) - Quantile(v, 0.005);
}

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(static_cast<std::size_t>(n)) {
    std::iota(parent.begin(), parent.end(), 0);
  }
  int Find(int x) {
    while (parent[static_cast<std::size_t>(x)] != x) {
      parent[static_cast<std::size_t>(x)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
      x = parent[static_cast<std::size_t>(x)];
    }
    return x;
  }
};

void SortAndNumber(std::vector<SurfaceSegment>& segments) {
  std::stable_sort(segments.begin(), segments.end(),
                   [](const SurfaceSegment& a, const SurfaceSegment& b) {
                     return a.size() > b.size();
                   });
  for (std::size_t i = 0; i < segments.size(); ++i) segments[i].id = static_cast<int>(i);
}

}  // namespace

bool OrganizedGeometry::HasNormal(int u, int v) const {
  if (!roi.contains(cv::Point(u, v)) || !normals) return false;
  const auto i = static_cast<std::size_t>(Index(u, v));
  return Finite((*points)[i]) && Finite((*normals)[i]);
}

void ValidateParams(const NormalParams& p) {
  PB_CHECK(p.window_px >= 3 && p.window_px <= 64, "NormalParams.window_px = " << p.window_px
                                                      << " (allowed 3..64)");
  PB_CHECK(p.max_depth_change_factor > 0.0, "NormalParams.max_depth_change_factor = "
                                                << p.max_depth_change_factor);
  PB_CHECK(p.margin_px >= 0, "NormalParams.margin_px = " << p.margin_px);
}

void ValidateParams(const SegmentationParams& p) {
  PB_CHECK(p.neighbour_angle_deg > 0.0 && p.neighbour_angle_deg < 90.0,
           "SegmentationParams.neighbour_angle_deg = " << p.neighbour_angle_deg);
  PB_CHECK(p.max_jump_per_m > 0.0, "SegmentationParams.max_jump_per_m = " << p.max_jump_per_m);
  PB_CHECK(p.max_surface_variation > 0.0,
           "SegmentationParams.max_surface_variation = " << p.max_surface_variation);
  PB_CHECK(p.edge_margin_px >= 0 && p.edge_margin_px <= 16,
           "SegmentationParams.edge_margin_px = " << p.edge_margin_px);
  PB_CHECK(p.merge_min_dot > -1.0 && p.merge_min_dot <= 1.0,
           "SegmentationParams.merge_min_dot = " << p.merge_min_dot);
  PB_CHECK(p.min_segment_points >= 3,
           "SegmentationParams.min_segment_points = " << p.min_segment_points << " (need >= 3)");
  PB_CHECK(p.min_patch_points >= 1, "SegmentationParams.min_patch_points = " << p.min_patch_points);
  PB_CHECK(p.taubin_max_fit_points == 0 || p.taubin_max_fit_points >= 9,
           "SegmentationParams.taubin_max_fit_points = " << p.taubin_max_fit_points);
  PB_CHECK(p.taubin_curvature_samples >= 1,
           "SegmentationParams.taubin_curvature_samples = " << p.taubin_curvature_samples);
}

OrganizedGeometry ComputeOrganizedGeometry(const RgbdFrame& frame, const cv::Rect& box,
                                           const NormalParams& params) {
  ValidateParams(params);
  CheckFrame(frame, "ComputeOrganizedGeometry");
  OrganizedGeometry g;
  g.frame_width = frame.depth.cols;
  g.frame_height = frame.depth.rows;
  const cv::Rect frame_rect(0, 0, g.frame_width, g.frame_height);
  g.box = box & frame_rect;
  g.points = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  g.normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
  if (g.box.empty()) {
    std::ostringstream os;
    os << "box (x " << box.x << ", y " << box.y << ", " << box.width << "x" << box.height
       << ") is empty or outside the " << g.frame_width << "x" << g.frame_height << " frame";
    g.reason = os.str();
    g.roi = g.box;
    return g;
  }
  const int m = params.margin_px;
  g.roi = cv::Rect(g.box.x - m, g.box.y - m, g.box.width + 2 * m, g.box.height + 2 * m) &
          frame_rect;

  const CameraIntrinsics& k = frame.intrinsics;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  g.points->width = static_cast<std::uint32_t>(g.roi.width);
  g.points->height = static_cast<std::uint32_t>(g.roi.height);
  g.points->is_dense = false;
  g.points->resize(static_cast<std::size_t>(g.roi.area()));
  for (int v = g.roi.y; v < g.roi.br().y; ++v) {
    const float* row = frame.depth.ptr<float>(v);
    const double yz = (v - k.cy) / k.fy;
    for (int u = g.roi.x; u < g.roi.br().x; ++u) {
      pcl::PointXYZ& p = (*g.points)[static_cast<std::size_t>(g.Index(u, v))];
      const float z = row[u];
      if (!(z > 0.0f) || !std::isfinite(z)) {
        p.x = p.y = p.z = nan;
        continue;
      }
      p.x = static_cast<float>((u - k.cx) / k.fx * z);
      p.y = static_cast<float>(yz * z);
      p.z = z;
      if (g.box.contains(cv::Point(u, v))) ++g.valid_points_in_box;
    }
  }
  if (g.valid_points_in_box == 0) {
    std::ostringstream os;
    os << "no valid depth in box (x " << g.box.x << ", y " << g.box.y << ", " << g.box.width
       << "x" << g.box.height << ")";
    g.reason = os.str();
    return g;
  }

  pcl::IntegralImageNormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setNormalEstimationMethod(params.method == NormalParams::Method::kCovariance
                                   ? ne.COVARIANCE_MATRIX
                                   : ne.AVERAGE_3D_GRADIENT);
  ne.setMaxDepthChangeFactor(static_cast<float>(params.max_depth_change_factor));
  ne.setNormalSmoothingSize(static_cast<float>(params.window_px));
  ne.setBorderPolicy(ne.BORDER_POLICY_IGNORE);
  ne.setViewPoint(0.0f, 0.0f, 0.0f);
  ne.setInputCloud(g.points);
  ne.compute(*g.normals);
  if (g.normals->size() != g.points->size()) {
    g.reason = "normal estimation returned no normals (too few valid pixels in the box)";
    return g;
  }
  for (std::size_t i = 0; i < g.normals->size(); ++i) {
    pcl::Normal& n = (*g.normals)[i];
    const pcl::PointXYZ& p = (*g.points)[i];
    if (!Finite(p) || !Finite(n)) {
      n.normal_x = n.normal_y = n.normal_z = nan;
      continue;
    }
    Eigen::Vector3f nv = Vec(n);
    const float len = nv.norm();
    if (!(len > 0.5f)) {
      n.normal_x = n.normal_y = n.normal_z = nan;
      continue;
    }
    nv /= len;
    if (nv.dot(Vec(p)) > 0.0f) nv = -nv;  // towards the camera at the origin
    n.normal_x = nv.x();
    n.normal_y = nv.y();
    n.normal_z = nv.z();
  }
  for (int v = g.box.y; v < g.box.br().y; ++v)
    for (int u = g.box.x; u < g.box.br().x; ++u)
      if (g.HasNormal(u, v)) ++g.valid_normals_in_box;
  if (g.valid_normals_in_box == 0) {
    g.reason = "no surface normal in box (" + std::to_string(g.valid_points_in_box) +
               " valid depth pixels, none with enough valid neighbours)";
  }
  return g;
}

void DescribeSegment(SurfaceSegment& s, const SegmentationParams& params) {
  PB_CHECK(!s.points.empty() && s.points.size() == s.normals.size(),
           "segment with " << s.points.size() << " points and " << s.normals.size()
                           << " normals");
  const double n = static_cast<double>(s.points.size());
  Eigen::Vector3d c = Eigen::Vector3d::Zero(), mean_n = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    c += s.points[i].cast<double>();
    mean_n += s.normals[i].cast<double>();
  }
  c /= n;
  mean_n /= n;
  s.centroid = c;
  s.normal_variance = std::max(0.0, 1.0 - mean_n.squaredNorm());
  s.normal = mean_n.norm() > 1e-9 ? mean_n.normalized() : Eigen::Vector3d(-c.normalized());
  if (s.normal.dot(c) > 0.0) s.normal = -s.normal;

  // PCA in the tangent plane of the mean normal.
  const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - s.normal * s.normal.transpose();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : s.points) {
    const Eigen::Vector3d d = P * (p.cast<double>() - c);
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Eigen::Vector3d major = es.eigenvectors().col(2);
  major = (P * major).normalized();
  if (!major.allFinite()) major = s.normal.unitOrthogonal();
  s.major_axis = major;
  s.minor_axis = s.normal.cross(major).normalized();
  std::vector<double> a, b, d;
  a.reserve(s.points.size());
  b.reserve(s.points.size());
  d.reserve(s.points.size());
  for (const auto& p : s.points) {
    const Eigen::Vector3d q = p.cast<double>() - c;
    a.push_back(q.dot(s.major_axis));
    b.push_back(q.dot(s.minor_axis));
    d.push_back(q.dot(s.normal));
  }
  s.major_extent = Span(a);
  s.minor_extent = Span(b);
  s.depth_extent = Span(d);

  s.radius_of_curvature = std::numeric_limits<double>::quiet_NaN();
  s.curvature_reason.clear();
  if (params.taubin_max_fit_points > 0) {
    const SegmentCurvature k = EstimateSegmentCurvature(s.points, params.taubin_max_fit_points,
                                                        params.taubin_curvature_samples);
    if (k.ok()) {
      s.radius_of_curvature = k.radius;
    } else {
      s.curvature_reason = k.reason;
    }
  } else {
    s.curvature_reason = "Taubin fit skipped (taubin_max_fit_points = 0)";
  }
}

SegmentationResult SegmentSurfaces(const OrganizedGeometry& g, const SegmentationParams& params) {
  ValidateParams(params);
  SegmentationResult out;
  if (!g.ok()) {
    out.reason = g.reason;
    return out;
  }
  PB_CHECK(g.points && g.normals && g.points->size() == g.normals->size() &&
               static_cast<int>(g.points->size()) == g.roi.area(),
           "OrganizedGeometry is inconsistent (points/normals/roi sizes differ)");
  SmoothNeighbours smooth{&g, static_cast<float>(std::cos(params.neighbour_angle_deg * kPi / 180.0)),
                          static_cast<float>(params.max_jump_per_m),
                          static_cast<float>(params.max_surface_variation)};
  // Depth edges (jumps and holes), grown by edge_margin_px.
  std::vector<std::uint8_t> near_edge(static_cast<std::size_t>(g.roi.area()), 0);
  if (params.edge_margin_px > 0) {
    cv::Mat edge(g.roi.height, g.roi.width, CV_8UC1, cv::Scalar(0));
    SmoothNeighbours near_only = smooth;
    near_only.min_dot = -2.0f;
    near_only.max_variation = 2.0f;
    for (int y = 0; y < g.roi.height; ++y) {
      for (int x = 0; x < g.roi.width; ++x) {
        const int i = y * g.roi.width + x;
        bool e = !Finite((*g.points)[static_cast<std::size_t>(i)]);
        if (!e && x + 1 < g.roi.width) e = !near_only(i, i + 1);
        if (!e && y + 1 < g.roi.height) e = !near_only(i, i + g.roi.width);
        if (e) edge.at<std::uint8_t>(y, x) = 1;
      }
    }
    const int k = 2 * params.edge_margin_px + 1;
    cv::dilate(edge, edge, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
    std::copy(edge.datastart, edge.dataend, near_edge.begin());
    smooth.near_edge = &near_edge;
  }
  // 1. Region growing on the normal angle (PCL's organised two-pass labelling).
  auto comparator = std::make_shared<BoxNormalComparator>(g, smooth);
  pcl::OrganizedConnectedComponentSegmentation<pcl::PointXYZ, pcl::Label> occ(comparator);
  occ.setInputCloud(g.points);
  pcl::PointCloud<pcl::Label> labels;
  std::vector<pcl::PointIndices> label_indices;
  occ.segment(labels, label_indices);

  std::vector<int> patch_of(static_cast<std::size_t>(g.roi.area()), -1);
  std::vector<std::vector<int>> patches;  // roi indices
  for (const auto& li : label_indices) {
    if (static_cast<int>(li.indices.size()) < params.min_patch_points) continue;
    const int first = li.indices.front();
    const int u = g.roi.x + first % g.roi.width, v = g.roi.y + first / g.roi.width;
    if (!g.box.contains(cv::Point(u, v)) || !g.HasNormal(u, v)) continue;
    const int id = static_cast<int>(patches.size());
    for (int i : li.indices) patch_of[static_cast<std::size_t>(i)] = id;
    patches.push_back(li.indices);
  }
  out.patches_before_merge = static_cast<int>(patches.size());

  // 2. Merge neighbouring patches whose mean normals agree (hand-written: greedy union-find,
  // most similar pairs first, comparing the running means of the merged groups).
  const int np = static_cast<int>(patches.size());
  std::vector<Eigen::Vector3d> sum_n(static_cast<std::size_t>(np), Eigen::Vector3d::Zero());
  for (int p = 0; p < np; ++p)
    for (int i : patches[static_cast<std::size_t>(p)])
      sum_n[static_cast<std::size_t>(p)] += Vec((*g.normals)[static_cast<std::size_t>(i)]).cast<double>();
  std::unordered_map<long long, int> adjacent;
  SmoothNeighbours near_only = smooth;
  near_only.min_dot = -2.0f;  // adjacency needs only 3D proximity
  near_only.max_variation = 2.0f;
  for (int v = g.box.y; v < g.box.br().y; ++v) {
    for (int u = g.box.x; u < g.box.br().x; ++u) {
      const int i = g.Index(u, v);
      const int p = patch_of[static_cast<std::size_t>(i)];
      if (p < 0) continue;
      const int nb[2] = {u + 1 < g.box.br().x ? i + 1 : -1,
                         v + 1 < g.box.br().y ? i + g.roi.width : -1};
      for (int j : nb) {
        if (j < 0) continue;
        const int q = patch_of[static_cast<std::size_t>(j)];
        if (q < 0 || q == p || !near_only(i, j)) continue;
        ++adjacent[static_cast<long long>(std::min(p, q)) * np + std::max(p, q)];
      }
    }
  }
  struct Pair {
    int p, q;
    double dot;
  };
  std::vector<Pair> pairs;
  pairs.reserve(adjacent.size());
  for (const auto& [key, count] : adjacent) {
    (void)count;
    const int p = static_cast<int>(key / np), q = static_cast<int>(key % np);
    pairs.push_back({p, q, sum_n[static_cast<std::size_t>(p)].normalized().dot(
                               sum_n[static_cast<std::size_t>(q)].normalized())});
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    return a.dot > b.dot || (a.dot == b.dot && (a.p < b.p || (a.p == b.p && a.q < b.q)));
  });
  UnionFind uf(np);
  std::vector<Eigen::Vector3d> root_sum = sum_n;
  for (const Pair& pr : pairs) {
    const int a = uf.Find(pr.p), b = uf.Find(pr.q);
    if (a == b) continue;
    const double dot = root_sum[static_cast<std::size_t>(a)].normalized().dot(
        root_sum[static_cast<std::size_t>(b)].normalized());
    if (dot < params.merge_min_dot) continue;
    uf.parent[static_cast<std::size_t>(b)] = a;
    root_sum[static_cast<std::size_t>(a)] += root_sum[static_cast<std::size_t>(b)];
  }
  std::unordered_map<int, std::vector<int>> groups;
  for (int p = 0; p < np; ++p) {
    auto& grp = groups[uf.Find(p)];
    grp.insert(grp.end(), patches[static_cast<std::size_t>(p)].begin(),
               patches[static_cast<std::size_t>(p)].end());
  }
  int largest = 0;
  std::vector<int> roots;
  for (const auto& [root, idx] : groups) roots.push_back(root);
  std::sort(roots.begin(), roots.end());
  for (int root : roots) {
    std::vector<int>& idx = groups[root];
    largest = std::max(largest, static_cast<int>(idx.size()));
    if (static_cast<int>(idx.size()) < params.min_segment_points) continue;
    std::sort(idx.begin(), idx.end());
    SurfaceSegment s;
    s.pixels.reserve(idx.size());
    s.points.reserve(idx.size());
    s.normals.reserve(idx.size());
    for (int i : idx) {
      const int u = g.roi.x + i % g.roi.width, v = g.roi.y + i / g.roi.width;
      s.pixels.push_back(v * g.frame_width + u);
      s.points.push_back(Vec((*g.points)[static_cast<std::size_t>(i)]));
      s.normals.push_back(Vec((*g.normals)[static_cast<std::size_t>(i)]));
    }
    DescribeSegment(s, params);
    out.segments.push_back(std::move(s));
  }
  SortAndNumber(out.segments);
  if (out.segments.empty()) {
    std::ostringstream os;
    os << "no surface segment of >= " << params.min_segment_points << " points in box ("
       << g.valid_normals_in_box << " pixels with normals, " << np << " patches, largest merged "
       << largest << ")";
    out.reason = os.str();
  }
  return out;
}

SegmentationResult SegmentSurfaces(const RgbdFrame& frame, const cv::Rect& box,
                                   const NormalParams& normal_params,
                                   const SegmentationParams& params) {
  return SegmentSurfaces(ComputeOrganizedGeometry(frame, box, normal_params), params);
}

SegmentationResult RestrictSegments(const SegmentationResult& in, const cv::Mat& keep_mask,
                                    int frame_width, int frame_height,
                                    const SegmentationParams& params) {
  ValidateParams(params);
  if (keep_mask.empty()) return in;
  PB_CHECK(keep_mask.type() == CV_8UC1, "keep_mask must be CV_8UC1, got "
                                            << cv::typeToString(keep_mask.type()));
  PB_CHECK(keep_mask.cols == frame_width && keep_mask.rows == frame_height,
           "keep_mask is " << keep_mask.cols << "x" << keep_mask.rows << ", frame is "
                           << frame_width << "x" << frame_height);
  SegmentationResult out;
  out.patches_before_merge = in.patches_before_merge;
  if (!in.ok()) {
    out.reason = in.reason;
    return out;
  }
  int kept_pixels = 0;
  for (const SurfaceSegment& s : in.segments) {
    SurfaceSegment r;
    for (std::size_t i = 0; i < s.pixels.size(); ++i) {
      const int px = s.pixels[i];
      if (keep_mask.at<std::uint8_t>(px / frame_width, px % frame_width) == 0) continue;
      r.pixels.push_back(px);
      r.points.push_back(s.points[i]);
      r.normals.push_back(s.normals[i]);
    }
    kept_pixels += r.size();
    if (r.size() < params.min_segment_points) continue;
    DescribeSegment(r, params);
    out.segments.push_back(std::move(r));
  }
  SortAndNumber(out.segments);
  if (out.segments.empty()) {
    std::ostringstream os;
    os << "no segment keeps >= " << params.min_segment_points << " points inside the mask ("
       << kept_pixels << " segment pixels in the mask over " << in.segments.size()
       << " segments)";
    out.reason = os.str();
  }
  return out;
}

}  // namespace pb
