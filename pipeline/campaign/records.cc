#include "pipeline/campaign/records.h"

#include <cctype>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/perception/handle_overlay.h"

#ifndef PICKBENCH_VERSION
#define PICKBENCH_VERSION "unknown"
#endif
#ifndef PICKBENCH_GIT_DESCRIBE
#define PICKBENCH_GIT_DESCRIBE ""
#endif

namespace pb {

std::string PickbenchVersion() {
  const std::string git = PICKBENCH_GIT_DESCRIBE;
  return std::string(PICKBENCH_VERSION) + (git.empty() ? "" : " (" + git + ")");
}

nlohmann::json MakeTrialRecord(const TrialResult& r, const RecordContext& c) {
  nlohmann::json j = r.ToJson();
  j["record_version"] = kRecordVersion;
  j["planner"] = c.planner.empty() ? r.planner : c.planner;
  j["scenario_file"] = c.scenario_file.string();
  j["declutter"] = c.declutter;
  j["clutter"] = c.clutter;
  j["last_in_round"] = c.last_in_round;
  j["image"] = c.image ? nlohmann::json(*c.image) : nlohmann::json(nullptr);
  j["pickbench_version"] = PickbenchVersion();
  for (const auto& [k, v] : c.versions.items()) j[k] = v;
  return j;
}

std::string SafeFileName(const std::string& s) {
  std::string out;
  for (char c : s)
    out += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.') ? c : '_';
  if (out.empty() || out == "." || out == "..") out.insert(out.begin(), '_');
  return out;
}

std::string TrialImagePath(const std::string& scenario, const std::string& planner, int trial, int pick,
                           bool declutter) {
  std::string path = "trials/";
  path += SafeFileName(scenario);
  path += '/';
  path += SafeFileName(planner);
  path += '/';
  path += std::to_string(trial);
  if (declutter) path += '_' + std::to_string(pick);
  path += ".jpg";
  return path;
}

void WriteTrialImage(const TrialResult& r, const GripperSpec& gripper, const std::filesystem::path& file) {
  cv::Mat img = r.frame.rgb;
  if (r.handle)
    img = DrawHandle(r.frame, *r.handle, gripper, r.outcome + " (" + ToString(r.handle->shape) + ")",
                     r.outcome == "success" ? cv::Scalar(40, 220, 40) : cv::Scalar(230, 40, 40));
  cv::Mat bgr;
  cv::cvtColor(img, bgr, cv::COLOR_RGB2BGR);
  CreateDirectories(file.parent_path());
  std::vector<unsigned char> jpeg;
  if (!cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, 90}))
    throw IoError(file.string() + ": cannot encode the JPEG image");
  WriteFileAtomically(file, std::string_view(reinterpret_cast<const char*>(jpeg.data()), jpeg.size()), false);
}

}  // namespace pb
