#include "pipeline/perception/histogram_detector.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/json_input.h"

namespace pb {
namespace {

std::string Str(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

void CheckFrame(const RgbdFrame& f, const char* who) {
  if (f.depth.type() != CV_32FC1)
    throw InputError(std::string(who) + ": frame depth must be CV_32FC1 metres");
  if (f.rgb.type() != CV_8UC3) throw InputError(std::string(who) + ": frame rgb must be CV_8UC3");
  if (f.rgb.size() != f.depth.size())
    throw InputError(std::string(who) + ": frame rgb and depth differ in size");
}

}  // namespace

void ValidateBlobParams(const BlobParams& p) {
  auto bad = [](const std::string& s) { throw InputError("histogram detector blobs: " + s); };
  if (!(p.min_depth >= 0.0 && p.max_depth > p.min_depth))
    bad("need 0 <= min_depth < max_depth, got " + Str(p.min_depth) + ", " + Str(p.max_depth));
  if (p.sample_step < 1 || p.sample_step > 32) bad("sample_step must be in 1..32");
  if (p.max_planes < 0 || p.max_planes > 20) bad("max_planes must be in 0..20");
  if (!(p.plane_min_fraction > 0.0 && p.plane_min_fraction <= 1.0))
    bad("plane_min_fraction must be in (0, 1]");
  if (!(p.ransac_threshold > 0.0)) bad("ransac_threshold must be > 0");
  if (!(p.plane_tolerance > 0.0)) bad("plane_tolerance must be > 0");
  if (!(p.depth_jump > 0.0)) bad("depth_jump must be > 0");
  if (!(p.parallel_angle > 0.0 && p.parallel_angle < 1.5)) bad("parallel_angle must be in (0, 1.5) rad");
  if (!(p.min_plane_separation >= 0.0)) bad("min_plane_separation must be >= 0");
  if (p.min_blob_pixels < 1) bad("min_blob_pixels must be >= 1");
  if (!(p.max_blob_fraction > 0.0 && p.max_blob_fraction <= 1.0))
    bad("max_blob_fraction must be in (0, 1]");
}

BlobSegmentation SegmentDepthBlobs(const RgbdFrame& frame, const BlobParams& params) {
  CheckFrame(frame, "histogram detector");
  ValidateBlobParams(params);
  const int rows = frame.depth.rows, cols = frame.depth.cols;
  const CameraIntrinsics& K = frame.intrinsics;
  const float zmin = static_cast<float>(params.min_depth), zmax = static_cast<float>(params.max_depth);

  // 1. Valid pixels (in range, inside the region of interest).
  cv::Mat valid(rows, cols, CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < rows; ++v) {
    const float* z = frame.depth.ptr<float>(v);
    uchar* ok = valid.ptr<uchar>(v);
    for (int u = 0; u < cols; ++u) {
      if (!(z[u] >= zmin && z[u] <= zmax)) continue;  // also false for NaN
      if (params.roi_B) {
        const Eigen::Vector3d p_B = frame.X_BC * K.Backproject(u, v, z[u]);
        if (!params.roi_B->contains(p_B)) continue;
      }
      ok[u] = 1;
    }
  }

  // 2. Support planes by RANSAC on a sparse grid, largest first.
  BlobSegmentation out;
  pcl::PointCloud<pcl::PointXYZ>::Ptr grid(new pcl::PointCloud<pcl::PointXYZ>);
  for (int v = 0; v < rows; v += params.sample_step) {
    for (int u = 0; u < cols; u += params.sample_step) {
      if (!valid.at<uchar>(v, u)) continue;
      const Eigen::Vector3d p = K.Backproject(u, v, frame.depth.at<float>(v, u));
      grid->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                    static_cast<float>(p.z())));
    }
  }
  const size_t grid_points = grid->size();
  pcl::SACSegmentation<pcl::PointXYZ> sac;  // deterministic seed (PCL's default)
  sac.setModelType(pcl::SACMODEL_PLANE);
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setDistanceThreshold(params.ransac_threshold);
  sac.setMaxIterations(300);
  sac.setOptimizeCoefficients(true);
  for (int i = 0; i < params.max_planes && grid->size() >= 3; ++i) {
    pcl::PointIndices inliers;
    pcl::ModelCoefficients coeffs;
    sac.setInputCloud(grid);
    sac.segment(inliers, coeffs);
    if (coeffs.values.size() != 4 ||
        static_cast<double>(inliers.indices.size()) < params.plane_min_fraction * grid_points)
      break;
    Eigen::Vector4d plane(coeffs.values[0], coeffs.values[1], coeffs.values[2], coeffs.values[3]);
    plane /= plane.head<3>().norm();
    // A plane parallel to a support plane and near it is the top of objects standing on it
    // (or a lip of the bin): its grid points are set aside, its pixels are kept.
    bool shelf_of_objects = false;
    for (const auto& q : out.planes) {
      const double cos = plane.head<3>().dot(q.head<3>());
      const double offset = std::abs(cos > 0 ? plane[3] - q[3] : plane[3] + q[3]);
      if (std::abs(cos) > std::cos(params.parallel_angle) && offset < params.min_plane_separation)
        shelf_of_objects = true;
    }
    if (!shelf_of_objects) out.planes.push_back(plane);
    pcl::PointCloud<pcl::PointXYZ>::Ptr rest(new pcl::PointCloud<pcl::PointXYZ>);
    std::vector<char> is_inlier(grid->size(), 0);
    for (int idx : inliers.indices) is_inlier[static_cast<size_t>(idx)] = 1;
    for (size_t j = 0; j < grid->size(); ++j)
      if (!is_inlier[j]) rest->push_back((*grid)[j]);
    grid = rest;
  }

  // Candidates: valid pixels off every support plane, and off depth discontinuities.
  cv::Mat cand(rows, cols, CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < rows; ++v) {
    const float* z = frame.depth.ptr<float>(v);
    const uchar* ok = valid.ptr<uchar>(v);
    uchar* c = cand.ptr<uchar>(v);
    for (int u = 0; u < cols; ++u) {
      if (!ok[u]) continue;
      const Eigen::Vector3d p = K.Backproject(u, v, z[u]);
      bool on_plane = false;
      for (const auto& pl : out.planes)
        if (std::abs(pl.head<3>().dot(p) + pl[3]) < params.plane_tolerance) on_plane = true;
      if (on_plane) continue;
      const float jump = static_cast<float>(params.depth_jump) * z[u];
      auto far = [&](int uu, int vv) {
        if (uu < 0 || vv < 0 || uu >= cols || vv >= rows) return false;
        const float zq = frame.depth.at<float>(vv, uu);
        return std::isfinite(zq) && std::abs(zq - z[u]) > jump;
      };
      if (far(u - 1, v) || far(u + 1, v) || far(u, v - 1) || far(u, v + 1)) continue;
      c[u] = 255;
    }
  }
  out.candidate_pixels = cv::countNonZero(cand);
  cv::morphologyEx(cand, cand, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));

  // Connected components that are object sized.
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(cand, labels, stats, centroids, 8, CV_32S);
  const double max_px = params.max_blob_fraction * rows * cols;
  std::vector<int> relabel(static_cast<size_t>(n), 0);
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area < params.min_blob_pixels || area > max_px) continue;
    Blob b;
    b.box = cv::Rect(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP),
                     stats.at<int>(i, cv::CC_STAT_WIDTH), stats.at<int>(i, cv::CC_STAT_HEIGHT));
    b.pixels = area;
    b.label = i;
    out.blobs.push_back(b);
  }
  std::stable_sort(out.blobs.begin(), out.blobs.end(),
                   [](const Blob& a, const Blob& b) { return a.pixels > b.pixels; });
  for (size_t k = 0; k < out.blobs.size(); ++k) {
    relabel[static_cast<size_t>(out.blobs[k].label)] = static_cast<int>(k) + 1;
    out.blobs[k].label = static_cast<int>(k) + 1;
  }
  out.labels = cv::Mat(rows, cols, CV_32SC1);
  for (int v = 0; v < rows; ++v) {
    const int* in = labels.ptr<int>(v);
    int* o = out.labels.ptr<int>(v);
    for (int u = 0; u < cols; ++u) o[u] = relabel[static_cast<size_t>(in[u])];
  }
  return out;
}

// ---- Model ----------------------------------------------------------------------------------

HistogramDetectorModel::HistogramDetectorModel(HistogramBins bins) : bins_(bins) {
  if (bins_.hue_bins < 2 || bins_.hue_bins > 256 || bins_.saturation_bins < 2 ||
      bins_.saturation_bins > 256)
    throw InputError("histogram model: hue_bins and saturation_bins must be in 2..256, got " +
                     std::to_string(bins_.hue_bins) + " and " +
                     std::to_string(bins_.saturation_bins));
}

cv::Mat HistogramDetectorModel::Histogram(const cv::Mat& rgb, const cv::Mat& mask) const {
  if (rgb.type() != CV_8UC3) throw InputError("histogram model: rgb must be CV_8UC3");
  if (mask.type() != CV_8UC1 || mask.size() != rgb.size())
    throw InputError("histogram model: mask must be CV_8UC1 of the image size");
  cv::Mat hsv;
  cv::cvtColor(rgb, hsv, cv::COLOR_RGB2HSV_FULL);  // H 0..255 for 0..360 deg
  const int channels[] = {0, 1};
  const int sizes[] = {bins_.hue_bins, bins_.saturation_bins};
  const float h_range[] = {0.f, 256.f}, s_range[] = {0.f, 256.f};
  const float* ranges[] = {h_range, s_range};
  cv::Mat hist;
  cv::calcHist(&hsv, 1, channels, mask, hist, 2, sizes, ranges, true, false);
  const double total = cv::sum(hist)[0];
  if (total > 0) hist /= total;
  return hist;
}

void HistogramDetectorModel::AddExample(const RgbdFrame& frame, const std::string& object,
                                        const cv::Mat& mask) {
  if (object.empty()) throw InputError("histogram model: empty object name");
  if (frame.rgb.type() != CV_8UC3) throw InputError("histogram model: frame rgb must be CV_8UC3");
  if (mask.type() != CV_8UC1 || mask.size() != frame.rgb.size())
    throw InputError("histogram model: the mask of '" + object +
                     "' must be CV_8UC1 of the frame size");
  if (cv::countNonZero(mask) == 0)
    throw InputError("histogram model: the mask of '" + object + "' is empty");
  const cv::Mat h = Histogram(frame.rgb, mask);
  Entry& e = templates_[object];
  if (e.sum.empty()) e.sum = cv::Mat::zeros(h.size(), CV_32FC1);
  e.sum += h;
  ++e.examples;
}

std::vector<std::string> HistogramDetectorModel::Objects() const {
  std::vector<std::string> out;
  for (const auto& kv : templates_) out.push_back(kv.first);
  return out;
}

int HistogramDetectorModel::Examples(const std::string& object) const {
  const auto it = templates_.find(object);
  return it == templates_.end() ? 0 : it->second.examples;
}

cv::Mat HistogramDetectorModel::Template(const std::string& object) const {
  const auto it = templates_.find(object);
  if (it == templates_.end()) {
    std::ostringstream os;
    os << "histogram model: no template of '" << object << "' (templates:";
    for (const auto& kv : templates_) os << " " << kv.first;
    if (templates_.empty()) os << " none";
    os << ")";
    throw InputError(os.str());
  }
  return it->second.sum / static_cast<double>(it->second.examples);
}

void HistogramDetectorModel::Save(const std::filesystem::path& path) const {
  nlohmann::json j;
  j["format"] = "pickbench-histogram-models";
  j["version"] = 1;
  j["hue_bins"] = bins_.hue_bins;
  j["saturation_bins"] = bins_.saturation_bins;
  nlohmann::json objs = nlohmann::json::object();
  for (const auto& [name, e] : templates_) {
    const cv::Mat t = Template(name);
    std::vector<double> v(t.begin<float>(), t.end<float>());
    objs[name] = {{"examples", e.examples}, {"histogram", v}};
  }
  j["objects"] = objs;
  WriteFileAtomically(path, j.dump(1) + "\n");  // checked: IoError naming the path and the errno
}

void HistogramDetectorModel::Merge(const HistogramDetectorModel& other) {
  if (other.bins_.hue_bins != bins_.hue_bins || other.bins_.saturation_bins != bins_.saturation_bins)
    throw InputError("histogram models with different bins cannot be merged (" +
                     std::to_string(bins_.hue_bins) + "x" + std::to_string(bins_.saturation_bins) + " vs " +
                     std::to_string(other.bins_.hue_bins) + "x" + std::to_string(other.bins_.saturation_bins) + ")");
  for (const auto& [name, entry] : other.templates_)
    if (!templates_.count(name)) templates_.emplace(name, Entry{entry.sum.clone(), entry.examples});
}

HistogramDetectorModel HistogramDetectorModel::Load(const std::filesystem::path& path) {
  // A regular file within the size limit (a FIFO or /dev/zero is refused at once).
  const std::string text = ReadInputFile(path, "histogram model file");
  nlohmann::json j;
  try {
    j = ParseJsonInput(text, path.string());
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path.string() + ": not valid JSON: " + e.what());
  }
  auto fail = [&](const std::string& key, const std::string& what) -> void {
    throw InputError(path.string() + ": key '" + key + "': " + what);
  };
  if (!j.is_object()) fail("", "the file must hold a JSON object");
  if (!j.contains("format") || !j["format"].is_string() ||
      j["format"].get<std::string>() != "pickbench-histogram-models")
    fail("format", "expected \"pickbench-histogram-models\"");
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"].get<int>() != 1)
    fail("version", "expected 1");
  for (const char* k : {"hue_bins", "saturation_bins"})
    if (!j.contains(k) || !j[k].is_number_integer()) fail(k, "missing or not an integer");
  HistogramBins bins{j["hue_bins"].get<int>(), j["saturation_bins"].get<int>()};
  HistogramDetectorModel model = [&] {
    try {
      return HistogramDetectorModel(bins);
    } catch (const InputError& e) {
      throw InputError(path.string() + ": key 'hue_bins'/'saturation_bins': " + e.what());
    }
  }();
  if (!j.contains("objects") || !j["objects"].is_object())
    fail("objects", "missing or not an object of object names");
  const size_t n = static_cast<size_t>(bins.hue_bins) * static_cast<size_t>(bins.saturation_bins);
  for (auto it = j["objects"].begin(); it != j["objects"].end(); ++it) {
    const std::string key = "objects." + it.key();
    const auto& o = it.value();
    if (!o.is_object()) fail(key, "expected an object");
    if (!o.contains("examples") || !o["examples"].is_number_integer() ||
        o["examples"].get<int>() < 1)
      fail(key + ".examples", "missing or not a positive integer");
    if (!o.contains("histogram") || !o["histogram"].is_array() || o["histogram"].size() != n)
      fail(key + ".histogram", "expected an array of " + std::to_string(n) + " numbers");
    cv::Mat h(bins.hue_bins, bins.saturation_bins, CV_32FC1);
    for (size_t i = 0; i < n; ++i) {
      const auto& x = o["histogram"][i];
      if (!x.is_number() || !(x.get<double>() >= 0.0) || !std::isfinite(x.get<double>()))
        fail(key + ".histogram[" + std::to_string(i) + "]", "expected a number >= 0");
      h.at<float>(static_cast<int>(i / bins.saturation_bins),
                  static_cast<int>(i % bins.saturation_bins)) = x.get<float>();
    }
    const int ex = o["examples"].get<int>();
    model.templates_[it.key()] = Entry{h * static_cast<double>(ex), ex};
  }
  return model;
}

// ---- Detector -------------------------------------------------------------------------------

HistogramDetector::HistogramDetector(HistogramDetectorModel model, HistogramDetectorParams params)
    : model_(std::move(model)), params_(std::move(params)) {
  ValidateBlobParams(params_.blobs);
  if (!(params_.max_distance > 0.0))
    throw InputError("histogram detector: max_distance must be > 0");
  if (model_.Objects().empty()) throw InputError("histogram detector: the model has no templates");
}

double HistogramDetector::Distance(const cv::Mat& a, const cv::Mat& b) const {
  if (params_.metric == HistogramMetric::kBhattacharyya)
    return cv::compareHist(a, b, cv::HISTCMP_BHATTACHARYYA);
  const double na = cv::norm(a), nb = cv::norm(b);
  if (na == 0 || nb == 0) return std::sqrt(2.0);
  return cv::norm(a / na, b / nb, cv::NORM_L2);
}

DetectResult HistogramDetector::Detect(const RgbdFrame& frame, const std::string& target,
                                       std::mt19937_64& /*rng*/) {
  DetectResult r;
  if (!model_.Contains(target)) {
    std::ostringstream os;
    os << "histogram: no template of target '" << target << "' (templates:";
    for (const auto& o : model_.Objects()) os << " " << o;
    os << ")";
    r.reason = os.str();
    return r;
  }
  const BlobSegmentation seg = SegmentDepthBlobs(frame, params_.blobs);
  if (seg.blobs.empty()) {
    r.reason = "histogram: no object blob in the frame (" + std::to_string(seg.planes.size()) +
               " support planes removed, " + std::to_string(seg.candidate_pixels) +
               " pixels left)";
    return r;
  }
  const double dmax = params_.metric == HistogramMetric::kBhattacharyya ? 1.0 : std::sqrt(2.0);
  std::map<std::string, cv::Mat> templates;
  for (const auto& o : model_.Objects()) templates[o] = model_.Template(o);
  const cv::Mat& tt = templates.at(target);
  double best = std::numeric_limits<double>::infinity();
  cv::Rect best_box;
  double closest_any = std::numeric_limits<double>::infinity();
  std::string closest_any_other;
  int candidates = 0;
  // Scores one region (mask inside box): its distance to the target's template, and whether
  // another object's template is nearer.
  auto consider = [&](const cv::Rect& box, const cv::Mat& mask, const cv::Mat& hist) {
    ++candidates;
    const double d = Distance(hist, tt);
    std::string nearer;
    double nearer_d = d;
    if (params_.require_nearest) {
      for (const auto& [name, t] : templates) {
        if (name == target) continue;
        const double e = Distance(hist, t);
        if (e < nearer_d) {
          nearer_d = e;
          nearer = name;
        }
      }
    }
    if (d < closest_any) {
      closest_any = d;
      closest_any_other = nearer;
    }
    if (d <= params_.max_distance && nearer.empty() && d < best) {
      best = d;
      // The region's own bounding box (the mask may be a part of the blob).
      const cv::Rect r = cv::boundingRect(mask);
      best_box = cv::Rect(box.x + r.x, box.y + r.y, r.width, r.height);
    }
  };
  const cv::Mat open3 = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  for (const Blob& b : seg.blobs) {
    const cv::Mat mask = seg.labels(b.box) == b.label;
    const cv::Mat rgb = frame.rgb(b.box);
    const cv::Mat h = model_.Histogram(rgb, mask);
    consider(b.box, mask, h);
    if (!params_.split_blobs || b.pixels < 2 * params_.blobs.min_blob_pixels) continue;
    // Objects touching at one depth share a blob. Swain and Ballard's ratio back-projection
    // R = min(T / H_blob, 1) marks the blob's pixels whose colour the target's template
    // explains; its connected parts are candidates too.
    cv::Mat ratio(h.size(), CV_32FC1);
    for (int i = 0; i < h.rows; ++i)
      for (int j = 0; j < h.cols; ++j) {
        const float hb = h.at<float>(i, j);
        ratio.at<float>(i, j) = hb > 0 ? std::min(tt.at<float>(i, j) / hb, 1.0f) : 0.0f;
      }
    cv::Mat hsv, back;
    cv::cvtColor(rgb, hsv, cv::COLOR_RGB2HSV_FULL);
    const int channels[] = {0, 1};
    const float hr[] = {0.f, 256.f}, sr[] = {0.f, 256.f};
    const float* ranges[] = {hr, sr};
    cv::calcBackProject(&hsv, 1, channels, ratio, back, ranges, 255.0, true);
    cv::Mat part = (back > 255.0 * params_.split_ratio) & mask;
    cv::morphologyEx(part, part, cv::MORPH_OPEN, open3);
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(part, labels, stats, centroids, 8, CV_32S);
    for (int i = 1; i < n; ++i) {
      const int area = stats.at<int>(i, cv::CC_STAT_AREA);
      if (area < params_.blobs.min_blob_pixels || area > 0.9 * b.pixels) continue;
      const cv::Mat sub = labels == i;
      consider(b.box, sub, model_.Histogram(rgb, sub));
    }
  }
  if (best_box.area() == 0) {
    std::ostringstream os;
    os << "histogram: none of " << seg.blobs.size() << " blobs (" << candidates
       << " regions) matches '" << target
       << "' (nearest distance " << closest_any << ", max " << params_.max_distance;
    if (!closest_any_other.empty()) os << "; that blob is nearer to '" << closest_any_other << "'";
    os << ")";
    r.reason = os.str();
    return r;
  }
  r.detection = Detection{best_box, std::clamp(1.0 - best / dmax, 0.0, 1.0), target};
  return r;
}

}  // namespace pb
