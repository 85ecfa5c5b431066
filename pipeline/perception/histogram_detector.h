// The "histogram" detector of the mobile picking paper: the depth image is segmented into
// object blobs, each blob's colour histogram is compared with per-object templates, and the
// blob most similar to the target's template is the detection.
//
// Blobs (SegmentDepthBlobs), for objects in a bin seen from a wrist camera:
//   1. valid depth within [min_depth, max_depth], optionally only points inside a box of the
//      robot base frame (e.g. the bin interior, via frame.X_BC);
//   2. the support planes - bin floor, walls, shelf - are found by RANSAC (PCL) on a sparse
//      grid of the points, largest first, while a plane still holds plane_min_fraction of the
//      grid points; every pixel within plane_tolerance of such a plane is removed; a plane
//      parallel to and within min_plane_separation of a support plane (object tops at one
//      height) does not count;
//   3. pixels at a depth discontinuity (a 4-neighbour more than depth_jump x z away) are
//      removed, so that objects in front of others separate; a 3x3 opening drops specks;
//   4. 8-connected components of what is left, at least min_blob_pixels and at most
//      max_blob_fraction of the image, are the blobs.
// Objects that touch at the same depth stay one blob (the method's limit).
//
// Templates (HistogramDetectorModel): 2-D hue-saturation histograms (OpenCV HSV, V dropped)
// of the object's pixels in training frames with truth masks; each example is normalised to
// sum 1 and the object's template is their mean. Matching: Bhattacharyya distance (default,
// cv::compareHist) or the paper's Euclidean distance between L2-normalised histograms.
// Objects touching at one depth share a blob; so that one of them can still be found, the
// parts of a blob that the target's colours explain (Swain and Ballard's ratio histogram
// back-projection, cv::calcBackProject) are candidates too. The detection is the candidate
// nearest to the target's template, within max_distance and (by default) nearer to it than
// to any other object's template.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "pipeline/perception/detector.h"
#include "pipeline/core/rgbd_frame.h"

namespace pb {

struct BlobParams {
  double min_depth = 0.1;   // m
  double max_depth = 2.5;   // m
  // Keep only points inside this box of the robot base frame (m); empty: everything.
  std::optional<Eigen::AlignedBox3d> roi_B;
  int sample_step = 8;               // px between grid points for the plane fits
  int max_planes = 6;
  double plane_min_fraction = 0.08;  // of the grid points, for a plane to count as support
  double ransac_threshold = 0.008;   // m, RANSAC inlier distance
  double plane_tolerance = 0.012;    // m, pixels this close to a support plane are removed
  // A plane within parallel_angle of a support plane and nearer than min_plane_separation to
  // it (object tops at one height, a lip of the bin) is no support plane.
  double parallel_angle = 0.17;      // rad (10 deg)
  double min_plane_separation = 0.15;  // m
  double depth_jump = 0.02;          // relative: an edge where |dz| > depth_jump * z
  int min_blob_pixels = 150;
  double max_blob_fraction = 0.25;   // of the image; larger components are structure
};
void ValidateBlobParams(const BlobParams& params);

struct Blob {
  int label = 0;       // its value in BlobSegmentation::labels
  cv::Rect box;        // px
  int pixels = 0;
};

struct BlobSegmentation {
  cv::Mat labels;                  // CV_32SC1 frame sized: 0 none, else the blob's label
  std::vector<Blob> blobs;         // largest first
  std::vector<Eigen::Vector4d> planes;  // support planes removed, camera frame, n.p + d = 0
  int candidate_pixels = 0;        // valid pixels left after the planes were removed
};

// Throws pb::InputError for a malformed frame (depth not CV_32FC1, rgb not CV_8UC3, sizes).
BlobSegmentation SegmentDepthBlobs(const RgbdFrame& frame, const BlobParams& params = {});

enum class HistogramMetric {
  kBhattacharyya,  // cv::HISTCMP_BHATTACHARYYA on sum-normalised histograms, in [0, 1]
  kEuclidean,      // ||a / |a| - b / |b| || on L2-normalised histograms, in [0, sqrt 2]
};

struct HistogramBins {
  int hue_bins = 30;         // over 0-360 deg
  int saturation_bins = 32;  // over 0-1
};

class HistogramDetectorModel {
 public:
  explicit HistogramDetectorModel(HistogramBins bins = {});

  const HistogramBins& bins() const { return bins_; }
  // The sum-normalised hue-saturation histogram (hue_bins x saturation_bins CV_32FC1) of the
  // pixels of `rgb` where mask (CV_8UC1, same size) is nonzero; all zero when none are.
  cv::Mat Histogram(const cv::Mat& rgb, const cv::Mat& mask) const;

  // Adds one view of `object`: its pixels are mask != 0 (CV_8UC1, frame sized). Throws
  // pb::InputError for bad types or sizes, an empty name, or an empty mask.
  void AddExample(const RgbdFrame& frame, const std::string& object, const cv::Mat& mask);

  bool Contains(const std::string& object) const { return templates_.count(object) > 0; }
  std::vector<std::string> Objects() const;
  int Examples(const std::string& object) const;
  // The object's template (mean of its examples, sum 1). Throws pb::InputError if unknown.
  cv::Mat Template(const std::string& object) const;

  // JSON: {"format": "pickbench-histogram-models", "version": 1, "hue_bins": 30,
  //        "saturation_bins": 32, "objects": {"name": {"examples": n, "histogram": [...]}}}
  // (histogram row-major, hue rows). Errors name the file and the key.
  void Save(const std::filesystem::path& path) const;
  static HistogramDetectorModel Load(const std::filesystem::path& path);
  // Adds the templates of `other` for objects this model does not have yet. Throws
  // pb::InputError when the bins differ.
  void Merge(const HistogramDetectorModel& other);

 private:
  struct Entry {
    cv::Mat sum;  // sum of the examples' normalised histograms
    int examples = 0;
  };
  HistogramBins bins_;
  std::map<std::string, Entry> templates_;
};

struct HistogramDetectorParams {
  BlobParams blobs;
  HistogramMetric metric = HistogramMetric::kBhattacharyya;
  // A blob matches when its distance to the target's template is at most this (in the
  // metric's units) ...
  double max_distance = 0.6;
  // ... and, when set, no other object's template is nearer.
  bool require_nearest = true;
  // Blobs of touching objects: also try the connected parts of a blob whose ratio
  // back-projection min(T / H_blob, 1) of the target's template exceeds split_ratio.
  bool split_blobs = true;
  double split_ratio = 0.5;
};

class HistogramDetector : public Detector {
 public:
  HistogramDetector(HistogramDetectorModel model, HistogramDetectorParams params = {});

  std::string name() const override { return "histogram"; }
  // The best matching blob's box; score 1 - distance / (the metric's maximum). Reasons: the
  // target has no template, no blob in the frame, or no blob matches (with the best one).
  DetectResult Detect(const RgbdFrame& frame, const std::string& target,
                      std::mt19937_64& rng) override;

  // Distance between two histograms of the model's bins under the configured metric.
  double Distance(const cv::Mat& a, const cv::Mat& b) const;
  const HistogramDetectorModel& model() const { return model_; }

 private:
  HistogramDetectorModel model_;
  HistogramDetectorParams params_;
};

}  // namespace pb
