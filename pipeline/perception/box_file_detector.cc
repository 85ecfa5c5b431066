#include "pipeline/perception/box_file_detector.h"

#include <nlohmann/json.hpp>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/json_input.h"

namespace pb {

DetectResult BoxFileDetector::Detect(const RgbdFrame& frame, const std::string& target, std::mt19937_64&) {
  const std::string where = file_.string();
  nlohmann::json j;
  try {
    j = ParseJsonInput(ReadInputFile(file_, "box file", kMaxConfigBytes), where);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(where + ": not valid JSON: " + e.what());
  }
  auto fail = [&](const std::string& key, const std::string& what) {
    throw InputError(where + ": key '" + key + "': " + what);
  };
  if (!j.is_object() || j.value("format", std::string()) != "pickbench-boxes") fail("format", "expected \"pickbench-boxes\"");
  if (!j.contains("version") || j["version"] != 1) fail("version", "expected 1");
  if (!j.contains("boxes") || !j["boxes"].is_object()) fail("boxes", "missing or not an object of target names");
  DetectResult r;
  if (!j["boxes"].contains(target)) {
    r.reason = "target '" + target + "' is not in the box file " + where;
    return r;
  }
  const nlohmann::json& e = j["boxes"][target];
  const std::string k = "boxes." + target;
  if (!e.is_object() || !e.contains("box") || !e["box"].is_array() || e["box"].size() != 4)
    fail(k + ".box", "expected [u_min, v_min, u_max, v_max]");
  int b[4];
  for (int i = 0; i < 4; ++i) {
    if (!e["box"][i].is_number_integer()) fail(k + ".box", "expected 4 integers (pixel indices)");
    b[i] = e["box"][i].get<int>();
  }
  double score = 1.0;
  if (e.contains("score")) {
    if (!e["score"].is_number() || !(e["score"].get<double>() >= 0 && e["score"].get<double>() <= 1))
      fail(k + ".score", "expected a number in [0, 1]");
    score = e["score"].get<double>();
  }
  const cv::Rect full(0, 0, frame.depth.cols, frame.depth.rows);
  const cv::Rect box = cv::Rect(cv::Point(b[0], b[1]), cv::Point(b[2] + 1, b[3] + 1)) & full;
  if (b[2] < b[0] || b[3] < b[1] || box.empty()) {
    r.reason = "the box of '" + target + "' in " + where + " is empty or outside the " +
               std::to_string(full.width) + " x " + std::to_string(full.height) + " frame";
    return r;
  }
  r.detection = Detection{box, score, target};
  return r;
}

}  // namespace pb
