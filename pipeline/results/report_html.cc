#include "pipeline/results/report_html.h"
#include "pipeline/results/scene_view.h"

#include <algorithm>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <map>
#include <set>
#include <tuple>
#include <sstream>

#include "pipeline/core/check.h"

namespace pb {

// Written by hand: OpenCV keeps its base64 coder internal and no other dependency has one.
std::string Base64(const unsigned char* data, std::size_t size) {
  static const char kTable[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const unsigned v = (data[i] << 16) | (data[i + 1] << 8) | data[i + 2];
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += kTable[(v >> 6) & 63];
    out += kTable[v & 63];
  }
  if (i + 1 == size) {
    const unsigned v = data[i] << 16;
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == size) {
    const unsigned v = (data[i] << 16) | (data[i + 1] << 8);
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += kTable[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

namespace {

std::string H(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Fmt(const char* format, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, x);
  return buf;
}

std::string Count(const Rate& r) { return std::to_string(r.successes) + "/" + std::to_string(r.trials); }

std::string RateCell(const Rate& r) {
  if (r.trials == 0) return "<td class=\"num\">-</td>";
  return "<td class=\"num\">" + Fmt("%.1f", 100 * r.rate) + " %<span class=\"ci\"> [" + Fmt("%.1f", 100 * r.ci.low) +
         ", " + Fmt("%.1f", 100 * r.ci.high) + "] " + Count(r) + "</span></td>";
}

std::string Colour(std::size_t planner_index) {
  return kPlannerColours[planner_index % std::size(kPlannerColours)];
}

const char* kCss = R"css(
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif;
       margin: 24px; color: #222; background: #fff; }
h1 { font-size: 24px; margin: 0 0 6px 0; }
h2 { font-size: 18px; margin: 28px 0 8px 0; border-bottom: 1px solid #ddd; padding-bottom: 4px; }
h3 { font-size: 15px; margin: 16px 0 6px 0; }
.meta { color: #555; margin-bottom: 12px; }
.badge { display: inline-block; padding: 2px 10px; border-radius: 4px; color: #fff; font-weight: 600; }
.pass { background: #2e7d32; } .fail { background: #c62828; }
table { border-collapse: collapse; margin: 6px 0 12px 0; }
th, td { border: 1px solid #ddd; padding: 3px 8px; text-align: left; vertical-align: top; }
th { background: #f3f3f3; font-weight: 600; }
td.num { text-align: right; white-space: nowrap; }
.ci { color: #666; font-size: 12px; }
tr.failed td { background: #fdecea; }
.note { color: #555; font-size: 13px; max-width: 1100px; }
.gallery { display: grid; grid-template-columns: repeat(auto-fill, minmax(260px, 1fr)); gap: 12px; }
figure { margin: 0; border: 1px solid #ddd; border-radius: 4px; overflow: hidden; background: #fafafa; }
figure img { display: block; width: 100%; height: auto; }
figcaption { padding: 4px 8px; font-size: 12px; }
.placeholder { height: 180px; display: flex; align-items: center; justify-content: center;
               background: #eee; color: #a00; font-size: 12px; padding: 8px; text-align: center; }
.outcome { font-weight: 600; } .outcome.success { color: #2e7d32; } .outcome.failure { color: #c62828; }
.msg { color: #555; }
)css";

// Grouped bars: one group per true shape (and "all"), one bar per planner, with whiskers for the
// 95 % Wilson interval and the rate above each bar.
std::string BarChart(const Summary& s) {
  std::vector<std::string> planners;
  std::vector<std::size_t> colour_index;
  std::set<std::string> shape_set;
  for (std::size_t i = 0; i < s.planners.size(); ++i) {
    const PlannerSummary& p = s.by_planner.at(s.planners[i]);
    if (p.overall.trials == 0) continue;
    planners.push_back(s.planners[i]);
    colour_index.push_back(i);
    for (const auto& [shape, r] : p.by_shape) shape_set.insert(shape);
  }
  if (planners.empty()) return "<p class=\"note\">No plain trials: nothing to chart.</p>\n";
  std::vector<std::string> groups(shape_set.begin(), shape_set.end());
  groups.push_back(kAll);

  const int bar = 34, bar_gap = 6, group_gap = 40;
  const int left = 56, right = 20, top = 48, plot_h = 240, bottom = 36;
  const int group_w = int(planners.size()) * (bar + bar_gap) - bar_gap;
  const int width = std::max(520, left + right + int(groups.size()) * (group_w + group_gap));
  const int height = top + plot_h + bottom;
  auto y = [&](double fraction) { return top + plot_h * (1 - fraction); };

  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
      << "\" viewBox=\"0 0 " << width << " " << height << "\" font-family=\"sans-serif\" font-size=\"12\" "
      << "role=\"img\" aria-label=\"success rate per true shape and planner\">\n";
  svg << "<rect x=\"0\" y=\"0\" width=\"" << width << "\" height=\"" << height << "\" fill=\"#ffffff\"/>\n";
  for (int pct = 0; pct <= 100; pct += 20) {
    const double yy = y(pct / 100.0);
    svg << "<line x1=\"" << left << "\" x2=\"" << width - right << "\" y1=\"" << yy << "\" y2=\"" << yy
        << "\" stroke=\"" << (pct == 0 ? "#888" : "#e2e2e2") << "\"/>\n";
    svg << "<text x=\"" << left - 6 << "\" y=\"" << yy + 4 << "\" text-anchor=\"end\" fill=\"#555\">" << pct
        << " %</text>\n";
  }
  svg << "<text x=\"14\" y=\"" << top + plot_h / 2 << "\" transform=\"rotate(-90 14 " << top + plot_h / 2
      << ")\" text-anchor=\"middle\" fill=\"#333\">pick success</text>\n";
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const int gx = left + group_gap / 2 + int(g) * (group_w + group_gap);
    for (std::size_t p = 0; p < planners.size(); ++p) {
      const PlannerSummary& ps = s.by_planner.at(planners[p]);
      const Rate* r = nullptr;
      if (groups[g] == kAll) {
        r = &ps.overall;
      } else if (auto it = ps.by_shape.find(groups[g]); it != ps.by_shape.end()) {
        r = &it->second;
      }
      const int x = gx + int(p) * (bar + bar_gap);
      if (!r || r->trials == 0) {
        svg << "<text x=\"" << x + bar / 2 << "\" y=\"" << y(0) - 4 << "\" text-anchor=\"middle\" fill=\"#999\">n/a</text>\n";
        continue;
      }
      const double yt = y(r->rate);
      svg << "<rect x=\"" << x << "\" y=\"" << yt << "\" width=\"" << bar << "\" height=\"" << y(0) - yt
          << "\" fill=\"" << Colour(colour_index[p]) << "\"><title>" << H(planners[p]) << ", " << H(groups[g])
          << ": " << H(RateText(*r)) << " (" << Count(*r) << ")</title></rect>\n";
      const double cx = x + bar / 2.0, lo = y(r->ci.low), hi = y(r->ci.high);
      svg << "<path d=\"M" << cx << " " << lo << "V" << hi << "M" << cx - 6 << " " << lo << "H" << cx + 6 << "M"
          << cx - 6 << " " << hi << "H" << cx + 6 << "\" stroke=\"#222\" stroke-width=\"1.5\" fill=\"none\"/>\n";
      svg << "<text x=\"" << cx << "\" y=\"" << std::min(yt, hi) - 5 << "\" text-anchor=\"middle\" fill=\"#222\">"
          << Fmt("%.0f", 100 * r->rate) << "</text>\n";
    }
    svg << "<text x=\"" << gx + group_w / 2.0 << "\" y=\"" << y(0) + 18 << "\" text-anchor=\"middle\" fill=\"#222\" "
        << "font-size=\"13\">" << H(groups[g]) << "</text>\n";
  }
  // Legend along the top.
  int lx = left;
  for (std::size_t p = 0; p < planners.size(); ++p) {
    svg << "<rect x=\"" << lx << "\" y=\"8\" width=\"14\" height=\"14\" fill=\"" << Colour(colour_index[p]) << "\"/>"
        << "<text x=\"" << lx + 19 << "\" y=\"19\" fill=\"#222\">" << H(planners[p]) << "</text>\n";
    lx += 30 + 8 * int(planners[p].size());
  }
  svg << "<text x=\"" << width - right << "\" y=\"19\" text-anchor=\"end\" fill=\"#666\">whiskers: 95 % Wilson interval</text>\n";
  svg << "</svg>\n";
  return svg.str();
}

std::string Tables(const Summary& s) {
  std::ostringstream h;
  h << "<h2>Success per planner</h2>\n<table><tr><th>planner</th><th>trials</th><th>success</th><th>single</th>"
       "<th>cluttered</th></tr>\n";
  for (const auto& [name, planner] : s.by_planner) {
    const auto& p = planner;  // clang 14 (the fuzz build) cannot capture a structured binding
    auto layout = [&](const char* l) {
      auto it = p.by_layout.find(l);
      return it == p.by_layout.end() ? std::string("<td class=\"num\">-</td>") : RateCell(it->second);
    };
    h << "<tr><td>" << H(name) << "</td><td class=\"num\">" << p.overall.trials << "</td>" << RateCell(p.overall)
      << layout(kSingle) << layout(kCluttered) << "</tr>\n";
  }
  h << "</table>\n";

  h << "<h2>Test cases</h2>\n<table><tr><th>scenario</th><th>planner</th><th>success</th><th>minimum</th>"
       "<th>result</th><th>failures</th></tr>\n";
  for (const auto& c : s.cases) {
    std::string failures;
    for (const auto& [o, n] : c.outcomes)
      if (o != "success") failures += (failures.empty() ? "" : ", ") + o + " " + std::to_string(n);
    h << "<tr" << (c.passed ? "" : " class=\"failed\"") << "><td>" << H(c.scenario) << (c.declutter ? " (declutter)" : "")
      << "</td><td>" << H(c.planner) << "</td>" << RateCell(c.rate) << "<td class=\"num\">"
      << (c.threshold ? Percent(*c.threshold) : "-") << "</td><td>"
      << (c.passed ? "<span class=\"badge pass\">pass</span>" : "<span class=\"badge fail\">FAIL</span>") << "</td><td>"
      << H(failures) << "</td></tr>\n";
  }
  h << "</table>\n";

  std::set<std::string> shape_set;
  for (const auto& [n, p] : s.by_planner)
    for (const auto& [shape, r] : p.by_shape) shape_set.insert(shape);
  if (!shape_set.empty()) {
    std::vector<std::string> shapes(shape_set.begin(), shape_set.end());
    shapes.push_back(kAll);
    h << "<h2>Per true shape and layout</h2>\n<p class=\"note\">As in Table III of Kundu et al. (2021): "
         "P = the detected shape equals the true shape, H = the pick succeeded.</p>\n";
    for (const auto& [name, p] : s.by_planner) {
      if (p.overall.trials == 0) continue;
      h << "<h3>" << H(name) << "</h3>\n<table><tr><th rowspan=\"2\">scene</th>";
      for (const auto& sh : shapes) h << "<th colspan=\"2\">" << H(sh) << "</th>";
      h << "</tr><tr>";
      for (std::size_t i = 0; i < shapes.size(); ++i) h << "<th>P</th><th>H</th>";
      h << "</tr>\n";
      for (const char* l : {kSingle, kCluttered, kAll}) {
        auto it = p.success.find(l);
        if (it == p.success.end()) continue;
        h << "<tr><td>" << l << "</td>";
        for (const auto& sh : shapes) {
          auto c = it->second.find(sh);
          if (c == it->second.end()) {
            h << "<td class=\"num\">-</td><td class=\"num\">-</td>";
            continue;
          }
          h << "<td class=\"num\">" << Percent(p.shape_detected.at(l).at(sh).rate) << "</td>" << RateCell(c->second);
        }
        h << "</tr>\n";
      }
      h << "</table>\n";
    }
  }

  h << "<h2>Outcomes</h2>\n<table><tr><th>planner</th>";
  for (const char* o : kOutcomes) h << "<th>" << o << "</th>";
  h << "</tr>\n";
  for (const auto& [name, p] : s.by_planner) {
    h << "<tr><td>" << H(name) << "</td>";
    for (const char* o : kOutcomes) h << "<td class=\"num\">" << p.outcomes.at(o) << "</td>";
    h << "</tr>\n";
  }
  h << "</table>\n";

  if (!s.robustness.empty()) {
    h << "<h2>Robustness under perturbation</h2>\n<p class=\"note\">Each trial also ran under perturbed draws "
         "of its scenario (--perturb). Robust: the mean share of draws that succeeded; nominal only: nominal "
         "successes that succeeded in fewer than half the draws.</p>\n"
      << "<table><tr><th>scenario</th><th>planner</th><th>trials</th><th>draws</th><th>nominal</th>"
         "<th>robust</th><th>every draw</th><th>nominal only</th></tr>\n";
    for (const auto& r : s.robustness)
      h << "<tr><td>" << H(r.scenario) << "</td><td>" << H(r.planner) << "</td><td class=\"num\">" << r.trials
        << "</td><td class=\"num\">" << r.draws << "</td>" << RateCell(r.nominal) << "<td class=\"num\">"
        << Percent(r.robust) << "</td>" << RateCell(r.all_draws) << "<td class=\"num\">" << r.nominal_only
        << "</td></tr>\n";
    h << "</table>\n";
  }

  if (!s.comparisons.empty()) {
    h << "<h2>Paired comparisons</h2>\n<p class=\"note\">Both planners on the same seeded scenes. A - B with "
         "Newcombe's paired 95 % interval; McNemar's test on the discordant pairs (exact binomial below "
      << kMcNemarExactBelow << " discordant pairs, else chi-square with continuity correction).</p>\n"
      << "<table><tr><th>A</th><th>B</th><th>scenario</th><th>pairs</th><th>both</th><th>only A</th>"
         "<th>only B</th><th>neither</th><th>A - B</th><th>95 % CI</th><th>test</th><th>p</th></tr>\n";
    for (const auto& c : s.comparisons) {
      const auto& t = c.test;
      h << "<tr><td>" << H(c.planner_a) << "</td><td>" << H(c.planner_b) << "</td><td>" << H(c.scenario)
        << "</td><td class=\"num\">" << t.pairs << "</td><td class=\"num\">" << t.both_success
        << "</td><td class=\"num\">" << t.only_a << "</td><td class=\"num\">" << t.only_b << "</td><td class=\"num\">"
        << t.both_fail << "</td><td class=\"num\">" << Fmt("%+.1f", 100 * t.difference) << " pts</td><td class=\"num\">["
        << Fmt("%+.1f", 100 * t.difference_ci.low) << ", " << Fmt("%+.1f", 100 * t.difference_ci.high)
        << "]</td><td>" << (t.method == "exact_binomial" ? "exact" : "chi2 cc") << "</td><td class=\"num\">"
        << Fmt("%.3g", t.p_value) << "</td></tr>\n";
    }
    h << "</table>\n";
  }

  if (!s.declutter.empty()) {
    h << "<h2>Declutter (VGN protocol)</h2>\n<p class=\"note\">Grasp success rate = successes / grasp "
         "attempts; declutter rate = objects removed / objects presented per round, averaged over rounds.</p>\n"
      << "<table><tr><th>scenario</th><th>planner</th><th>rounds</th><th>attempts</th><th>grasp success</th>"
         "<th>declutter rate</th><th>round ends</th></tr>\n";
    for (const auto& d : s.declutter) {
      std::string ends;
      for (const auto& [e, n] : d.round_ends) ends += (ends.empty() ? "" : ", ") + e + " " + std::to_string(n);
      h << "<tr><td>" << H(d.scenario) << "</td><td>" << H(d.planner) << "</td><td class=\"num\">" << d.rounds
        << "</td><td class=\"num\">" << d.attempts << "</td>" << RateCell(d.grasp_success) << "<td class=\"num\">"
        << Percent(d.declutter_rate) << "</td><td>" << H(ends) << "</td></tr>\n";
    }
    h << "</table>\n";
  }
  return h.str();
}

std::string Placeholder(const std::string& text) { return "<div class=\"placeholder\">" + H(text) + "</div>"; }

std::string ImageFileHtml(const std::string& rel, const std::string& alt, const std::filesystem::path& out_dir,
                          const ReportOptions& o, int width);

std::string ImageHtml(const TrialRecord& r, const std::filesystem::path& out_dir, const ReportOptions& o) {
  if (!r.image) return Placeholder("no image captured");
  return ImageFileHtml(*r.image, r.Describe(), out_dir, o, o.image_width);
}

// The grasp strip (approach, close, lift, hold from the recording camera) under the capture, and
// the link to the trial's 3D view when its page was written.
std::string TrialExtrasHtml(const TrialRecord& r, const std::filesystem::path& out_dir, const ReportOptions& o) {
  std::string h;
  if (r.strip_image) h += ImageFileHtml(*r.strip_image, "grasp strip: " + r.Describe(), out_dir, o, o.image_width);
  if (r.view) {
    const std::string page = TrialViewPage(*r.view);
    std::error_code ec;
    if (std::filesystem::is_regular_file(out_dir / page, ec)) h += "<a class=\"view\" href=\"" + H(page) + "\">3D view</a>";
  }
  return h;
}

std::string ImageFileHtml(const std::string& rel, const std::string& alt, const std::filesystem::path& out_dir,
                          const ReportOptions& o, int width) {
  const std::filesystem::path file = out_dir / rel;
  cv::Mat bgr;
  try {
    bgr = cv::imread(file.string(), cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    bgr.release();
  }
  if (bgr.empty()) return Placeholder("image missing or unreadable: " + rel);
  if (bgr.cols > width) {
    const int h = std::max(1, int(std::lround(double(bgr.rows) * width / bgr.cols)));
    cv::Mat small;
    cv::resize(bgr, small, cv::Size(width, h), 0, 0, cv::INTER_AREA);
    bgr = small;
  }
  std::vector<uchar> jpeg;
  if (!cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, o.jpeg_quality}))
    return Placeholder("JPEG encoding failed: " + rel);
  return "<img alt=\"" + H(alt) + "\" width=\"" + std::to_string(bgr.cols) + "\" height=\"" +
         std::to_string(bgr.rows) + "\" src=\"data:image/jpeg;base64," + Base64(jpeg.data(), jpeg.size()) + "\">";
}

std::string Gallery(const std::vector<TrialRecord>& input, const std::filesystem::path& out_dir,
                    const ReportOptions& o) {
  // Failures first, then successes. Within each, take the records of every (scenario,
  // planner) in turn, so that a capped gallery still shows each of them.
  std::vector<const TrialRecord*> order;
  for (const bool success : {false, true}) {
    std::map<std::pair<std::string, std::string>, std::vector<const TrialRecord*>> groups;
    for (const auto& r : input)
      if (r.success() == success) groups[{r.scenario, r.planner}].push_back(&r);
    for (auto& [key, g] : groups)
      std::sort(g.begin(), g.end(), [](const TrialRecord* a, const TrialRecord* b) {
        return std::tie(a->trial, a->pick) < std::tie(b->trial, b->pick);
      });
    for (std::size_t round = 0;; ++round) {
      bool any = false;
      for (const auto& [key, g] : groups)
        if (round < g.size()) {
          order.push_back(g[round]);
          any = true;
        }
      if (!any) break;
    }
  }
  const std::size_t failures = std::count_if(input.begin(), input.end(), [](const TrialRecord& r) { return !r.success(); });
  const std::size_t shown = std::min<std::size_t>(order.size(), o.max_gallery);
  std::ostringstream h;
  h << "<h2>Trials</h2>\n<p class=\"note\">Showing " << shown << " of " << input.size() << " records (" << failures
    << " failures), failures first, each scenario and planner in turn. Each first image is the captured colour frame with the executed handle drawn; below it, where recorded, the grasp from the recording camera (approach, close, lift, hold) and a link to the trial's 3D view.</p>\n";
  h << "<div class=\"gallery\">\n";
  for (std::size_t i = 0; i < shown; ++i) {
    const TrialRecord& r = *order[i];
    h << "<figure>" << ImageHtml(r, out_dir, o) << TrialExtrasHtml(r, out_dir, o) << "<figcaption><b>" << H(r.scenario) << "</b> trial " << r.trial;
    if (r.declutter) h << " pick " << r.pick;
    h << " &middot; " << H(r.planner) << " &middot; <span class=\"outcome " << (r.success() ? "success" : "failure")
      << "\">" << H(r.outcome) << "</span>";
    if (!r.target.empty()) h << "<br>target " << H(r.target) << " (" << H(r.target_shape) << ")";
    if (!r.detected_shape.empty()) h << ", detected " << H(r.detected_shape);
    if (!r.message.empty()) h << "<br><span class=\"msg\">" << H(r.message) << "</span>";
    h << "</figcaption></figure>\n";
  }
  h << "</div>\n";
  return h.str();
}

}  // namespace

std::string ReportHtml(const Summary& s, const std::vector<nlohmann::json>& records,
                       const std::filesystem::path& out_dir, const ReportOptions& o) {
  PB_CHECK(o.max_gallery >= 0, "max_gallery = " << o.max_gallery);
  PB_CHECK(o.image_width > 0, "image_width = " << o.image_width);
  PB_CHECK(o.jpeg_quality >= 0 && o.jpeg_quality <= 100, "jpeg_quality = " << o.jpeg_quality);
  std::vector<TrialRecord> recs;
  recs.reserve(records.size());
  for (std::size_t i = 0; i < records.size(); ++i)
    recs.push_back(ParseTrialRecord(records[i], "record " + std::to_string(i + 1)));

  int failed = 0;
  for (const auto& c : s.cases) failed += c.passed ? 0 : 1;
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" << H(o.title)
    << "</title>\n<style>" << kCss << "</style>\n</head>\n<body>\n";
  h << "<h1>" << H(o.title) << "</h1>\n<div class=\"meta\"><span class=\"badge " << (s.all_passed ? "pass" : "fail")
    << "\">" << (s.all_passed ? "PASSED" : "FAILED") << "</span> " << s.cases.size() - failed << " of "
    << s.cases.size() << " test cases passed &middot; " << s.records << " records (" << s.plain_trials << " trials, "
    << s.declutter_picks << " declutter picks) &middot; planners:";
  for (const auto& p : s.planners) h << " " << H(p);
  if (!s.pickbench_versions.empty()) {
    h << " &middot; pickbench";
    for (const auto& v : s.pickbench_versions) h << " " << H(v);
  }
  if (!s.mujoco_versions.empty()) {
    h << " &middot; MuJoCo";
    for (const auto& v : s.mujoco_versions) h << " " << H(v);
  }
  h << "</div>\n<p class=\"note\">Rates are successes / trials; grey brackets give the 95 % Wilson interval "
       "and the counts.</p>\n";
  h << "<h2>Success per true shape and planner</h2>\n" << BarChart(s);
  h << Tables(s);
  h << Gallery(recs, out_dir, o);
  h << "</body>\n</html>\n";
  return h.str();
}

void WriteReportHtml(const Summary& summary, const std::vector<nlohmann::json>& records,
                     const std::filesystem::path& out_dir, const std::filesystem::path& file,
                     const ReportOptions& options) {
  WriteTextFile(file, ReportHtml(summary, records, out_dir, options));
}

bool WriteResults(const std::vector<nlohmann::json>& records, const SuccessThresholds& thresholds,
                  const std::filesystem::path& out_dir, const ReportOptions& options) {
  if (!std::filesystem::is_directory(out_dir))
    throw InputError(out_dir.string() + ": results directory does not exist");
  const Summary s = Summarize(records, thresholds);
  WriteSummaryJson(s, out_dir / "summary.json");
  WriteSummaryMarkdown(s, out_dir / "summary.md");
  WriteTrialViews(records, out_dir, options.max_gallery);  // the gallery's 3D views, linked from report.html
  WriteReportHtml(s, records, out_dir, out_dir / "report.html", options);
  return WriteJUnitXml(s, out_dir / "junit.xml");
}

}  // namespace pb
