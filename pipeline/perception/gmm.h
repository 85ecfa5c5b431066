// The main paper's GMM stage (section 2.2.2, Algorithm 1): per object, one Gaussian mixture of
// the target's pixels and one of the background pixels inside the detector's box, over the
// features (h, s, d) of features.h; a pixel is target when
//     P_target = pi_t p_t(x) / (pi_t p_t(x) + pi_b p_b(x)) > 0.5,
// i.e. the posterior of the target class (equation 3 with both classes' posteriors written
// by Bayes' rule). The priors pi_t and pi_b = 1 - pi_t are the fraction of target and
// background pixels in the training boxes (stored in the model; SegmentParams can override
// them, e.g. 0.5 for the plain likelihood ratio). The number of components and their seeds
// come from Algorithm 1 (incremental clustering with threshold theta), then EM (OpenCV's
// cv::ml::EM::trainE, full covariances) refines them.
//
// Hand-written here (no library has them): Algorithm 1, and the per-pixel evaluation of the
// mixture densities with precomputed inverse covariances (cv::ml::EM::predict2 is one virtual
// call and allocation per sample, too slow for a 200 x 200 box in a few ms).
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pipeline/perception/features.h"
#include "pipeline/core/rgbd_frame.h"

namespace pb {

// ---- Algorithm 1 -------------------------------------------------------------------------

struct IncrementalClusters {
  int k = 0;                  // number of clusters K
  cv::Mat centres;            // K x D CV_64FC1, cluster means mu_k in the order they were made
  std::vector<int> sizes;     // S_k, points assigned to each cluster
};

// Algorithm 1 of the paper, exactly: the points are visited in row order; the first opens a
// cluster; each next point joins the nearest centre (Euclidean) when that distance is
// < theta, updating the centre to the running mean, else it opens a new cluster.
// points: N x D, CV_32FC1 or CV_64FC1, no NaN; theta > 0. Throws pb::InputError otherwise.
IncrementalClusters IncrementalClustering(const cv::Mat& points, double theta);

// ---- Gaussian mixtures over (h, s, d) ----------------------------------------------------

class GaussianMixture {
 public:
  static constexpr int kDims = 3;
  static constexpr int kMaxComponents = 64;
  using Vec = Eigen::Vector3d;
  using Mat = Eigen::Matrix3d;

  GaussianMixture() = default;
  // Weights > 0 (normalised here to sum 1), covariances symmetric positive definite; throws
  // pb::InputError naming the component otherwise.
  GaussianMixture(std::vector<double> weights, std::vector<Vec> means, std::vector<Mat> covs);

  int size() const { return static_cast<int>(weights_.size()); }
  bool empty() const { return weights_.empty(); }
  const std::vector<double>& weights() const { return weights_; }
  const std::vector<Vec>& means() const { return means_; }
  const std::vector<Mat>& covariances() const { return covs_; }

  // log p(h, s, d). The mixture must not be empty.
  double LogDensity(const float* x) const;
  // log p(h, s) with d marginalised out, for pixels whose curvature is unknown.
  double LogDensityColour(const float* x) const;

 private:
  // Per component: the packed upper triangle of the inverse covariance and
  // log w - 0.5 log det(2 pi Sigma), for the full and the (h, s) marginal Gaussian.
  struct Packed {
    std::array<double, 3> mean;
    std::array<double, 6> inv;   // xx xy xz yy yz zz
    double log_norm;
    std::array<double, 3> inv2;  // xx xy yy of the (h, s) marginal
    double log_norm2;
  };
  std::vector<double> weights_;
  std::vector<Vec> means_;
  std::vector<Mat> covs_;
  std::vector<Packed> packed_;
};

struct GmmTrainParams {
  double theta = 0.1;            // Algorithm 1 distance threshold in feature units
  int max_components = 8;        // cap on K: the largest clusters of Algorithm 1 seed EM
  double min_cluster_fraction = 0.002;  // clusters with fewer points seed nothing
  // Per mixture; more samples are thinned evenly. cv::ml::EM costs about 2 us per sample,
  // component and iteration on one core, so 10000 samples train in about half a second.
  int max_samples = 10000;
  int em_max_iterations = 100;
  // EM stops when the total log-likelihood gains less than this fraction of itself.
  double em_epsilon = 1e-3;
  double min_variance = 1e-4;    // added to each covariance's diagonal after EM (std 0.01)
  int min_samples = 30;          // fewer training samples in a class is an error
};
void ValidateGmmTrainParams(const GmmTrainParams& params);

struct GmmFitReport {
  int samples = 0;               // used for this mixture (after thinning)
  int algorithm1_clusters = 0;   // K found by Algorithm 1 before the cap
  int components = 0;            // K of the fitted mixture
  int em_iterations_cap = 0;
  double log_likelihood = 0.0;   // mean per sample after EM
};

// Fits one mixture to N x 3 CV_32FC1 samples (rows with NaN are skipped): Algorithm 1 seeds
// (capped, see GmmTrainParams), then EM. Throws pb::InputError when there are fewer than
// params.min_samples usable rows, or when EM fails (with what), naming `what`.
GaussianMixture FitGaussianMixture(const cv::Mat& samples, const GmmTrainParams& params,
                                   const std::string& what, GmmFitReport* report = nullptr);

// ---- Models per object, and the model file -----------------------------------------------

struct GmmObjectModel {
  std::string name;
  GaussianMixture target;
  GaussianMixture background;
  double prior_target = 0.5;     // pi_t, fraction of target pixels in the training boxes
  FeatureParams features;        // how h, s, d were computed in training
  // What the model was trained from (informative; written to the file).
  int frames = 0;
  long long target_pixels = 0;       // valid pixels seen in training boxes, before thinning
  long long background_pixels = 0;
  GmmFitReport target_fit, background_fit;
  // The object it was trained on (compact JSON: shape, sizes, colours, texture, mesh digest;
  // pipeline/campaign/object_library.h ObjectAppearance), "" in files written before it was
  // recorded. A model serves an object of the same name only when the two agree.
  std::string appearance;
};

// All objects of one object set, saved as one JSON file:
//   {"format": "pickbench-gmm-models", "version": 1,
//    "features": {"hue_offset": 0.5, "curvature_max": 50},
//    "objects": {"red_box": {"prior_target": p, "frames": n, ...,
//                            "target": {"weights": [...], "means": [[h, s, d], ...],
//                                       "covariances": [[[3x3]], ...]},
//                            "background": {...}}, ...}}
class GmmModelSet {
 public:
  FeatureParams features;
  std::map<std::string, GmmObjectModel> objects;

  bool Contains(const std::string& name) const { return objects.count(name) > 0; }
  // Throws pb::InputError naming the unknown object and the known ones.
  const GmmObjectModel& Get(const std::string& name) const;
  std::vector<std::string> Names() const;

  // Throws pb::InputError with the path when the file cannot be written.
  void Save(const std::filesystem::path& path) const;
  // Throws pb::InputError naming the file and the key (e.g. "objects.red_box.target.means")
  // for a missing file, bad JSON, a missing or mistyped key, or invalid numbers.
  static GmmModelSet Load(const std::filesystem::path& path);
};

// Accumulates labelled pixels from training frames, then trains every object's pair of
// mixtures. Memory stays bounded: each frame contributes at most max_*_pixels_per_frame
// pixels per class, picked evenly over the box in row order (deterministic: the same frames
// give the same model).
struct GmmTrainerParams {
  GmmTrainParams fit;
  FeatureParams features;
  int max_target_pixels_per_frame = 1500;
  int max_background_pixels_per_frame = 1500;
};

class GmmTrainer {
 public:
  explicit GmmTrainer(GmmTrainerParams params = {});

  struct FrameStats {
    int target_pixels = 0;      // usable pixels (valid depth and curvature) in the box
    int background_pixels = 0;
    int target_kept = 0;        // kept after per-frame thinning
    int background_kept = 0;
  };
  // box: the detector's box of the object (clipped to the frame); target_mask: CV_8UC1 frame
  // sized, nonzero = the object's pixels; curvature: CV_32FC1 frame sized (1/m, NaN unknown).
  // Pixels without depth or curvature are skipped. Throws pb::InputError for wrong types or
  // sizes, an empty object name, or a box outside the frame.
  FrameStats AddFrame(const RgbdFrame& frame, const cv::Rect& box, const std::string& object,
                      const cv::Mat& target_mask, const cv::Mat& curvature);

  std::vector<std::string> Objects() const;
  int Frames(const std::string& object) const;

  // Trains one object / all objects. Throws pb::InputError naming the object when it has no
  // frames or too few pixels of a class.
  GmmObjectModel Train(const std::string& object) const;
  GmmModelSet TrainAll() const;

 private:
  struct Samples {
    std::vector<float> target, background;  // packed h, s, d
    long long target_seen = 0, background_seen = 0;
    int frames = 0;
  };
  GmmTrainerParams params_;
  std::map<std::string, Samples> samples_;
};

// ---- Classification ----------------------------------------------------------------------

struct SegmentParams {
  std::optional<double> prior_target;  // in (0, 1); empty: the model's training prior
  double threshold = 0.5;              // P_target above it is target (the paper's 0.5)
};

struct TargetSegmentation {
  cv::Mat mask;        // CV_8UC1 frame sized: 255 target, 0 background or not classified
  cv::Mat p_target;    // CV_32FC1 frame sized: P_target, NaN where not classified
  int classified = 0;  // pixels of the box with valid depth (all of them are classified)
  int colour_only = 0; // of those, classified on (h, s) alone because the curvature is NaN
  int target = 0;      // pixels marked target
  std::string reason;  // non-empty when nothing could be classified (e.g. no depth in box)
};

// Classifies every pixel of `box` (clipped to the frame) with valid depth. Pixels whose
// curvature is NaN use the (h, s) marginals of both mixtures. Throws pb::InputError for bad
// images or a box that misses the frame (see ExtractFeatures), or an untrained model.
TargetSegmentation SegmentTarget(const GmmObjectModel& model, const RgbdFrame& frame,
                                 const cv::Rect& box, const cv::Mat& curvature,
                                 const SegmentParams& params = {});

}  // namespace pb
