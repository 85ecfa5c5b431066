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
  if (c.strip_image) j["strip_image"] = *c.strip_image;
  if (c.after_image) j["after_image"] = *c.after_image;
  if (c.view) j["view"] = *c.view;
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

namespace {

void WriteJpeg(const cv::Mat& rgb, const std::filesystem::path& file) {
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<unsigned char> jpeg;
  if (!cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, 88}))
    throw IoError(file.string() + ": cannot encode the JPEG image");
  CreateDirectories(file.parent_path());
  WriteFileAtomically(file, std::string_view(reinterpret_cast<const char*>(jpeg.data()), jpeg.size()), false);
}

// The tiles side by side, each labelled in its corner.
cv::Mat Strip(const std::vector<std::pair<std::string, cv::Mat>>& tiles) {
  const int w = tiles.front().second.cols, h = tiles.front().second.rows;
  cv::Mat strip(h, w * static_cast<int>(tiles.size()), CV_8UC3, cv::Scalar(255, 255, 255));
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    cv::Mat tile;
    cv::resize(tiles[i].second, tile, {w, h});
    tile.copyTo(strip(cv::Rect(static_cast<int>(i) * w, 0, w, h)));
    const cv::Point at(static_cast<int>(i) * w + 6, 22);
    cv::putText(strip, tiles[i].first, at, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(strip, tiles[i].first, at, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    if (i > 0) cv::line(strip, {static_cast<int>(i) * w, 0}, {static_cast<int>(i) * w, h - 1}, cv::Scalar(255, 255, 255), 2);
  }
  return strip;
}

}  // namespace

void WriteTrialRecordings(const TrialResult& r, const std::filesystem::path& out_dir, const std::string& image,
                          RecordContext& c) {
  const std::string base = image.size() > 4 && image.ends_with(".jpg") ? image.substr(0, image.size() - 4) : image;
  if (!r.strip.empty()) {
    c.strip_image = base + "_strip.jpg";
    WriteJpeg(Strip(r.strip), out_dir / *c.strip_image);
  }
  if (!r.after_lift.empty()) {
    c.after_image = base + "_after.jpg";
    WriteJpeg(r.after_lift, out_dir / *c.after_image);
  }
  if (!r.view.is_null()) {
    c.view = base + ".view.json";
    WriteFileAtomically(out_dir / *c.view, r.view.dump(), false);
  }
}

}  // namespace pb
