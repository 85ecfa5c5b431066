// Training of the segment SVM of planner antipodal_segments (pickbench train-antipodal):
// perception suites' training frames are rendered, each visible object's degraded truth box
// (as the planner's detector gives it) is cropped and segmented as the planner does, and each
// segment is labelled from the truth instance mask (LabelSegmentsFromTruth: graspable when it
// is mostly one object and covers a good part of it). C and gamma come from OpenCV's k-fold
// grid search on the training frames, are scored on held-out frames, and the final model is
// trained on every frame.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <vector>

#include "pipeline/perception/depth_segmentation.h"

namespace pb {

struct AntipodalTrainOptions {
  int frames_per_object = 40;  // training frames per object and suite (FramePurpose::kTrain)
  int validation_every = 5;    // every n-th frame is held out for the reported figures (0: none)
  bool progress = false;       // a line per 25 frames on stderr
};

// Returns the classifier and fills `report` (frames, segments, classes, C, gamma, confusion
// on the training and the held-out segments). Throws InputError when a class is missing.
SegmentClassifier TrainAntipodalClassifier(const std::vector<std::filesystem::path>& suites,
                                           const AntipodalTrainOptions& options, nlohmann::json* report);

}  // namespace pb
