// Detector `box_file`: the boxes come from another program (a user's own detector on the real
// cell, a labelling tool) through a small JSON file, read again at every Detect() so that the
// other program may rewrite it for each frame:
//
//   {"format": "pickbench-boxes", "version": 1,
//    "boxes": {"mug": {"box": [u_min, v_min, u_max, v_max], "score": 0.9}, ...}}
//
// Pixel indices are inclusive (u = column, v = row); score is optional (default 1). A target
// that is not in the file is "not detected"; a malformed file is bad input naming the key.
#pragma once

#include <filesystem>

#include "pipeline/perception/detector.h"

namespace pb {

class BoxFileDetector : public Detector {
 public:
  explicit BoxFileDetector(std::filesystem::path file) : file_(std::move(file)) {}
  std::string name() const override { return "box_file"; }
  DetectResult Detect(const RgbdFrame& frame, const std::string& target, std::mt19937_64& rng) override;

 private:
  std::filesystem::path file_;
};

}  // namespace pb
