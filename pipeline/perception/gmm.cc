#include "pipeline/perception/gmm.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>

#include <Eigen/Cholesky>
#include <nlohmann/json.hpp>
#include <opencv2/ml.hpp>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/json_input.h"

namespace pb {
namespace {

constexpr double kLog2Pi = 1.8378770664093453;

std::string Str(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

// ---- Algorithm 1 (hand-written: the paper's pseudocode, line by line) ---------------------

IncrementalClusters IncrementalClustering(const cv::Mat& points, double theta) {
  if (!(theta > 0.0 && std::isfinite(theta)))
    throw InputError("incremental clustering: theta = " + Str(theta) + " must be > 0");
  if (points.channels() != 1 || (points.depth() != CV_32F && points.depth() != CV_64F))
    throw InputError("incremental clustering: points must be N x D CV_32FC1 or CV_64FC1");
  cv::Mat p;
  points.convertTo(p, CV_64F);
  const int n = p.rows, dims = p.cols;
  IncrementalClusters out;
  if (n == 0) {
    out.centres = cv::Mat(0, dims, CV_64F);
    return out;
  }
  if (!cv::checkRange(p)) throw InputError("incremental clustering: points contain NaN or inf");
  std::vector<double> mu;  // K x dims, row-major
  const double theta2 = theta * theta;
  for (int i = 0; i < n; ++i) {
    const double* x = p.ptr<double>(i);
    if (out.k == 0) {  // lines 3-5
      mu.assign(x, x + dims);
      out.sizes.push_back(1);
      out.k = 1;
      continue;
    }
    // Lines 7-8: the nearest centre (squared distances: same argmin and same test).
    int cmin = 0;
    double dmin2 = std::numeric_limits<double>::infinity();
    for (int k = 0; k < out.k; ++k) {
      const double* m = &mu[static_cast<size_t>(k) * dims];
      double d2 = 0.0;
      for (int j = 0; j < dims; ++j) d2 += (x[j] - m[j]) * (x[j] - m[j]);
      if (d2 < dmin2) {
        dmin2 = d2;
        cmin = k;
      }
    }
    if (dmin2 < theta2) {  // lines 9-12
      double* m = &mu[static_cast<size_t>(cmin) * dims];
      const double s = out.sizes[cmin];
      for (int j = 0; j < dims; ++j) m[j] = (s * m[j] + x[j]) / (s + 1.0);
      ++out.sizes[cmin];
    } else {  // line 14
      mu.insert(mu.end(), x, x + dims);
      out.sizes.push_back(1);
      ++out.k;
    }
  }
  out.centres = cv::Mat(out.k, dims, CV_64F, mu.data()).clone();
  return out;
}

// ---- GaussianMixture --------------------------------------------------------------------

GaussianMixture::GaussianMixture(std::vector<double> weights, std::vector<Vec> means,
                                 std::vector<Mat> covs)
    : weights_(std::move(weights)), means_(std::move(means)), covs_(std::move(covs)) {
  if (weights_.empty()) throw InputError("gaussian mixture: no components");
  if (weights_.size() > static_cast<size_t>(kMaxComponents))
    throw InputError("gaussian mixture: " + std::to_string(weights_.size()) +
                     " components, at most " + std::to_string(kMaxComponents));
  if (means_.size() != weights_.size() || covs_.size() != weights_.size())
    throw InputError("gaussian mixture: " + std::to_string(weights_.size()) + " weights, " +
                     std::to_string(means_.size()) + " means and " +
                     std::to_string(covs_.size()) + " covariances");
  double sum = 0.0;
  for (size_t k = 0; k < weights_.size(); ++k) {
    if (!(weights_[k] > 0.0) || !std::isfinite(weights_[k]))
      throw InputError("gaussian mixture: component " + std::to_string(k) + " has weight " +
                       Str(weights_[k]) + " (must be > 0)");
    sum += weights_[k];
  }
  for (double& w : weights_) w /= sum;
  packed_.resize(weights_.size());
  for (size_t k = 0; k < weights_.size(); ++k) {
    const Mat& s = covs_[k];
    if (!means_[k].allFinite() || !s.allFinite())
      throw InputError("gaussian mixture: component " + std::to_string(k) + " is not finite");
    if ((s - s.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1.0 + s.cwiseAbs().maxCoeff()))
      throw InputError("gaussian mixture: covariance " + std::to_string(k) + " is not symmetric");
    const Eigen::LLT<Mat> llt(s);
    if (llt.info() != Eigen::Success || llt.matrixL().toDenseMatrix().diagonal().minCoeff() <= 0)
      throw InputError("gaussian mixture: covariance " + std::to_string(k) +
                       " is not positive definite");
    const Mat inv = llt.solve(Mat::Identity());
    const double logdet = 2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
    Packed& pk = packed_[k];
    pk.mean = {means_[k][0], means_[k][1], means_[k][2]};
    pk.inv = {inv(0, 0), inv(0, 1), inv(0, 2), inv(1, 1), inv(1, 2), inv(2, 2)};
    pk.log_norm = std::log(weights_[k]) - 0.5 * (kDims * kLog2Pi + logdet);
    const Eigen::Matrix2d s2 = s.topLeftCorner<2, 2>();
    const Eigen::Matrix2d inv2 = s2.inverse();
    pk.inv2 = {inv2(0, 0), inv2(0, 1), inv2(1, 1)};
    pk.log_norm2 = std::log(weights_[k]) - 0.5 * (2 * kLog2Pi + std::log(s2.determinant()));
  }
}

double GaussianMixture::LogDensity(const float* x) const {
  // log sum_k exp(a_k) with a_k = log w_k N(x; mu_k, Sigma_k), shifted by the largest a_k.
  double buf[kMaxComponents];
  double amax = -std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < packed_.size(); ++k) {
    const Packed& p = packed_[k];
    const double d0 = x[0] - p.mean[0], d1 = x[1] - p.mean[1], d2 = x[2] - p.mean[2];
    const double m = p.inv[0] * d0 * d0 + p.inv[3] * d1 * d1 + p.inv[5] * d2 * d2 +
                     2.0 * (p.inv[1] * d0 * d1 + p.inv[2] * d0 * d2 + p.inv[4] * d1 * d2);
    buf[k] = p.log_norm - 0.5 * m;
    amax = std::max(amax, buf[k]);
  }
  double sum = 0.0;
  // Terms below e^-40 of the largest change the sum by less than 1e-17: skip their exp.
  for (size_t k = 0; k < packed_.size(); ++k) {
    const double t = buf[k] - amax;
    if (t > -40.0) sum += std::exp(t);
  }
  return amax + std::log(sum);
}

double GaussianMixture::LogDensityColour(const float* x) const {
  double buf[kMaxComponents];
  double amax = -std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < packed_.size(); ++k) {
    const Packed& p = packed_[k];
    const double d0 = x[0] - p.mean[0], d1 = x[1] - p.mean[1];
    const double m = p.inv2[0] * d0 * d0 + 2.0 * p.inv2[1] * d0 * d1 + p.inv2[2] * d1 * d1;
    buf[k] = p.log_norm2 - 0.5 * m;
    amax = std::max(amax, buf[k]);
  }
  double sum = 0.0;
  // Terms below e^-40 of the largest change the sum by less than 1e-17: skip their exp.
  for (size_t k = 0; k < packed_.size(); ++k) {
    const double t = buf[k] - amax;
    if (t > -40.0) sum += std::exp(t);
  }
  return amax + std::log(sum);
}

// ---- Fitting ------------------------------------------------------------------------------

void ValidateGmmTrainParams(const GmmTrainParams& p) {
  auto bad = [](const std::string& s) { throw InputError("gmm training: " + s); };
  if (!(p.theta > 0.0)) bad("theta = " + Str(p.theta) + " must be > 0");
  if (p.max_components < 1 || p.max_components > GaussianMixture::kMaxComponents)
    bad("max_components = " + std::to_string(p.max_components) + " is outside 1..64");
  if (!(p.min_cluster_fraction >= 0.0 && p.min_cluster_fraction < 1.0))
    bad("min_cluster_fraction = " + Str(p.min_cluster_fraction) + " is outside [0, 1)");
  if (p.max_samples < 100) bad("max_samples = " + std::to_string(p.max_samples) + " < 100");
  if (p.em_max_iterations < 1) bad("em_max_iterations must be >= 1");
  if (!(p.em_epsilon > 0.0)) bad("em_epsilon must be > 0");
  if (!(p.min_variance > 0.0)) bad("min_variance = " + Str(p.min_variance) + " must be > 0");
  if (p.min_samples < 4) bad("min_samples must be >= 4");
}

GaussianMixture FitGaussianMixture(const cv::Mat& samples, const GmmTrainParams& params,
                                   const std::string& what, GmmFitReport* report) {
  ValidateGmmTrainParams(params);
  if (samples.type() != CV_32FC1 || (samples.cols != 3 && !samples.empty()))
    throw InputError(what + ": samples must be N x 3 CV_32FC1");
  // Usable rows, thinned evenly to at most max_samples (deterministic).
  std::vector<int> rows;
  rows.reserve(static_cast<size_t>(samples.rows));
  for (int i = 0; i < samples.rows; ++i) {
    const float* r = samples.ptr<float>(i);
    if (std::isfinite(r[0]) && std::isfinite(r[1]) && std::isfinite(r[2])) rows.push_back(i);
  }
  if (static_cast<int>(rows.size()) < params.min_samples)
    throw InputError(what + ": only " + std::to_string(rows.size()) +
                     " usable training pixels (need " + std::to_string(params.min_samples) + ")");
  const int n = std::min<int>(static_cast<int>(rows.size()), params.max_samples);
  cv::Mat x(n, 3, CV_64F);
  for (int i = 0; i < n; ++i) {
    const int src = rows[static_cast<size_t>(static_cast<long long>(i) * rows.size() / n)];
    const float* r = samples.ptr<float>(src);
    for (int j = 0; j < 3; ++j) x.at<double>(i, j) = r[j];
  }

  // Seeds: Algorithm 1, then the largest clusters (at most max_components, none smaller than
  // min_cluster_fraction of the samples, at least one).
  const IncrementalClusters clusters = IncrementalClustering(x, params.theta);
  std::vector<int> order(static_cast<size_t>(clusters.k));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return clusters.sizes[a] > clusters.sizes[b]; });
  const double min_size = params.min_cluster_fraction * n;
  int k = 0;
  while (k < static_cast<int>(order.size()) && k < params.max_components &&
         (k == 0 || clusters.sizes[order[k]] >= min_size))
    ++k;
  // EM needs more samples than components with room to spare.
  k = std::max(1, std::min(k, n / 4));
  cv::Mat means0(k, 3, CV_64F);
  for (int i = 0; i < k; ++i) clusters.centres.row(order[i]).copyTo(means0.row(i));

  cv::Ptr<cv::ml::EM> em = cv::ml::EM::create();
  em->setClustersNumber(k);
  em->setCovarianceMatrixType(cv::ml::EM::COV_MAT_GENERIC);
  em->setTermCriteria(cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS,
                                       params.em_max_iterations, params.em_epsilon));
  cv::Mat log_likelihoods;
  bool ok = false;
  try {
    ok = em->trainE(x, means0, cv::noArray(), cv::noArray(), log_likelihoods);
  } catch (const cv::Exception& e) {
    throw InputError(what + ": EM failed: " + e.what());
  }
  if (!ok) throw InputError(what + ": EM did not converge to a model");
  const cv::Mat w = em->getWeights();
  const cv::Mat mu = em->getMeans();
  std::vector<cv::Mat> covs;
  em->getCovs(covs);
  std::vector<double> weights;
  std::vector<GaussianMixture::Vec> means;
  std::vector<GaussianMixture::Mat> cov;
  for (int i = 0; i < k; ++i) {
    const double wi = w.at<double>(0, i);
    if (!(wi > 1e-9)) continue;  // a component EM emptied
    weights.push_back(wi);
    means.emplace_back(mu.at<double>(i, 0), mu.at<double>(i, 1), mu.at<double>(i, 2));
    GaussianMixture::Mat s;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) s(r, c) = covs[i].at<double>(r, c);
    s = 0.5 * (s + s.transpose()).eval();
    s.diagonal().array() += params.min_variance;
    cov.push_back(s);
  }
  if (weights.empty()) throw InputError(what + ": EM left no component");
  GaussianMixture gm(std::move(weights), std::move(means), std::move(cov));
  if (report != nullptr) {
    report->samples = n;
    report->algorithm1_clusters = clusters.k;
    report->components = gm.size();
    report->em_iterations_cap = params.em_max_iterations;
    report->log_likelihood = log_likelihoods.empty() ? 0.0 : cv::mean(log_likelihoods)[0];
  }
  return gm;
}

// ---- Model set and file -------------------------------------------------------------------

const GmmObjectModel& GmmModelSet::Get(const std::string& name) const {
  const auto it = objects.find(name);
  if (it != objects.end()) return it->second;
  std::ostringstream os;
  os << "gmm models: no model for object '" << name << "' (models:";
  for (const auto& kv : objects) os << " " << kv.first;
  if (objects.empty()) os << " none";
  os << ")";
  throw InputError(os.str());
}

std::vector<std::string> GmmModelSet::Names() const {
  std::vector<std::string> out;
  for (const auto& kv : objects) out.push_back(kv.first);
  return out;
}

namespace {

using nlohmann::json;

json MixtureToJson(const GaussianMixture& g) {
  json j;
  j["weights"] = g.weights();
  json means = json::array(), covs = json::array();
  for (int k = 0; k < g.size(); ++k) {
    const auto& m = g.means()[k];
    means.push_back({m[0], m[1], m[2]});
    const auto& s = g.covariances()[k];
    json c = json::array();
    for (int r = 0; r < 3; ++r) c.push_back({s(r, 0), s(r, 1), s(r, 2)});
    covs.push_back(c);
  }
  j["means"] = means;
  j["covariances"] = covs;
  return j;
}

json FitToJson(const GmmFitReport& f) {
  return json{{"samples", f.samples},
              {"algorithm1_clusters", f.algorithm1_clusters},
              {"components", f.components},
              {"mean_log_likelihood", f.log_likelihood}};
}

// Reads the model file with the path of every key in the error messages.
class Reader {
 public:
  explicit Reader(std::filesystem::path file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    throw InputError(file_.string() + ": key '" + key + "': " + what);
  }
  const json& Member(const json& obj, const std::string& parent, const std::string& name) const {
    const std::string key = parent.empty() ? name : parent + "." + name;
    if (!obj.is_object()) Fail(parent, "expected an object");
    const auto it = obj.find(name);
    if (it == obj.end()) Fail(key, "missing");
    return *it;
  }
  double Number(const json& v, const std::string& key) const {
    if (!v.is_number()) Fail(key, "expected a number, got " + std::string(v.type_name()));
    const double d = v.get<double>();
    if (!std::isfinite(d)) Fail(key, "not finite");
    return d;
  }
  double NumberAt(const json& obj, const std::string& parent, const std::string& name) const {
    return Number(Member(obj, parent, name), parent + "." + name);
  }
  std::vector<double> Numbers(const json& v, const std::string& key, size_t expect) const {
    if (!v.is_array()) Fail(key, "expected an array, got " + std::string(v.type_name()));
    if (expect > 0 && v.size() != expect)
      Fail(key, "expected " + std::to_string(expect) + " numbers, got " + std::to_string(v.size()));
    std::vector<double> out;
    for (size_t i = 0; i < v.size(); ++i)
      out.push_back(Number(v[i], key + "[" + std::to_string(i) + "]"));
    return out;
  }
  GaussianMixture Mixture(const json& v, const std::string& key) const {
    const std::vector<double> w = Numbers(Member(v, key, "weights"), key + ".weights", 0);
    if (w.empty()) Fail(key + ".weights", "no components");
    const json& jm = Member(v, key, "means");
    const json& jc = Member(v, key, "covariances");
    if (!jm.is_array() || jm.size() != w.size())
      Fail(key + ".means", "expected " + std::to_string(w.size()) + " means of 3 numbers");
    if (!jc.is_array() || jc.size() != w.size())
      Fail(key + ".covariances", "expected " + std::to_string(w.size()) + " 3x3 matrices");
    std::vector<GaussianMixture::Vec> means;
    std::vector<GaussianMixture::Mat> covs;
    for (size_t k = 0; k < w.size(); ++k) {
      const std::string mk = key + ".means[" + std::to_string(k) + "]";
      const auto m = Numbers(jm[k], mk, 3);
      means.emplace_back(m[0], m[1], m[2]);
      const std::string ck = key + ".covariances[" + std::to_string(k) + "]";
      if (!jc[k].is_array() || jc[k].size() != 3) Fail(ck, "expected 3 rows of 3 numbers");
      GaussianMixture::Mat s;
      for (int r = 0; r < 3; ++r) {
        const auto row = Numbers(jc[k][r], ck + "[" + std::to_string(r) + "]", 3);
        for (int c = 0; c < 3; ++c) s(r, c) = row[c];
      }
      covs.push_back(s);
    }
    try {
      return GaussianMixture(w, means, covs);
    } catch (const InputError& e) {
      Fail(key, e.what());
    }
  }

 private:
  std::filesystem::path file_;
};

}  // namespace

void GmmModelSet::Save(const std::filesystem::path& path) const {
  json j;
  j["format"] = "pickbench-gmm-models";
  j["version"] = 1;
  j["features"] = {{"hue_offset", features.hue_offset}, {"curvature_max", features.curvature_max}};
  json objs = json::object();
  for (const auto& [name, m] : objects) {
    if (m.target.empty() || m.background.empty())
      throw InputError("gmm models: object '" + name + "' is not trained; nothing to save");
    objs[name] = {{"prior_target", m.prior_target},
                  {"frames", m.frames},
                  {"target_pixels", m.target_pixels},
                  {"background_pixels", m.background_pixels},
                  {"target_fit", FitToJson(m.target_fit)},
                  {"background_fit", FitToJson(m.background_fit)},
                  {"target", MixtureToJson(m.target)},
                  {"background", MixtureToJson(m.background)}};
    if (!m.appearance.empty()) objs[name]["appearance"] = json::parse(m.appearance);
  }
  j["objects"] = objs;
  WriteFileAtomically(path, j.dump(1) + "\n");  // checked: IoError naming the path and the errno
}

GmmModelSet GmmModelSet::Load(const std::filesystem::path& path) {
  // A regular file within the size limit (a FIFO or /dev/zero is refused at once).
  const std::string text = ReadInputFile(path, "gmm model file");
  json j;
  try {
    j = ParseJsonInput(text, path.string());
  } catch (const json::parse_error& e) {
    throw InputError(path.string() + ": not valid JSON: " + e.what());
  }
  const Reader rd(path);
  if (!j.is_object()) rd.Fail("", "the file must hold a JSON object");
  const json& fmt = rd.Member(j, "", "format");
  if (!fmt.is_string() || fmt.get<std::string>() != "pickbench-gmm-models")
    rd.Fail("format", "expected \"pickbench-gmm-models\"");
  const double version = rd.NumberAt(j, "", "version");
  if (version != 1) rd.Fail("version", "unsupported version " + Str(version) + " (expected 1)");
  GmmModelSet set;
  const json& jf = rd.Member(j, "", "features");
  set.features.hue_offset = rd.NumberAt(jf, "features", "hue_offset");
  set.features.curvature_max = rd.NumberAt(jf, "features", "curvature_max");
  try {
    ValidateFeatureParams(set.features);
  } catch (const InputError& e) {
    rd.Fail("features", e.what());
  }
  const json& jo = rd.Member(j, "", "objects");
  if (!jo.is_object()) rd.Fail("objects", "expected an object of object names");
  for (auto it = jo.begin(); it != jo.end(); ++it) {
    const std::string key = "objects." + it.key();
    const json& o = it.value();
    GmmObjectModel m;
    m.name = it.key();
    m.features = set.features;
    m.prior_target = rd.NumberAt(o, key, "prior_target");
    if (!(m.prior_target > 0.0 && m.prior_target < 1.0))
      rd.Fail(key + ".prior_target", "must be in (0, 1), got " + Str(m.prior_target));
    if (o.contains("frames")) m.frames = static_cast<int>(rd.NumberAt(o, key, "frames"));
    if (o.contains("target_pixels"))
      m.target_pixels = static_cast<long long>(rd.NumberAt(o, key, "target_pixels"));
    if (o.contains("background_pixels"))
      m.background_pixels = static_cast<long long>(rd.NumberAt(o, key, "background_pixels"));
    if (o.contains("appearance")) {
      if (!o["appearance"].is_object()) rd.Fail(key + ".appearance", "expected an object");
      m.appearance = o["appearance"].dump();
    }
    m.target = rd.Mixture(rd.Member(o, key, "target"), key + ".target");
    m.background = rd.Mixture(rd.Member(o, key, "background"), key + ".background");
    m.target_fit.components = m.target.size();
    m.background_fit.components = m.background.size();
    set.objects.emplace(m.name, std::move(m));
  }
  return set;
}

// ---- Trainer ------------------------------------------------------------------------------

GmmTrainer::GmmTrainer(GmmTrainerParams params) : params_(params) {
  ValidateGmmTrainParams(params_.fit);
  ValidateFeatureParams(params_.features);
  if (params_.max_target_pixels_per_frame < 1 || params_.max_background_pixels_per_frame < 1)
    throw InputError("gmm trainer: max pixels per frame must be >= 1");
}

GmmTrainer::FrameStats GmmTrainer::AddFrame(const RgbdFrame& frame, const cv::Rect& box,
                                            const std::string& object,
                                            const cv::Mat& target_mask,
                                            const cv::Mat& curvature) {
  if (object.empty()) throw InputError("gmm trainer: empty object name");
  if (target_mask.type() != CV_8UC1 || target_mask.size() != frame.depth.size())
    throw InputError("gmm trainer: the target mask of '" + object +
                     "' must be CV_8UC1 of the frame size");
  if (curvature.empty())
    throw InputError("gmm trainer: frame of '" + object + "' has no curvature image");
  const PixelFeatures f = ExtractFeatures(frame, box, curvature, params_.features);
  FrameStats st;
  std::vector<int> tgt, bg;
  for (int i = 0; i < f.values.rows; ++i) {
    if (!std::isfinite(f.values.at<float>(i, 2))) continue;
    (target_mask.at<uchar>(f.pixels[i]) != 0 ? tgt : bg).push_back(i);
  }
  st.target_pixels = static_cast<int>(tgt.size());
  st.background_pixels = static_cast<int>(bg.size());
  Samples& s = samples_[object];
  auto keep = [&](const std::vector<int>& idx, int cap, std::vector<float>& dst) {
    const size_t n = std::min<size_t>(idx.size(), static_cast<size_t>(cap));
    for (size_t i = 0; i < n; ++i) {
      const float* r = f.values.ptr<float>(idx[i * idx.size() / n]);
      dst.insert(dst.end(), r, r + 3);
    }
    return static_cast<int>(n);
  };
  st.target_kept = keep(tgt, params_.max_target_pixels_per_frame, s.target);
  st.background_kept = keep(bg, params_.max_background_pixels_per_frame, s.background);
  s.target_seen += st.target_pixels;
  s.background_seen += st.background_pixels;
  ++s.frames;
  return st;
}

std::vector<std::string> GmmTrainer::Objects() const {
  std::vector<std::string> out;
  for (const auto& kv : samples_) out.push_back(kv.first);
  return out;
}

int GmmTrainer::Frames(const std::string& object) const {
  const auto it = samples_.find(object);
  return it == samples_.end() ? 0 : it->second.frames;
}

GmmObjectModel GmmTrainer::Train(const std::string& object) const {
  const auto it = samples_.find(object);
  if (it == samples_.end()) throw InputError("gmm trainer: no training frames of '" + object + "'");
  const Samples& s = it->second;
  GmmObjectModel m;
  m.name = object;
  m.features = params_.features;
  m.frames = s.frames;
  m.target_pixels = s.target_seen;
  m.background_pixels = s.background_seen;
  if (s.target_seen == 0 || s.background_seen == 0)
    throw InputError("gmm trainer: '" + object + "' has " + std::to_string(s.target_seen) +
                     " target and " + std::to_string(s.background_seen) +
                     " background pixels in its training boxes; both classes are needed");
  m.prior_target = static_cast<double>(s.target_seen) /
                   static_cast<double>(s.target_seen + s.background_seen);
  auto as_mat = [](const std::vector<float>& v) {
    return cv::Mat(static_cast<int>(v.size() / 3), 3, CV_32FC1, const_cast<float*>(v.data()));
  };
  m.target = FitGaussianMixture(as_mat(s.target), params_.fit, "gmm '" + object + "' target",
                                &m.target_fit);
  m.background = FitGaussianMixture(as_mat(s.background), params_.fit,
                                    "gmm '" + object + "' background", &m.background_fit);
  return m;
}

GmmModelSet GmmTrainer::TrainAll() const {
  GmmModelSet set;
  set.features = params_.features;
  for (const auto& kv : samples_) set.objects.emplace(kv.first, Train(kv.first));
  return set;
}

// ---- Classification -----------------------------------------------------------------------

TargetSegmentation SegmentTarget(const GmmObjectModel& model, const RgbdFrame& frame,
                                 const cv::Rect& box, const cv::Mat& curvature,
                                 const SegmentParams& params) {
  if (model.target.empty() || model.background.empty())
    throw InputError("gmm segment: the model of '" + model.name + "' is not trained");
  const double prior = params.prior_target.value_or(model.prior_target);
  if (!(prior > 0.0 && prior < 1.0))
    throw InputError("gmm segment: prior_target = " + Str(prior) + " must be in (0, 1)");
  if (!(params.threshold > 0.0 && params.threshold < 1.0))
    throw InputError("gmm segment: threshold = " + Str(params.threshold) + " must be in (0, 1)");
  const PixelFeatures f = ExtractFeatures(frame, box, curvature, model.features);
  TargetSegmentation out;
  out.mask = cv::Mat::zeros(frame.depth.size(), CV_8UC1);
  out.p_target = cv::Mat(frame.depth.size(), CV_32FC1,
                         cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  // P_target = 1 / (1 + exp(L)), L = log(pi_b p_b) - log(pi_t p_t); target iff P > threshold
  // iff L < log((1 - threshold) / threshold).
  const double log_prior_ratio = std::log((1.0 - prior) / prior);
  const double l_max = std::log((1.0 - params.threshold) / params.threshold);
  for (int i = 0; i < f.values.rows; ++i) {
    const float* x = f.values.ptr<float>(i);
    double l;
    if (std::isfinite(x[2])) {
      l = model.background.LogDensity(x) - model.target.LogDensity(x);
    } else {
      l = model.background.LogDensityColour(x) - model.target.LogDensityColour(x);
      ++out.colour_only;
    }
    l += log_prior_ratio;
    const cv::Point& px = f.pixels[i];
    out.p_target.at<float>(px) = static_cast<float>(1.0 / (1.0 + std::exp(std::min(l, 700.0))));
    if (l < l_max) {
      out.mask.at<uchar>(px) = 255;
      ++out.target;
    }
  }
  out.classified = f.values.rows;
  if (out.classified == 0) {
    std::ostringstream os;
    os << "gmm segment: no pixel with valid depth in the box " << box << " of '" << model.name
       << "'";
    out.reason = os.str();
  }
  return out;
}

}  // namespace pb
