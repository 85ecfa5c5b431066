#include "pipeline/validation/validation.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/pose.h"
#include "pipeline/results/report_html.h"

namespace pb {
namespace {

std::string Fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}
std::string Pct(double a) { return Fmt("%.1f %%", 100 * a); }

std::string HtmlEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}

// Red (0) - yellow (0.5) - green (1), BGR.
cv::Scalar FractionColor(double f) {
  f = std::clamp(f, 0.0, 1.0);
  const double r = f < 0.5 ? 230 : 230 * (1 - f) * 2;
  const double g = f < 0.5 ? 60 + 300 * f : 210;
  return cv::Scalar(60, g, r);
}

std::string JointList(const Ur10Joints& j, const char* f = "%.2f") {
  std::string s;
  for (int i = 0; i < 6; ++i) s += (i ? ", " : "") + Fmt(f, j[i]);
  return s;
}

}  // namespace

bool ValidationResult::Go() const {
  return std::none_of(table.begin(), table.end(), [](const GoRow& r) { return r.status == "fail"; });
}

// "Wall time W s, CPU C s (maps w s / c s CPU, ...)".
std::string TimeLine(const ValidationResult& r) {
  std::string s = "Wall time " + Fmt("%.1f s", r.wall_s) + ", CPU " + Fmt("%.1f s", r.cpu_s) + " (user + system, worker processes included; ";
  for (std::size_t i = 0; i < r.stage_wall_s.size(); ++i) {
    s += (i ? ", " : "") + r.stage_wall_s[i].first + " " + Fmt("%.1f s", r.stage_wall_s[i].second);
    if (i < r.stage_cpu_s.size()) s += " / " + Fmt("%.1f s", r.stage_cpu_s[i].second) + " CPU";
  }
  return s + ")";
}

std::vector<std::pair<std::string, std::string>> CauseLegend(const ReachMap& map) {
  std::vector<std::pair<std::string, std::string>> out;
  int k = 0;
  for (const auto& [cause, n] : map.Causes()) {
    out.push_back({std::string(1, static_cast<char>('A' + std::min(k, 25))), cause});
    ++k;
  }
  return out;
}

std::vector<GoRow> MakeGoTable(const ValidationResult& r, const CellConfig& cell) {
  const ValidationConfig& v = cell.validation;
  std::vector<GoRow> t;
  auto row = [&](std::string check, std::string figure, std::string threshold, bool ok, std::string note = "") {
    t.push_back({std::move(check), std::move(figure), std::move(threshold), ok ? "pass" : "fail", std::move(note)});
  };
  for (const ReachMap& m : r.maps) {
    const auto causes = m.Causes();
    row("reachability: " + m.object + " " + m.pose, Pct(m.PickableFraction()) + " of the floor pickable",
        ">= " + Pct(v.min_pickable), m.PickableFraction() >= v.min_pickable,
        causes.empty() ? "" : "most unreachable: " + causes.front().first);
  }
  if (r.sim_picks.empty()) {
    t.push_back({"simulated picks", "-", ">= " + Pct(v.min_sim_agreement), "not run", "validation.sim_stride is 0"});
  } else {
    int feasible = 0, ok = 0, false_unreachable = 0;
    for (const auto& s : r.sim_picks) {
      if (s.map_feasible) ++feasible, ok += s.outcome == "success";
      else false_unreachable += s.outcome == "success";
    }
    const double rate = feasible ? static_cast<double>(ok) / feasible : 0;
    row("simulated picks where the map is feasible", std::to_string(ok) + " / " + std::to_string(feasible) +
        " succeeded (" + Pct(rate) + ")", ">= " + Pct(v.min_sim_agreement), feasible > 0 && rate >= v.min_sim_agreement,
        std::to_string(false_unreachable) + " pick(s) succeeded where the map says unreachable");
  }
  const SafetyEnvelope& e = r.safety;
  row("safety: joint, workspace and speed limits", std::to_string(e.violations.size()) + " violation(s) in " +
      std::to_string(e.picks) + " planned picks", "0", e.violations.empty() && e.picks > 0,
      e.violations.empty() ? "" : e.violations.front());
  row("safety: smallest clearance to the rack", Fmt("%.1f mm", e.min_clearance * 1000) + " (" + e.closest + ")",
      ">= " + Fmt("%.1f mm", e.required_clearance * 1000), e.picks > 0 && e.min_clearance >= e.required_clearance);
  {
    double worst = 0;
    for (int j = 0; j < 6; ++j) worst = std::max(worst, e.max_speed[j] / Ur10MaxJointSpeedVector()[j]);
    row("safety: highest joint speed", Fmt("%.0f %% of the UR10's", 100 * worst),
        "<= " + Fmt("%.0f %%", 100 * cell.pick.joint_speed_scale) + " (pick.joint_speed_scale)",
        worst <= cell.pick.joint_speed_scale + 1e-6,
        "the real arm runs at " + Fmt("%.0f %%", 100 * std::min(cell.pick.joint_speed_scale, cell.safety.speed_fraction)));
  }
  if (r.max_torque) {
    double worst = 0;
    int jw = 0;
    for (int j = 0; j < 6; ++j)
      if ((*r.max_torque)[j] / kUr10MaxJointTorque[j] > worst) worst = (*r.max_torque)[j] / kUr10MaxJointTorque[j], jw = j;
    row("safety: highest joint torque", Fmt("%.0f %% of the limit", 100 * worst) + " (joint " + std::to_string(jw + 1) + ")",
        "<= 100 %", worst <= 1.0, "inverse dynamics of the planned motions, payload not included");
  } else {
    t.push_back({"safety: highest joint torque", "-", "<= 100 %", "not run", "no dynamics model (no simulator)"});
  }
  if (r.calibration.empty()) {
    t.push_back({"calibration: depth residual on the rack", "-", "<= " + Fmt("%.1f mm", v.max_depth_residual * 1000),
                 "not run", "no --frames given"});
  }
  for (const auto& c : r.calibration) {
    const std::string f = c.frame.filename().string();
    row("calibration " + f + ": median depth residual on the rack", Fmt("%.1f mm", c.check.median_abs * 1000),
        "<= " + Fmt("%.1f mm", v.max_depth_residual * 1000), c.check.median_abs <= v.max_depth_residual,
        Fmt("%.1f mm", c.check.median_abs_after * 1000) + " after the correction");
    row("calibration " + f + ": camera pose error (translation)", Fmt("%.1f mm", c.check.translation_error * 1000),
        "<= " + Fmt("%.1f mm", v.max_mount_error * 1000), c.check.translation_error <= v.max_mount_error);
    row("calibration " + f + ": camera pose error (rotation)", Fmt("%.2f deg", c.check.rotation_error * 180 / M_PI),
        "<= " + Fmt("%.2f deg", v.max_mount_rotation * 180 / M_PI), c.check.rotation_error <= v.max_mount_rotation);
  }
  if (r.suite.empty()) {
    t.push_back({"pipeline thresholds (suite)", "-", "the suite's min_success", "not run", r.suite_note});
  }
  for (const auto& s : r.suite)
    row("suite " + s.backend + ": " + s.planner + " / " + s.scenario,
        std::to_string(s.successes) + " / " + std::to_string(s.trials) + " (" + Pct(s.rate) + ")", ">= " + Pct(s.min_success),
        s.passed, s.note);
  if (!r.suite.empty() && !r.twin_status.empty())
    t.push_back({"suite twin: the network path", "-", "the suite's min_success", r.twin_status, r.twin_note});
  return t;
}

cv::Mat DrawReachMap(const ReachMap& map, const PickCell& cell, const std::vector<SimPickRow>& sim) {
  constexpr double kPxPerM = 1100;  // 0.4 m bin: 440 px
  const double depth = cell.bin_interior.x(), width = cell.bin_interior.y();
  const int margin = 40, legend_w = 330;
  const int W = static_cast<int>(width * kPxPerM) + 2 * margin + legend_w, H = static_cast<int>(depth * kPxPerM) + 2 * margin + 40;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  // Bin frame (x into the bin, y to the left) to pixels: +x up, +y left, origin at the centre.
  auto px = [&](double x, double y) {
    return cv::Point(static_cast<int>(std::lround(margin + (width / 2 - y) * kPxPerM)),
                     static_cast<int>(std::lround(margin + 30 + (depth / 2 - x) * kPxPerM)));
  };
  cv::rectangle(img, px(depth / 2, width / 2), px(-depth / 2, -width / 2), cv::Scalar(235, 235, 235), cv::FILLED);
  const auto legend = CauseLegend(map);
  const double step = map.xs.size() > 1 ? map.xs[1] - map.xs[0] : (map.ys.size() > 1 ? map.ys[1] - map.ys[0] : 0.04);
  for (std::size_t iy = 0; iy < map.ys.size(); ++iy)
    for (std::size_t ix = 0; ix < map.xs.size(); ++ix) {
      const double x = map.xs[ix], y = map.ys[iy];
      const double f = map.CellFraction(static_cast<int>(ix), static_cast<int>(iy));
      const cv::Point a = px(x + step / 2, y + step / 2), b = px(x - step / 2, y - step / 2);
      cv::rectangle(img, a, b, FractionColor(f), cv::FILLED);
      cv::rectangle(img, a, b, cv::Scalar(255, 255, 255), 1);
      if (f < 1) {
        // The cause of the first infeasible heading.
        for (int k = 0; k < map.headings; ++k) {
          const ReachSample& s = map.At(static_cast<int>(ix), static_cast<int>(iy), k);
          if (s.feasible) continue;
          for (const auto& [letter, cause] : legend)
            if (cause == s.cause) {
              const cv::Point c = px(x, y);
              cv::putText(img, letter, c + cv::Point(-6, 6), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
            }
          break;
        }
      }
    }
  for (const auto& s : sim) {
    if (s.object != map.object || s.pose != map.pose) continue;
    const cv::Point c = px(s.at.x, s.at.y);
    if (s.outcome == "success") {
      cv::circle(img, c, 13, cv::Scalar(20, 20, 20), 2, cv::LINE_AA);
    } else if (s.outcome == "unreachable") {
      // The pick cycle found no feasible handle either (its 150 x 8 against the map's few).
      cv::circle(img, c + cv::Point(15, 0), 5, cv::Scalar(20, 20, 20), cv::FILLED, cv::LINE_AA);  // beside the letter
    } else {
      cv::line(img, c + cv::Point(-11, -11), c + cv::Point(11, 11), cv::Scalar(20, 20, 20), 3, cv::LINE_AA);
      cv::line(img, c + cv::Point(-11, 11), c + cv::Point(11, -11), cv::Scalar(20, 20, 20), 3, cv::LINE_AA);
    }
  }
  cv::rectangle(img, px(depth / 2, width / 2), px(-depth / 2, -width / 2), cv::Scalar(80, 80, 80), 2);
  const std::string title = map.object + " " + map.pose + ": " + Pct(map.PickableFraction()) + " pickable";
  cv::putText(img, title, cv::Point(margin, 25), cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(0, 0, 0), 2, cv::LINE_AA);
  cv::putText(img, "back of the bin", px(depth / 2, 0.07) + cv::Point(0, -6), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(90, 90, 90), 1, cv::LINE_AA);
  cv::putText(img, "front (robot side)", px(-depth / 2, 0.09) + cv::Point(0, 18), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(90, 90, 90), 1, cv::LINE_AA);
  // Legend: colour scale, markers, causes.
  int lx = static_cast<int>(width * kPxPerM) + 2 * margin, ly = 60;
  auto text = [&](const std::string& s, double scale = 0.45) {
    cv::putText(img, s, cv::Point(lx, ly), cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    ly += 20;
  };
  text("headings with a grasp:");
  for (int k = 0; k <= 4; ++k)
    cv::rectangle(img, cv::Point(lx + k * 40, ly - 12), cv::Point(lx + k * 40 + 38, ly + 4), FractionColor(k / 4.0), cv::FILLED);
  ly += 20;
  text("0 %                              100 %");
  text("ring: simulated pick succeeded");
  text("cross: simulated pick failed (physics)");
  text("dot: the pick found no feasible handle");
  ly += 10;
  text("unreachable, cause (samples):");
  for (const auto& [letter, cause] : legend) {
    int n = 0;
    for (const auto& [c, k] : map.Causes())
      if (c == cause) n = k;
    std::string line = letter + ": " + cause;
    if (line.size() > 44) line = line.substr(0, 43) + "~";
    text(line + " (" + std::to_string(n) + ")", 0.4);
    if (ly > H - 10) break;
  }
  return img;
}

void WriteValidationReport(const ValidationResult& r, const CellConfig& cell, const std::filesystem::path& out) {
  const bool go = r.Go();
  std::ostringstream md;
  md << "# Validation of cell `" << r.cell_name << "`: " << (go ? "GO" : "NO-GO") << "\n\n";
  md << "Cell file: `" << r.cell_file.string() << "`. " << TimeLine(r) << ".\n\n## Go / no-go\n\n| check | figure | threshold | result | note |\n|---|---|---|---|---|\n";
  for (const auto& g : r.table)
    md << "| " << g.check << " | " << g.figure << " | " << g.threshold << " | **" << g.status << "** | " << g.note << " |\n";
  md << "\n## Reachability\n\nEach map is the bin floor seen from above (back of the bin at the top, the robot's side at "
        "the bottom). A square is a grid position of the object's centre, coloured by the fraction of headings at which the "
        "truth planner's handles give a feasible pick (IK, lines into and out of the bin, clearance of arm, RG2 and camera "
        "housing to the rack, the lift); a letter names the cause where a heading has none; a ring is a simulated pick "
        "(heading 0) that succeeded, a cross one that failed in the physics (slipped, missed, ...), a dot one whose pick "
        "cycle found no feasible handle either.\n\n";
  md << "| object | pose | grid | headings | pickable | most frequent causes |\n|---|---|---|---|---|---|\n";
  for (const auto& m : r.maps) {
    std::string causes;
    int k = 0;
    for (const auto& [c, n] : m.Causes()) {
      if (k++ == 3) break;
      causes += (causes.empty() ? "" : "; ") + c + " (" + std::to_string(n) + ")";
    }
    md << "| " << m.object << " | " << m.pose << " | " << m.xs.size() << " x " << m.ys.size() << " | " << m.headings
       << " | " << Pct(m.PickableFraction()) << " | " << causes << " |\n";
  }
  md << "\n";
  for (std::size_t i = 0; i < r.maps.size(); ++i) md << "![" << r.maps[i].object << " " << r.maps[i].pose << "](" << r.map_pngs[i].string() << ")\n\n";
  if (!r.sim_picks.empty()) {
    md << "## Simulated picks\n\n| object | pose | x (m) | y (m) | map | outcome | message |\n|---|---|---|---|---|---|---|\n";
    for (const auto& s : r.sim_picks)
      md << "| " << s.object << " | " << s.pose << " | " << Fmt("%.3f", s.at.x) << " | " << Fmt("%.3f", s.at.y) << " | "
         << (s.map_feasible ? "feasible" : "unreachable") << " | " << s.outcome << " | " << s.message << " |\n";
    md << "\n";
  }
  const SafetyEnvelope& e = r.safety;
  md << "## Safety envelope\n\n" << e.picks << " planned picks (every feasible map sample), sampled every "
     << Fmt("%.0f ms", cell.pick.check_dt * 1000) << ".\n\n| motion | count | smallest clearance | closest pair | highest joint speeds (rad/s) | highest flange speed |\n|---|---|---|---|---|---|\n";
  for (const auto& m : e.motions)
    md << "| " << m.motion << " | " << m.count << " | " << Fmt("%.1f mm", m.min_clearance * 1000) << " | " << m.closest << " | "
       << JointList(m.max_speed) << " | " << Fmt("%.2f m/s", m.max_flange_speed) << " |\n";
  md << "\nJoint range used (rad): from [" << JointList(e.q_min) << "] to [" << JointList(e.q_max) << "]; flange box in B (m): ["
     << Fmt("%.2f", e.flange_min.x()) << ", " << Fmt("%.2f", e.flange_min.y()) << ", " << Fmt("%.2f", e.flange_min.z()) << "] to ["
     << Fmt("%.2f", e.flange_max.x()) << ", " << Fmt("%.2f", e.flange_max.y()) << ", " << Fmt("%.2f", e.flange_max.z())
     << "]; joint speed limit (rad/s): [" << JointList(e.speed_limit) << "].\n";
  if (r.max_torque)
    md << "Highest joint torques (N m, inverse dynamics, no payload): [" << JointList(*r.max_torque, "%.1f") << "] of ["
       << JointList(Eigen::Map<const Ur10Joints>(kUr10MaxJointTorque.data()), "%.0f") << "].\n";
  for (const auto& v : e.violations) md << "- violation: " << v << "\n";
  md << "\n## Calibration\n\n";
  if (r.calibration.empty()) md << "Not run: no `--frames`.\n";
  for (const auto& c : r.calibration) {
    const Eigen::Vector3d t = c.check.X_CC.translation();
    const Eigen::Vector3d rpy = RpyFromRotation(c.check.X_CC.linear());
    md << "Frame `" << c.frame.string() << "`: " << c.check.pixels << " pixels on the rack; median |recorded - rendered| "
       << Fmt("%.1f mm", c.check.median_abs * 1000) << " (" << Pct(c.check.within_1cm) << " within 1 cm), "
       << Fmt("%.1f mm", c.check.median_abs_after * 1000) << " after the correction. Camera pose correction (camera frame): "
       << "translation [" << Fmt("%.1f", t.x() * 1000) << ", " << Fmt("%.1f", t.y() * 1000) << ", " << Fmt("%.1f", t.z() * 1000)
       << "] mm, rpy [" << Fmt("%.2f", rpy.x() * 180 / M_PI) << ", " << Fmt("%.2f", rpy.y() * 180 / M_PI) << ", "
       << Fmt("%.2f", rpy.z() * 180 / M_PI) << "] deg (" << c.check.inliers << " points). The mount it implies: xyz ["
       << Fmt("%.4f", c.X_FC_corrected.translation().x()) << ", " << Fmt("%.4f", c.X_FC_corrected.translation().y()) << ", "
       << Fmt("%.4f", c.X_FC_corrected.translation().z()) << "] m, rpy [" << Fmt("%.4f", RpyFromRotation(c.X_FC_corrected.linear()).x())
       << ", " << Fmt("%.4f", RpyFromRotation(c.X_FC_corrected.linear()).y()) << ", " << Fmt("%.4f", RpyFromRotation(c.X_FC_corrected.linear()).z())
       << "] rad (one view cannot tell a mount error from a base pose error).\n\n";
    if (!c.residual_png.empty()) md << "![residual](" << c.residual_png.string() << ")\n\n";
  }
  md << "\n## Pipeline thresholds\n\n";
  if (r.suite.empty()) md << "Not run: " << r.suite_note << "\n";
  else {
    md << r.suite_note << "\n\n";
    if (!r.twin_note.empty()) md << "Twin (the network path)" << (r.twin_status.empty() ? "" : ", " + r.twin_status) << ": " << r.twin_note << "\n\n";
    md << "| backend | planner | scenario | successes | rate | min_success | result | note |\n|---|---|---|---|---|---|---|---|\n";
    for (const auto& s : r.suite)
      md << "| " << s.backend << " | " << s.planner << " | " << s.scenario << " | " << s.successes << " / " << s.trials << " | "
         << Pct(s.rate) << " | " << Pct(s.min_success) << " | " << (s.passed ? "pass" : "fail") << " | " << s.note << " |\n";
  }
  WriteFile(out / "report.md", md.str(), true);

  // HTML: the same content, images embedded.
  auto embed = [&](const std::filesystem::path& rel) {
    const std::string bytes = ReadInputFile(out / rel, "report image");
    return "<img alt=\"" + HtmlEscape(rel.string()) + "\" src=\"data:image/png;base64," +
           Base64(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size()) + "\">";
  };
  std::ostringstream h;
  h << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>pickbench validate " << HtmlEscape(r.cell_name)
    << "</title><style>body{font-family:sans-serif;margin:24px;max-width:1400px}table{border-collapse:collapse;margin:8px 0}"
       "td,th{border:1px solid #bbb;padding:3px 8px;font-size:13px;text-align:left}.pass{background:#c8efc8}"
       ".fail{background:#f5b8b8}.notrun{background:#eee}.verdict{font-size:28px;font-weight:bold}"
       ".go{color:#1a7a1a}.nogo{color:#b01010}img{margin:6px;border:1px solid #ddd;max-width:100%}.maps img{width:calc(50% - 14px)}</style></head><body>";
  h << "<h1>Validation of cell " << HtmlEscape(r.cell_name) << "</h1><p class=\"verdict " << (go ? "go\">GO" : "nogo\">NO-GO")
    << "</p><p>Cell file " << HtmlEscape(r.cell_file.string()) << ". " << HtmlEscape(TimeLine(r)) << ".</p>";
  h << "<h2>Go / no-go</h2><table><tr><th>check</th><th>figure</th><th>threshold</th><th>result</th><th>note</th></tr>";
  for (const auto& g : r.table)
    h << "<tr class=\"" << (g.status == "pass" ? "pass" : g.status == "fail" ? "fail" : "notrun") << "\"><td>" << HtmlEscape(g.check)
      << "</td><td>" << HtmlEscape(g.figure) << "</td><td>" << HtmlEscape(g.threshold) << "</td><td>" << g.status << "</td><td>"
      << HtmlEscape(g.note) << "</td></tr>";
  h << "</table><h2>Reachability</h2><p>The bin floor from above: back of the bin at the top, the robot's side at the bottom. "
       "Colour: fraction of headings with a feasible grasp; letter: the cause where a heading has none; ring: a simulated "
       "pick that succeeded; cross: one that failed in the physics; dot: one whose pick cycle found no feasible handle "
       "either.</p><div class=\"maps\">";
  for (const auto& p : r.map_pngs) h << embed(p);
  h << "</div>";
  if (!r.sim_picks.empty()) {
    h << "<h2>Simulated picks</h2><p>Green: the pick agrees with the map; red: it failed where the map is feasible; "
         "grey: it succeeded where the map (with its few handles) says unreachable.</p><table><tr><th>object</th><th>pose</th>"
         "<th>x (m)</th><th>y (m)</th><th>map</th><th>outcome</th><th>message</th></tr>";
    for (const auto& s : r.sim_picks)
      h << "<tr class=\"" << (s.map_feasible == (s.outcome == "success") ? "pass" : s.map_feasible ? "fail" : "notrun")
        << "\"><td>" << s.object << "</td><td>" << s.pose << "</td><td>" << Fmt("%.3f", s.at.x) << "</td><td>" << Fmt("%.3f", s.at.y)
        << "</td><td>" << (s.map_feasible ? "feasible" : "unreachable") << "</td><td>" << HtmlEscape(s.outcome) << "</td><td>"
        << HtmlEscape(s.message) << "</td></tr>";
    h << "</table>";
  }
  h << "<h2>Safety envelope</h2><table><tr><th>motion</th><th>count</th><th>smallest clearance</th><th>closest pair</th>"
       "<th>highest joint speeds (rad/s)</th><th>highest flange speed</th></tr>";
  for (const auto& m : e.motions)
    h << "<tr><td>" << m.motion << "</td><td>" << m.count << "</td><td>" << Fmt("%.1f mm", m.min_clearance * 1000) << "</td><td>"
      << HtmlEscape(m.closest) << "</td><td>" << JointList(m.max_speed) << "</td><td>" << Fmt("%.2f m/s", m.max_flange_speed) << "</td></tr>";
  h << "</table>";
  if (r.max_torque) h << "<p>Highest joint torques (N m): " << JointList(*r.max_torque, "%.1f") << "</p>";
  h << "<h2>Calibration</h2>";
  if (r.calibration.empty()) h << "<p>Not run: no --frames.</p>";
  for (const auto& c : r.calibration) {
    h << "<p>" << HtmlEscape(c.frame.string()) << ": median residual " << Fmt("%.1f mm", c.check.median_abs * 1000) << ", after the correction "
      << Fmt("%.1f mm", c.check.median_abs_after * 1000) << "; pose error " << Fmt("%.1f mm", c.check.translation_error * 1000) << ", "
      << Fmt("%.2f deg", c.check.rotation_error * 180 / M_PI) << ".</p>";
    if (!c.residual_png.empty()) h << embed(c.residual_png);
  }
  h << "<h2>Pipeline thresholds</h2><p>" << HtmlEscape(r.suite_note) << "</p>";
  if (!r.twin_note.empty())
    h << "<p>Twin (the network path)" << (r.twin_status.empty() ? "" : ", " + r.twin_status) << ": " << HtmlEscape(r.twin_note) << "</p>";
  if (!r.suite.empty()) {
    h << "<table><tr><th>backend</th><th>planner</th><th>scenario</th><th>successes</th><th>min_success</th><th>result</th><th>note</th></tr>";
    for (const auto& s : r.suite)
      h << "<tr class=\"" << (s.passed ? "pass" : "fail") << "\"><td>" << s.backend << "</td><td>" << s.planner << "</td><td>" << s.scenario
        << "</td><td>" << s.successes << " / " << s.trials << "</td><td>" << Pct(s.min_success) << "</td><td>" << (s.passed ? "pass" : "fail")
        << "</td><td>" << HtmlEscape(s.note) << "</td></tr>";
    h << "</table>";
  }
  h << "</body></html>\n";
  WriteFile(out / "report.html", h.str(), true);

  nlohmann::json j;
  j["cell"] = r.cell_name;
  j["go"] = go;
  j["wall_s"] = r.wall_s;
  j["cpu_s"] = r.cpu_s;
  for (const auto& [stage, cpu] : r.stage_cpu_s) j["stage_cpu_s"][stage] = cpu;
  for (const auto& g : r.table) j["table"].push_back({{"check", g.check}, {"figure", g.figure}, {"threshold", g.threshold}, {"status", g.status}, {"note", g.note}});
  for (const auto& m : r.maps) {
    nlohmann::json causes = nlohmann::json::array();
    for (const auto& [c, n] : m.Causes()) causes.push_back({{"cause", c}, {"samples", n}});
    j["maps"].push_back({{"object", m.object}, {"pose", m.pose}, {"pickable", m.PickableFraction()}, {"samples", m.samples.size()}, {"causes", causes}});
  }
  for (const auto& s : r.sim_picks)
    j["sim_picks"].push_back({{"object", s.object}, {"pose", s.pose}, {"x", s.at.x}, {"y", s.at.y}, {"map_feasible", s.map_feasible}, {"outcome", s.outcome}});
  j["safety"] = {{"min_clearance", e.min_clearance}, {"closest", e.closest}, {"violations", e.violations},
                 {"max_joint_speed", std::vector<double>(e.max_speed.data(), e.max_speed.data() + 6)}};
  if (r.max_torque) j["safety"]["max_joint_torque"] = std::vector<double>(r.max_torque->data(), r.max_torque->data() + 6);
  for (const auto& c : r.calibration)
    j["calibration"].push_back({{"frame", c.frame.string()}, {"median_abs", c.check.median_abs}, {"median_abs_after", c.check.median_abs_after},
                                {"translation_error", c.check.translation_error}, {"rotation_error", c.check.rotation_error},
                                {"correction_xyz", {c.check.X_CC.translation().x(), c.check.X_CC.translation().y(), c.check.X_CC.translation().z()}}});
  for (const auto& s : r.suite)
    j["suite"].push_back({{"backend", s.backend}, {"planner", s.planner}, {"scenario", s.scenario}, {"successes", s.successes},
                          {"trials", s.trials}, {"min_success", s.min_success}, {"passed", s.passed}, {"note", s.note}});
  j["twin"] = {{"status", !r.twin_status.empty() ? r.twin_status : r.twin_note.empty() ? "not run" : "ran"}, {"note", r.twin_note}};
  for (const auto& [stage, wall] : r.stage_wall_s) j["stage_wall_s"][stage] = wall;
  WriteFile(out / "report.json", j.dump(2) + "\n", true);
}

}  // namespace pb
