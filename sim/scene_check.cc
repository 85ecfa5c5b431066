#include "sim/scene_check.h"

#include <algorithm>
#include <map>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "pipeline/campaign/object_library.h"
#include "pipeline/campaign/suite.h"
#include "pipeline/core/check.h"
#include "pipeline/core/random.h"
#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/sim_state.h"
#include "sim/truth.h"

namespace pb {

namespace {

std::string Mm(double m) {
  std::ostringstream os;
  os.precision(3);
  os << m * 1000 << " mm";
  return os.str();
}

// The spans a two-finger grasp can close across (m): a box's sides, a cylinder's diameter and
// height, a sphere's diameter, a mesh's box.
std::vector<double> Spans(const SceneObject& o) {
  switch (o.shape) {
    case Shape::kCylinder: return {2 * o.radius, o.height};
    case Shape::kSphere: return {2 * o.radius};
    default: return {o.size.x(), o.size.y(), o.size.z()};
  }
}

// Why a settle failed, in the author's words.
std::string Kind(const std::string& what) {
  if (what.find("interpenetrate") != std::string::npos) return "overlap_at_spawn";
  if (what.find("not inside the bin") != std::string::npos) return "out_of_bin";
  if (what.find("cannot drop") != std::string::npos || what.find("cannot stand") != std::string::npos) return "cannot_place";
  return "not_at_rest";
}

std::string Hint(const std::string& kind, const Scenario& sc) {
  if (kind == "not_at_rest")
    return " - still rocking or rolling at the end of placement.settle_time (" + std::to_string(sc.placement.settle_time) +
           " s): meshes and bottles that rock on a rim need placement.rest_angular about 0.2 rad/s, or a longer settle_time";
  if (kind == "out_of_bin") return " - it came to rest on the lip or outside: lower placement.drop_height, raise placement.margin, or use fewer objects";
  if (kind == "overlap_at_spawn") return " - objects placed inside each other: move the poses apart";
  if (kind == "cannot_place") return " - the pile is too high for the bin: fewer or smaller objects";
  return "";
}

}  // namespace

SceneCheckReport CheckScene(const Scenario& base, const SceneCheckOptions& opt) {
  PB_CHECK(opt.seeds >= 1, "check: seeds must be >= 1");
  SceneCheckReport report;
  report.scenario = base.name;
  std::set<std::pair<std::string, std::string>> size_reported;
  std::string scene_key;
  std::shared_ptr<const SimScene> scene;
  std::unique_ptr<Renderer> renderer;
  const double largest = GripperSpec{}.max_opening - base.cell.pick.open_clearance;
  for (int k = 0; k < opt.seeds; ++k) {
    const std::uint64_t seed = TrialSeed(opt.suite_seed, base.SeedName(), k);
    const Scenario sc = ScenarioForSeed(base, seed);
    SeedCheck sr;
    sr.seed = seed;
    std::string key;
    for (const auto& o : sc.objects) key += ConfigToJson(o).dump();
    if (key != scene_key) {
      renderer.reset();
      scene = SimScene::Build(sc);  // bad input (a mesh that cannot be read) ends the check
      renderer = std::make_unique<Renderer>(*scene);
      scene_key = key;
    }
    for (const auto& o : scene->objects()) sr.objects.push_back(o.name);
    // Sizes against the RG2, once per object.
    for (const SceneObject& o : scene->objects()) {
      const std::vector<double> spans = Spans(o);
      const double lo = *std::min_element(spans.begin(), spans.end()), hi = *std::max_element(spans.begin(), spans.end());
      if (lo > largest && size_reported.insert({o.name, "too_large"}).second)
        report.issues.push_back({seed, o.name, "too_large",
                                 "narrowest side " + Mm(lo) + " is wider than the RG2 can close across (" +
                                     Mm(GripperSpec{}.max_opening) + " opening less pick.open_clearance " +
                                     Mm(base.cell.pick.open_clearance) + ")"});
      if (hi < opt.min_graspable_span && size_reported.insert({o.name, "too_small"}).second)
        report.issues.push_back({seed, o.name, "too_small",
                                 "widest side " + Mm(hi) + " is below " + Mm(opt.min_graspable_span) +
                                     ", too small for the RG2's pads to hold"});
    }
    SimState state(scene);
    try {
      const SettleReport settle = PlaceAndSettle(state, seed);
      sr.settled = true;
      sr.settle_time_s = settle.settle_time;
      std::mt19937_64 light_rng = DeriveRng(seed, RngStream::kLights);
      const RgbdFrame frame = renderer->Render(state, scene->wrist_camera_id(), VaryLights(sc, light_rng));
      sr.wrist_rgb = frame.rgb.clone();
      const std::vector<ObjectTruth> truth = ComputeTruth(state, frame);
      for (std::size_t i = 0; i < truth.size(); ++i) {
        sr.visible_pixels.push_back(truth[i].visible_pixels);
        const bool target = sc.target.random() || sc.target.name == truth[i].name || sc.campaign.declutter;
        if (target && truth[i].visible_pixels < opt.min_visible_pixels)
          report.issues.push_back({seed, truth[i].name, "hidden",
                                   "shows " + std::to_string(truth[i].visible_pixels) + " pixels to the wrist camera (below " +
                                       std::to_string(opt.min_visible_pixels) + "): hidden under others or out of view"});
      }
    } catch (const SceneNotSettledError& e) {
      const std::string kind = Kind(e.what());
      report.issues.push_back({seed, "", kind, e.what() + Hint(kind, sc)});
    } catch (const SimUnstableError& e) {
      report.issues.push_back({seed, "", "unstable", std::string("the simulation became unstable: ") + e.what()});
    } catch (const InputError& e) {
      const std::string kind = Kind(e.what());
      report.issues.push_back({seed, "", kind, e.what() + Hint(kind, sc)});
    }
    report.seeds.push_back(std::move(sr));
  }
  return report;
}

nlohmann::json SceneCheckReport::ToJson() const {
  nlohmann::json j = {{"scenario", scenario}, {"ok", ok()}};
  j["seeds"] = nlohmann::json::array();
  for (const auto& s : seeds) {
    nlohmann::json o = {{"seed", s.seed}, {"settled", s.settled}, {"settle_time_s", s.settle_time_s}};
    for (std::size_t i = 0; i < s.objects.size(); ++i) {
      o["objects"].push_back(s.objects[i]);
      if (i < s.visible_pixels.size()) o["visible_pixels"][s.objects[i]] = s.visible_pixels[i];
    }
    j["seeds"].push_back(o);
  }
  j["issues"] = nlohmann::json::array();
  for (const auto& i : issues)
    j["issues"].push_back({{"seed", i.seed}, {"object", i.object}, {"kind", i.kind}, {"message", i.message}});
  return j;
}

std::string SceneCheckReport::Text() const {
  std::ostringstream os;
  int settled = 0;
  for (const auto& s : seeds) settled += s.settled;
  os << scenario << ": " << settled << " of " << seeds.size() << " seeds settled, " << issues.size() << " issue(s)\n";
  for (const auto& i : issues)
    os << "  seed " << i.seed << (i.object.empty() ? "" : " " + i.object) << ": " << i.kind << ": " << i.message << "\n";
  return os.str();
}

cv::Mat ContactSheet(const SceneCheckReport& r, const SceneCheckOptions& opt) {
  const int n = static_cast<int>(r.seeds.size());
  const int cols = std::min(n, 4), rows = (n + cols - 1) / cols;
  const int tw = opt.thumb_width, th = tw * 3 / 4, label = 34;
  cv::Mat sheet(rows * (th + label), cols * tw, CV_8UC3, cv::Scalar(255, 255, 255));
  std::map<std::uint64_t, int> issues;
  for (const auto& i : r.issues) ++issues[i.seed];
  for (int k = 0; k < n; ++k) {
    const SeedCheck& s = r.seeds[k];
    const cv::Rect cell((k % cols) * tw, (k / cols) * (th + label), tw, th);
    if (!s.wrist_rgb.empty()) {
      cv::Mat small;
      cv::resize(s.wrist_rgb, small, cell.size(), 0, 0, cv::INTER_AREA);
      small.copyTo(sheet(cell));
    } else {
      sheet(cell).setTo(cv::Scalar(60, 60, 60));
      cv::putText(sheet, "did not settle", {cell.x + 20, cell.y + th / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.7,
                  cv::Scalar(255, 80, 80), 2);
    }
    const int bad = issues.count(s.seed) ? issues[s.seed] : 0;
    const std::string text = "seed " + std::to_string(s.seed % 1000000) + ": " +
                             (bad ? std::to_string(bad) + " issue(s)" : "ok") + ", " +
                             std::to_string(s.objects.size()) + " objects";
    cv::putText(sheet, text, {cell.x + 6, cell.y + th + 23}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
                bad ? cv::Scalar(200, 30, 30) : cv::Scalar(30, 120, 30), 1, cv::LINE_AA);
  }
  return sheet;  // RGB
}

}  // namespace pb
