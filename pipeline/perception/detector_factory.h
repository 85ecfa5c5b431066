// The detector factory: builds a Detector by name ("truth_box", "histogram").
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/perception/detector.h"
#include "pipeline/perception/box_file_detector.h"
#include "pipeline/perception/histogram_detector.h"
#include "pipeline/perception/truth_box_detector.h"

namespace pb {

// What the factory needs to build any detector; fill the part of the one you ask for.
struct DetectorOptions {
  // truth_box: target name -> the value of its pixels in RgbdFrame::instance_mask
  // (1-based: k = object k - 1 of the scene, the `instance_id` of truth.json).
  std::map<std::string, int> instance_ids;
  TruthBoxParams truth_box;
  // histogram: the trained templates, or the model file (HistogramDetectorModel::Save) to load
  // them from, and the parameters.
  std::shared_ptr<const HistogramDetectorModel> histogram_models;
  std::filesystem::path histogram_model;
  HistogramDetectorParams histogram;
  // box_file: the JSON file another program writes the boxes into (BoxFileDetector).
  std::filesystem::path box_file;
};

// The names MakeDetector knows, sorted.
std::vector<std::string> DetectorNames();

// Builds the detector `name`. Throws pb::InputError naming the unknown detector and the
// known ones, or naming what is missing from the options (e.g. the histogram model file).
std::unique_ptr<Detector> MakeDetector(const std::string& name, const DetectorOptions& options);

}  // namespace pb
