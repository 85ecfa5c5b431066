// The 3D view page: one self-contained HTML file (three.js inlined, no network) that shows the
// data of a "pickbench-view" document (sim/scene_view_data.h): the settled bin, the robot, the
// captured point cloud, the planned handles, and for a trial the arm's motion and the target's
// path under a time slider. three.js comes from the npm registry at set-up time (tools/setup
// installs three into build/web); it is not part of the repository.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace pb {

// three.min.js: $PICKBENCH_THREE_JS, else build/web of the source tree or of this build, else
// ~/.cache/pickbench/web (each .../node_modules/three/build/three.min.js); nullopt when none.
std::optional<std::filesystem::path> FindThreeJs();
// The same, or an IoError that says how to install it.
std::filesystem::path RequireThreeJs();

// The page for one view document.
std::string SceneViewHtml(const nlohmann::json& view, const std::string& three_js_source);

// Writes `view` as a page to `file` (three.js from RequireThreeJs()).
void WriteSceneView(const nlohmann::json& view, const std::filesystem::path& file);

// The page of a trial's view data: <trial>.view.json -> <trial>.view.html (relative paths).
std::string TrialViewPage(const std::string& view_json);
// Writes the pages of the records' views (their "view" field) under `out_dir`, failures first,
// at most `max_pages`; returns how many. Without three.js it writes none and says so on stderr.
int WriteTrialViews(const std::vector<nlohmann::json>& records, const std::filesystem::path& out_dir, int max_pages);

}  // namespace pb
