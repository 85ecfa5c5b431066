#include "pipeline/perception/depth_segmentation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/segmentation.hpp>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/perception/planner_support.h"

namespace pb {

void ValidateParams(const HoleFillParams& p) {
  PB_CHECK(p.omega > 0.0 && p.omega < 2.0, "HoleFillParams.omega = " << p.omega << " (need 0 < omega < 2)");
  PB_CHECK(p.tolerance > 0.0, "HoleFillParams.tolerance = " << p.tolerance);
  PB_CHECK(p.max_iterations >= 1, "HoleFillParams.max_iterations = " << p.max_iterations);
}

void ValidateParams(const GraphSegmentParams& p) {
  PB_CHECK(p.colour_weight >= 0.0 && p.depth_weight >= 0.0 &&
               p.colour_weight + p.depth_weight > 0.0,
           "GraphSegmentParams weights: colour " << p.colour_weight << ", depth " << p.depth_weight);
  PB_CHECK(p.depth_unit > 0.0, "GraphSegmentParams.depth_unit = " << p.depth_unit);
  PB_CHECK(p.sigma >= 0.0, "GraphSegmentParams.sigma = " << p.sigma);
  PB_CHECK(p.k > 0.0, "GraphSegmentParams.k = " << p.k);
  PB_CHECK(p.min_size >= 1, "GraphSegmentParams.min_size = " << p.min_size);
}

cv::Mat FillDepthHoles(const cv::Mat& depth, const cv::Rect& roi, const HoleFillParams& p,
                       int* iterations, int* holes_out) {
  ValidateParams(p);
  PB_CHECK(depth.type() == CV_32FC1, "FillDepthHoles: depth type " << depth.type());
  PB_CHECK(!roi.empty() && (roi & cv::Rect(0, 0, depth.cols, depth.rows)) == roi,
           "FillDepthHoles: roi " << roi.x << "," << roi.y << " " << roi.width << "x" << roi.height
                                  << " is not inside the " << depth.cols << "x" << depth.rows << " image");
  cv::Mat out = depth(roi).clone();
  const int w = roi.width, h = roi.height;
  struct Hole {
    int idx;
    int nb[4];
    int count;
  };
  std::vector<Hole> holes;
  float* d = out.ptr<float>(0);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const int i = v * w + u;
      if (ValidDepth(d[i])) continue;
      d[i] = 0.0f;  // the paper's start value
      Hole hole{i, {-1, -1, -1, -1}, 0};
      if (u > 0) hole.nb[hole.count++] = i - 1;
      if (u + 1 < w) hole.nb[hole.count++] = i + 1;
      if (v > 0) hole.nb[hole.count++] = i - w;
      if (v + 1 < h) hole.nb[hole.count++] = i + w;
      holes.push_back(hole);
    }
  if (holes_out) *holes_out = static_cast<int>(holes.size());
  if (iterations) *iterations = 0;
  if (static_cast<int>(holes.size()) == w * h) return cv::Mat();
  if (holes.empty()) return out;
  const float omega = static_cast<float>(p.omega);
  int it = 0;
  for (; it < p.max_iterations; ++it) {
    float max_change = 0.0f;
    // Gauss-Seidel sweep: each missing value from its neighbours' current values, over-relaxed.
    for (const Hole& hole : holes) {
      float sum = 0.0f;
      for (int k = 0; k < hole.count; ++k) sum += d[hole.nb[k]];
      const float old = d[hole.idx];
      const float next = (1.0f - omega) * old + omega * (sum / static_cast<float>(hole.count));
      max_change = std::max(max_change, std::abs(next - old));
      d[hole.idx] = next;
    }
    if (max_change < p.tolerance) {
      ++it;
      break;
    }
  }
  if (iterations) *iterations = it;
  return out;
}

const std::array<const char*, kSegmentFeatureCount>& SegmentFeatureNames() {
  static const std::array<const char*, kSegmentFeatureCount> kNames = {
      "width_px", "height_px", "area_px", "var_L", "var_a", "var_b",
      "var_depth_m2", "var_height_m2", "height_range_m"};
  return kNames;
}

namespace {

double Quantile(std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::ptrdiff_t>(std::lround(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<std::size_t>(k)];
}

struct Moments {
  double n = 0, s = 0, ss = 0;
  void Add(double x) {
    n += 1;
    s += x;
    ss += x * x;
  }
  double Var() const { return n > 1 ? std::max(0.0, ss / n - (s / n) * (s / n)) : 0.0; }
};

}  // namespace

DepthSegmentation SegmentRgbdCrop(const RgbdFrame& frame, const cv::Rect& crop_in,
                                  const HoleFillParams& fill, const GraphSegmentParams& P) {
  ValidateParams(fill);
  ValidateParams(P);
  if (frame.depth.type() != CV_32FC1 || frame.rgb.type() != CV_8UC3 ||
      frame.depth.size() != frame.rgb.size())
    throw InputError("SegmentRgbdCrop: frame '" + frame.camera_name +
                     "': need CV_32FC1 depth and CV_8UC3 rgb of one size");
  DepthSegmentation out;
  out.crop = crop_in & cv::Rect(0, 0, frame.depth.cols, frame.depth.rows);
  if (out.crop.width < 2 || out.crop.height < 2) {
    std::ostringstream os;
    os << "the crop " << crop_in.width << "x" << crop_in.height << " at " << crop_in.x << ","
       << crop_in.y << " has less than 2x2 px inside the frame";
    out.reason = os.str();
    return out;
  }
  if (fill.enabled) {
    out.filled_depth = FillDepthHoles(frame.depth, out.crop, fill, &out.sor_iterations, &out.holes_filled);
  } else {
    out.filled_depth = frame.depth(out.crop).clone();
    bool any = false;
    for (int v = 0; v < out.filled_depth.rows; ++v) {
      float* z = out.filled_depth.ptr<float>(v);
      for (int u = 0; u < out.filled_depth.cols; ++u) {
        if (ValidDepth(z[u])) {
          any = true;
        } else {
          z[u] = 0.0f;
          ++out.holes_filled;
        }
      }
    }
    if (!any) out.filled_depth.release();
  }
  if (out.filled_depth.empty()) {
    out.reason = "no depth reading in the crop";
    return out;
  }
  const cv::Rect& c = out.crop;
  cv::Mat f(c.height, c.width, CV_32FC4);
  const float wc = static_cast<float>(P.colour_weight);
  const float wd = static_cast<float>(P.depth_weight / P.depth_unit);
  for (int v = 0; v < c.height; ++v) {
    const cv::Vec3b* rgb = frame.rgb.ptr<cv::Vec3b>(c.y + v) + c.x;
    const float* z = out.filled_depth.ptr<float>(v);
    cv::Vec4f* o = f.ptr<cv::Vec4f>(v);
    for (int u = 0; u < c.width; ++u)
      o[u] = cv::Vec4f(wc * rgb[u][0], wc * rgb[u][1], wc * rgb[u][2], wd * z[u]);
  }
  cv::Ptr<cv::ximgproc::segmentation::GraphSegmentation> gs =
      cv::ximgproc::segmentation::createGraphSegmentation(P.sigma, static_cast<float>(P.k), P.min_size);
  gs->processImage(f, out.labels);

  // Features per segment.
  cv::Mat rgb_f, lab;
  frame.rgb(c).convertTo(rgb_f, CV_32FC3, 1.0 / 255.0);
  cv::cvtColor(rgb_f, lab, cv::COLOR_RGB2Lab);
  struct Acc {
    DepthSegment seg;
    int u0 = 1 << 30, v0 = 1 << 30, u1 = -1, v1 = -1;
    Moments L, A, B, z, zf, hgt, hgtf;
    std::vector<double> heights, heights_f;
  };
  std::map<int, Acc> acc;
  const CameraIntrinsics& k = frame.intrinsics;
  const Eigen::Matrix3d& R = frame.X_BC.linear();
  const double tz = frame.X_BC.translation().z();
  for (int v = 0; v < c.height; ++v) {
    const int* lab_row = out.labels.ptr<int>(v);
    const cv::Vec3f* lrow = lab.ptr<cv::Vec3f>(v);
    const float* zf = out.filled_depth.ptr<float>(v);
    const float* zm = frame.depth.ptr<float>(c.y + v) + c.x;
    for (int u = 0; u < c.width; ++u) {
      Acc& a = acc[lab_row[u]];
      const int fu = c.x + u, fv = c.y + v;
      a.seg.pixels.push_back(fv * frame.depth.cols + fu);
      a.u0 = std::min(a.u0, fu);
      a.v0 = std::min(a.v0, fv);
      a.u1 = std::max(a.u1, fu);
      a.v1 = std::max(a.v1, fv);
      a.L.Add(lrow[u][0]);
      a.A.Add(lrow[u][1]);
      a.B.Add(lrow[u][2]);
      const double height_f = R.row(2).dot(k.Backproject(fu, fv, zf[u])) + tz;
      a.zf.Add(zf[u]);
      a.hgtf.Add(height_f);
      a.heights_f.push_back(height_f);
      if (ValidDepth(zm[u])) {
        const double height = R.row(2).dot(k.Backproject(fu, fv, zm[u])) + tz;
        ++a.seg.depth_pixels;
        a.z.Add(zm[u]);
        a.hgt.Add(height);
        a.heights.push_back(height);
      }
    }
  }
  for (auto& [label, a] : acc) {
    DepthSegment& s = a.seg;
    s.label = label;
    s.bbox = cv::Rect(a.u0, a.v0, a.u1 - a.u0 + 1, a.v1 - a.v0 + 1);
    const bool measured = s.depth_pixels >= 3;
    std::vector<double>& hs = measured ? a.heights : a.heights_f;
    const double range = Quantile(hs, 0.98) - Quantile(hs, 0.02);
    s.features = {static_cast<float>(s.bbox.width), static_cast<float>(s.bbox.height),
                  static_cast<float>(s.pixels.size()), static_cast<float>(a.L.Var()),
                  static_cast<float>(a.A.Var()), static_cast<float>(a.B.Var()),
                  static_cast<float>(measured ? a.z.Var() : a.zf.Var()),
                  static_cast<float>(measured ? a.hgt.Var() : a.hgtf.Var()),
                  static_cast<float>(range)};
    out.segments.push_back(std::move(s));
  }
  std::stable_sort(out.segments.begin(), out.segments.end(),
                   [](const DepthSegment& x, const DepthSegment& y) { return x.pixels.size() > y.pixels.size(); });
  if (out.segments.empty()) out.reason = "graph segmentation gave no segment";
  return out;
}

std::vector<int> LabelSegmentsFromTruth(const DepthSegmentation& seg, const cv::Mat& instance_mask,
                                        double min_purity, double min_coverage) {
  PB_CHECK(instance_mask.type() == CV_16UC1, "LabelSegmentsFromTruth: mask type " << instance_mask.type());
  PB_CHECK(min_purity > 0.0 && min_purity <= 1.0 && min_coverage >= 0.0 && min_coverage <= 1.0,
           "LabelSegmentsFromTruth: purity " << min_purity << ", coverage " << min_coverage);
  std::map<int, int> visible;
  for (int v = 0; v < instance_mask.rows; ++v) {
    const std::uint16_t* row = instance_mask.ptr<std::uint16_t>(v);
    for (int u = 0; u < instance_mask.cols; ++u)
      if (row[u]) ++visible[row[u]];
  }
  std::vector<int> labels;
  for (const DepthSegment& s : seg.segments) {
    std::map<int, int> count;
    for (int idx : s.pixels) {
      const int id = instance_mask.at<std::uint16_t>(idx / instance_mask.cols, idx % instance_mask.cols);
      if (id) ++count[id];
    }
    int best = 0, best_n = 0;
    for (const auto& [id, n] : count)
      if (n > best_n) {
        best = id;
        best_n = n;
      }
    const bool pure = best_n >= min_purity * static_cast<double>(s.pixels.size());
    const bool covers = best && best_n >= min_coverage * visible[best];
    labels.push_back(pure && covers ? 1 : -1);
  }
  return labels;
}

cv::Mat SegmentClassifier::Standardise(const std::array<float, kSegmentFeatureCount>& f) const {
  cv::Mat x(1, kSegmentFeatureCount, CV_32F);
  for (int i = 0; i < kSegmentFeatureCount; ++i)
    x.at<float>(0, i) = (f[static_cast<std::size_t>(i)] - mean_.at<float>(0, i)) / scale_.at<float>(0, i);
  return x;
}

SegmentClassifier SegmentClassifier::Train(
    const std::vector<std::array<float, kSegmentFeatureCount>>& features,
    const std::vector<int>& labels, const SvmTrainParams& p) {
  if (features.size() != labels.size())
    throw InputError("SegmentClassifier::Train: " + std::to_string(features.size()) +
                     " feature rows but " + std::to_string(labels.size()) + " labels");
  int pos = 0, neg = 0;
  for (int l : labels) {
    if (l == 1) ++pos;
    else if (l == -1) ++neg;
    else throw InputError("SegmentClassifier::Train: label " + std::to_string(l) + " (need +1 or -1)");
  }
  if (pos == 0 || neg == 0)
    throw InputError("SegmentClassifier::Train: need both classes, got " + std::to_string(pos) +
                     " graspable and " + std::to_string(neg) + " ungraspable segments");
  PB_CHECK(p.k_fold >= 2 && p.c > 0.0 && p.gamma > 0.0,
           "SvmTrainParams: k_fold " << p.k_fold << ", C " << p.c << ", gamma " << p.gamma);
  const int n = static_cast<int>(features.size());
  SegmentClassifier c;
  cv::Mat X(n, kSegmentFeatureCount, CV_32F), y(n, 1, CV_32S);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < kSegmentFeatureCount; ++j) {
      const float v = features[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      if (!std::isfinite(v))
        throw InputError("SegmentClassifier::Train: feature " + std::string(SegmentFeatureNames()[static_cast<std::size_t>(j)]) +
                         " of row " + std::to_string(i) + " is not finite");
      X.at<float>(i, j) = v;
    }
    y.at<int>(i, 0) = labels[static_cast<std::size_t>(i)];
  }
  c.mean_ = cv::Mat(1, kSegmentFeatureCount, CV_32F);
  c.scale_ = cv::Mat(1, kSegmentFeatureCount, CV_32F);
  for (int j = 0; j < kSegmentFeatureCount; ++j) {
    cv::Scalar m, s;
    cv::meanStdDev(X.col(j), m, s);
    c.mean_.at<float>(0, j) = static_cast<float>(m[0]);
    c.scale_.at<float>(0, j) = static_cast<float>(std::max(s[0], 1e-9));
  }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < kSegmentFeatureCount; ++j)
      X.at<float>(i, j) = (X.at<float>(i, j) - c.mean_.at<float>(0, j)) / c.scale_.at<float>(0, j);
  c.svm_ = cv::ml::SVM::create();
  c.svm_->setType(cv::ml::SVM::C_SVC);
  c.svm_->setKernel(cv::ml::SVM::RBF);
  c.svm_->setC(p.c);
  c.svm_->setGamma(p.gamma);
  c.svm_->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER + cv::TermCriteria::EPS, 10000, 1e-6));
  if (p.balance_classes) {
    // Weights per class in the order of the sorted labels (-1, +1).
    cv::Mat w = (cv::Mat_<double>(2, 1) << static_cast<double>(n) / (2.0 * neg),
                 static_cast<double>(n) / (2.0 * pos));
    c.svm_->setClassWeights(w);
  }
  const cv::Ptr<cv::ml::TrainData> data = cv::ml::TrainData::create(X, cv::ml::ROW_SAMPLE, y);
  const bool ok = p.auto_tune ? c.svm_->trainAuto(data, p.k_fold) : c.svm_->train(data);
  if (!ok || !c.svm_->isTrained()) throw InputError("SegmentClassifier::Train: the SVM did not train");
  // Which sign of the raw output means graspable: read it off a training row.
  for (int i = 0; i < n; ++i) {
    const float cls = c.svm_->predict(X.row(i));
    const float raw = c.svm_->predict(X.row(i), cv::noArray(), cv::ml::StatModel::RAW_OUTPUT);
    if (raw == 0.0f) continue;
    c.sign_ = ((cls > 0) == (raw > 0)) ? 1.0 : -1.0;
    break;
  }
  return c;
}

bool SegmentClassifier::Graspable(const std::array<float, kSegmentFeatureCount>& f) const {
  PB_CHECK(trained(), "SegmentClassifier: not trained");
  for (float v : f)
    if (!std::isfinite(v)) return false;
  return svm_->predict(Standardise(f)) > 0.0f;
}

double SegmentClassifier::Margin(const std::array<float, kSegmentFeatureCount>& f) const {
  PB_CHECK(trained(), "SegmentClassifier: not trained");
  for (float v : f)
    if (!std::isfinite(v)) return -std::numeric_limits<double>::infinity();
  return sign_ * svm_->predict(Standardise(f), cv::noArray(), cv::ml::StatModel::RAW_OUTPUT);
}

void SegmentClassifier::Save(const std::filesystem::path& path) const {
  PB_CHECK(trained(), "SegmentClassifier::Save: not trained");
  cv::FileStorage fs(path.filename().string(), cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "format" << "pickbench-segment-svm" << "version" << 1;
  fs << "features" << "[";
  for (const char* n : SegmentFeatureNames()) fs << n;
  fs << "]";
  fs << "mean" << mean_ << "scale" << scale_ << "sign" << sign_;
  fs << "svm" << "{";
  svm_->write(fs);
  fs << "}";
  WriteFile(path, fs.releaseAndGetString());
}

SegmentClassifier SegmentClassifier::Load(const std::filesystem::path& path) {
  const std::string f = path.string();
  if (!std::filesystem::exists(path))
    throw InputError(f + ": no SVM model file (train one with pickbench train-antipodal)");
  const std::string text = ReadInputFile(path, "SVM model");
  SegmentClassifier c;
  try {
    cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) throw InputError(f + ": cannot read the SVM model");
    if (static_cast<std::string>(fs["format"]) != "pickbench-segment-svm")
      throw InputError(f + ": format: expected 'pickbench-segment-svm'");
    if (static_cast<int>(fs["version"]) != 1) throw InputError(f + ": version: expected 1");
    const cv::FileNode names = fs["features"];
    if (names.size() != static_cast<std::size_t>(kSegmentFeatureCount))
      throw InputError(f + ": features: expected " + std::to_string(kSegmentFeatureCount) + " names");
    int j = 0;
    for (const auto& node : names) {
      if (static_cast<std::string>(node) != SegmentFeatureNames()[static_cast<std::size_t>(j)])
        throw InputError(f + ": features[" + std::to_string(j) + "]: expected " +
                         SegmentFeatureNames()[static_cast<std::size_t>(j)]);
      ++j;
    }
    fs["mean"] >> c.mean_;
    fs["scale"] >> c.scale_;
    c.sign_ = static_cast<double>(fs["sign"]);
    for (const auto& [key, m] : {std::pair<const char*, cv::Mat*>{"mean", &c.mean_}, {"scale", &c.scale_}}) {
      if (m->rows != 1 || m->cols != kSegmentFeatureCount || m->type() != CV_32F)
        throw InputError(f + ": " + key + ": expected a 1 x " + std::to_string(kSegmentFeatureCount) +
                         " float matrix");
      if (cv::checkRange(*m) == false) throw InputError(f + ": " + key + ": not finite");
    }
    for (int i = 0; i < kSegmentFeatureCount; ++i)
      if (!(c.scale_.at<float>(0, i) > 0.0f)) throw InputError(f + ": scale: entries must be > 0");
    if (c.sign_ != 1.0 && c.sign_ != -1.0) throw InputError(f + ": sign: expected 1 or -1");
    c.svm_ = cv::ml::SVM::create();
    c.svm_->read(fs["svm"]);
    if (!c.svm_->isTrained()) throw InputError(f + ": svm: no trained SVM");
    if (c.svm_->getVarCount() != kSegmentFeatureCount)
      throw InputError(f + ": svm: trained on " + std::to_string(c.svm_->getVarCount()) + " features");
  } catch (const cv::Exception& e) {
    throw InputError(f + ": cannot read the SVM model: " + e.what());
  }
  return c;
}

}  // namespace pb
