// Depth segmentation of Rao et al. ("Grasping novel objects with depth segmentation"):
//   section III: missing depth filled by successive over-relaxation (SOR), starting from zero,
//                until the filled values stop changing;
//   section IV:  Felzenszwalb-Huttenlocher graph segmentation on F = (R, G, B, depth) with the
//                boundary test ||W^T (F(p_i) - F(p_j))|| > tau, W = (0.1, 0.1, 0.1, 0.7);
//   section V:   per-segment features (2-D width, height, area; variance of L, a, b; variance
//                of depth, variance and range of height in the robot frame) and an RBF SVM that
//                says which segments are graspable objects.
// The graph segmentation is OpenCV ximgproc's; the weights are applied by scaling the
// channels, which makes its L2 edge weight exactly the paper's weighted norm. SOR, the
// features and the labelling from truth masks are hand-written (no Debian library has them).
//
// Frames and units: pixels of the frame (indices v * width + u), depth in metres, heights in
// the robot base frame B (z up). Data problems are reasons; bad parameters throw CheckError.
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/ml.hpp>

#include "pipeline/core/rgbd_frame.h"

namespace pb {

struct HoleFillParams {
  // Off: missing depth enters the segmentation as 0 m (a value of its own, so holes become
  // their own segments) instead of being filled. The refine stage's prompt segmentation runs
  // without filling (the shape-matching paper segments colour only and drops missing depth).
  bool enabled = true;
  double omega = 1.9;          // SOR relaxation factor, in (0, 2); 1 is Gauss-Seidel (chosen)
  double tolerance = 1e-4;     // m: stop when no filled value changes by more than this
  int max_iterations = 2000;   // then stop anyway (reported)
};

// Fills the pixels of `depth` (CV_32FC1, m) without a valid reading (NaN, <= 0) inside `roi`
// by SOR on the discrete Laplace equation (4-neighbours inside roi). Returns the roi-sized
// filled depth; `iterations` gets the sweeps used, `holes` the number of filled pixels.
// Throws CheckError on bad params or an roi outside the image; an roi without any valid
// reading returns an empty Mat.
cv::Mat FillDepthHoles(const cv::Mat& depth, const cv::Rect& roi, const HoleFillParams& params = {},
                       int* iterations = nullptr, int* holes = nullptr);

struct GraphSegmentParams {
  // Paper section IV: weights of the colour channels (0-255 each) and of depth.
  double colour_weight = 0.1;
  double depth_weight = 0.7;
  // Depth enters in these units (m): 0.001 = millimetres, so a 1 cm step weighs 7 and a
  // colour step of 70 levels weighs 7 (the paper gives no units; chosen).
  double depth_unit = 0.001;
  // Felzenszwalb-Huttenlocher parameters (cv::ximgproc::segmentation): Gaussian smoothing
  // (px), the threshold constant k of tau = k / |C|, the smallest segment. Chosen on ray-cast
  // and rendered bins (FH's paper uses 0.8, 300 and 20 on 8-bit colour; with the weights the
  // feature steps here are about a tenth of those, and sigma 0.8 over-segments noisy depth).
  double sigma = 0.5;
  double k = 150.0;
  int min_size = 60;            // px
};

// One segment of a crop and its features.
inline constexpr int kSegmentFeatureCount = 9;
// Names of the features, in order (the SVM model file stores them).
const std::array<const char*, kSegmentFeatureCount>& SegmentFeatureNames();

struct DepthSegment {
  int label = 0;                 // value in DepthSegmentation::labels
  std::vector<int> pixels;       // frame-wide pixel indices
  cv::Rect bbox;                 // px, frame coordinates
  int depth_pixels = 0;          // pixels with a measured (not filled) depth
  // width px, height px, area px; var L, var a, var b (CIELAB, L 0-100); var depth m^2,
  // var height m^2, range of height m (2-98 % quantiles).
  std::array<float, kSegmentFeatureCount> features{};
};

struct DepthSegmentation {
  cv::Rect crop;                 // the region that was segmented (frame coordinates)
  cv::Mat filled_depth;          // crop-sized CV_32FC1, m
  cv::Mat labels;                // crop-sized CV_32SC1, segment labels
  std::vector<DepthSegment> segments;  // largest first
  int holes_filled = 0, sor_iterations = 0;
  std::string reason;            // why there is nothing (empty when there are segments)
  bool ok() const { return reason.empty(); }
};

// Hole filling, graph segmentation and features of the pixels of `crop` (clipped to the
// frame). Throws InputError for a malformed frame (types), CheckError for bad params.
DepthSegmentation SegmentRgbdCrop(const RgbdFrame& frame, const cv::Rect& crop,
                                  const HoleFillParams& fill = {},
                                  const GraphSegmentParams& params = {});

void ValidateParams(const HoleFillParams& params);
void ValidateParams(const GraphSegmentParams& params);

// Training labels from a truth instance mask (CV_16UC1, frame sized): a segment is a
// graspable object (+1) when at least `min_purity` of its pixels belong to one object (the
// paper's 70 % overlap) and they cover at least `min_coverage` of that object's visible
// pixels; otherwise -1 (bin walls, floor, specks, pieces spanning several objects).
std::vector<int> LabelSegmentsFromTruth(const DepthSegmentation& seg, const cv::Mat& instance_mask,
                                        double min_purity = 0.7, double min_coverage = 0.25);

struct SvmTrainParams {
  // cv::ml::SVM C_SVC with an RBF kernel (paper section V). With auto_tune, C and gamma come
  // from OpenCV's k-fold grid search (trainAuto); otherwise the values below.
  bool auto_tune = true;
  int k_fold = 5;
  double c = 10.0;
  double gamma = 0.1;            // on standardised features
  bool balance_classes = true;   // class weights inversely proportional to the class sizes
};

// Standardisation + RBF SVM: which segments are graspable.
class SegmentClassifier {
 public:
  SegmentClassifier() = default;
  // Trains on rows of features (N x kSegmentFeatureCount) and labels (+1 / -1). Throws
  // InputError when a class is missing or the sizes disagree.
  static SegmentClassifier Train(const std::vector<std::array<float, kSegmentFeatureCount>>& features,
                                 const std::vector<int>& labels, const SvmTrainParams& params = {});

  bool trained() const { return svm_ && svm_->isTrained(); }
  // True: graspable. Throws CheckError when untrained.
  bool Graspable(const std::array<float, kSegmentFeatureCount>& features) const;
  // Signed distance to the decision boundary (> 0 graspable), for ranking.
  double Margin(const std::array<float, kSegmentFeatureCount>& features) const;

  // OpenCV FileStorage (YAML): format, version, features, mean, scale, sign, svm.
  void Save(const std::filesystem::path& path) const;
  // Errors name the file and what is wrong.
  static SegmentClassifier Load(const std::filesystem::path& path);

  double c() const { return svm_ ? svm_->getC() : 0.0; }
  double gamma() const { return svm_ ? svm_->getGamma() : 0.0; }

 private:
  cv::Mat Standardise(const std::array<float, kSegmentFeatureCount>& f) const;
  cv::Ptr<cv::ml::SVM> svm_;
  cv::Mat mean_, scale_;   // 1 x kSegmentFeatureCount CV_32F
  double sign_ = 1.0;      // raw SVM output times sign_ > 0 means graspable
};

}  // namespace pb
