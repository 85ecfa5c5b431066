// report.html: one self-contained page for people (no network: inline CSS, an inline SVG bar
// chart of success per true shape and planner with the Wilson intervals, the summary tables,
// and a gallery of trials - the captured colour image with the chosen handle drawn (the engine
// draws it) and the outcome, failures first - with the images downscaled, JPEG-encoded and
// embedded as base64 data URIs). Also WriteResults, which writes every results file at once.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipeline/results/results.h"

namespace pb {

struct ReportOptions {
  std::string title = "pickbench results";
  int max_gallery = 60;    // trials shown in the gallery, failures first
  int image_width = 320;   // px; wider images are downscaled to this width
  int jpeg_quality = 70;   // 0..100
};

// Colours of the planners' bars, in the order of Summary::planners (cycled), "#rrggbb".
inline constexpr const char* kPlannerColours[] = {"#1f77b4", "#ff7f0e", "#2ca02c",
                                                   "#9467bd", "#8c564b", "#17becf"};

// The page. Images are read from out_dir / record["image"]; one that is missing or unreadable
// is shown as a visible placeholder naming the file (the report is still written). Throws
// InputError for malformed records (as Summarize does) and CheckError for bad options.
std::string ReportHtml(const Summary& summary, const std::vector<nlohmann::json>& records,
                       const std::filesystem::path& out_dir, const ReportOptions& options = {});

void WriteReportHtml(const Summary& summary, const std::vector<nlohmann::json>& records,
                     const std::filesystem::path& out_dir, const std::filesystem::path& file,
                     const ReportOptions& options = {});

// Summarizes `records` and writes summary.json, summary.md, junit.xml and report.html into
// out_dir (which must exist). Returns summary.all_passed.
bool WriteResults(const std::vector<nlohmann::json>& records, const SuccessThresholds& thresholds,
                  const std::filesystem::path& out_dir, const ReportOptions& options = {});

// Standard base64 (RFC 4648, with padding) of raw bytes (exposed for tests).
std::string Base64(const unsigned char* data, std::size_t size);

}  // namespace pb
