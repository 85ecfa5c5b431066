#include "pipeline/validation/reachability.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <mutex>
#include <random>
#include <regex>
#include <thread>

#include "pipeline/core/check.h"
#include "pipeline/core/pose.h"
#include "pipeline/perception/oracle_planner.h"

namespace pb {
namespace {

// The truth of a scene that holds the one test object.
class OneObjectTruth : public Truth {
 public:
  explicit OneObjectTruth(TrueObject o) : o_(std::move(o)) {}
  std::vector<TrueObject> Objects() const override { return {o_}; }

 private:
  TrueObject o_;
};

std::shared_ptr<const std::vector<Eigen::Vector3d>> SurfacePoints(const ValidationObject& o) {
  auto pts = std::make_shared<std::vector<Eigen::Vector3d>>();
  switch (o.shape) {
    case Shape::kBox:
      for (int i = 0; i < 8; ++i)
        pts->emplace_back((i & 1 ? 0.5 : -0.5) * o.size.x(), (i & 2 ? 0.5 : -0.5) * o.size.y(),
                          (i & 4 ? 0.5 : -0.5) * o.size.z());
      break;
    case Shape::kCylinder:
      for (int k = 0; k < 16; ++k) {
        const double t = k * M_PI / 8;
        for (double z : {-0.5 * o.height, 0.5 * o.height})
          pts->emplace_back(o.radius * std::cos(t), o.radius * std::sin(t), z);
      }
      break;
    default:
      for (int k = 0; k < 16; ++k) {
        const double t = k * M_PI / 8;
        pts->emplace_back(o.radius * std::cos(t), o.radius * std::sin(t), 0);
        pts->emplace_back(o.radius * std::cos(t), 0, o.radius * std::sin(t));
      }
      break;
  }
  return pts;
}


}  // namespace

Eigen::Isometry3d RestingPose(const ValidationObject& o, const std::string& pose, const Placement& at) {
  const bool lying = pose == "lying";
  PB_CHECK(pose == "standing" || lying, "unknown pose '" << pose << "'");
  double z = 0;
  switch (o.shape) {
    case Shape::kBox: z = lying ? o.size.y() / 2 : o.size.z() / 2; break;
    case Shape::kCylinder: z = lying ? o.radius : o.height / 2; break;
    default: z = o.radius; break;
  }
  Eigen::Isometry3d X_NO = Eigen::Isometry3d::Identity();
  X_NO.linear() = Eigen::AngleAxisd(at.heading, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  // Lying: object y becomes vertical, object z horizontal (along N's y at heading 0).
  if (lying) X_NO.linear() = X_NO.linear() * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  X_NO.translation() = Eigen::Vector3d(at.x, at.y, z);
  return X_NO;
}

double FootprintRadius(const ValidationObject& o, const std::string& pose) {
  const bool lying = pose == "lying";
  switch (o.shape) {
    case Shape::kBox:
      return lying ? std::hypot(o.size.x(), o.size.z()) / 2 : std::hypot(o.size.x(), o.size.y()) / 2;
    case Shape::kCylinder: return lying ? std::hypot(o.radius, o.height / 2) : o.radius;
    default: return o.radius;
  }
}

void MakeGrid(const PickCell& cell, const ValidationConfig& v, const ValidationObject& object,
              const std::string& pose, std::vector<double>& xs, std::vector<double>& ys) {
  const double r = FootprintRadius(object, pose) + 0.005;
  auto axis = [&](double interior, std::vector<double>& out) {
    out.clear();
    const double span = interior - 2 * r;
    if (span < 0)
      throw InputError("validation.objects: " + object.name + " (" + pose + ", footprint radius " +
                       std::to_string(r - 0.005) + " m) does not fit in the bin");
    const int n = static_cast<int>(std::floor(span / v.grid_step + 1e-9)) + 1;
    const double start = -(n - 1) * v.grid_step / 2;
    for (int i = 0; i < n; ++i) out.push_back(start + i * v.grid_step);
  };
  axis(cell.bin_interior.x(), xs);
  axis(cell.bin_interior.y(), ys);
}

std::string CauseOf(const std::string& reason) {
  static const std::regex kPair(R"(([A-Za-z0-9_]+) reaches ([A-Za-z0-9_]+))");
  std::smatch m;
  if (std::regex_search(reason, m, kPair)) return m[1].str() + " vs " + m[2].str();
  // Drop the numbers: "width 120 mm outside ..." and "... (0.3 mm)" vary per handle.
  std::string s = reason.substr(0, reason.find('('));
  s = std::regex_replace(s, std::regex(R"([0-9]+(\.[0-9]+)?(e[-+]?[0-9]+)?)"), "#");
  while (!s.empty() && (s.back() == ' ' || s.back() == ':')) s.pop_back();
  return s.empty() ? "unknown" : s;
}

ReachSample CheckPlacement(const PickCell& cell, const PickConfig& pick, const ValidationObject& object,
                           const std::string& pose, const Placement& at, int max_handles) {
  ReachSample s;
  s.at = at;
  TrueObject t;
  t.name = object.name;
  t.shape = object.shape;
  t.radius = object.radius;
  t.height = object.height;
  t.mass = object.mass;
  t.size = object.shape == Shape::kBox        ? object.size
           : object.shape == Shape::kCylinder ? Eigen::Vector3d(2 * object.radius, 2 * object.radius, object.height)
                                              : Eigen::Vector3d::Constant(2 * object.radius);
  t.X_BO = cell.X_BN * RestingPose(object, pose, at);
  t.instance_id = 1;
  t.surface_points = SurfacePoints(object);
  const OneObjectTruth truth(t);
  OraclePlanner oracle(truth, cell);
  std::mt19937_64 rng(0);  // the oracle draws nothing
  const PlanResult plan = oracle.Plan(RgbdFrame{}, object.name, cell.gripper, rng);
  s.handles = static_cast<int>(plan.handles.size());
  if (plan.handles.empty()) {
    s.cause = CauseOf(plan.reason.empty() ? "no handle" : plan.reason);
    s.detail = plan.reason;
    return s;
  }
  std::map<std::string, int> count;
  std::vector<std::string> order;
  const int n = std::min<int>({max_handles, pick.max_handles, s.handles});
  for (int i = 0; i < n; ++i) {
    HandlePlan hp = PlanHandle(plan.handles[i], cell.observe_q, cell, pick);
    if (hp.reason.empty()) {
      s.feasible = true;
      s.handle_index = i;
      s.plan = std::move(hp);
      s.handle_width = plan.handles[i].width;
      return s;
    }
    if (s.detail.empty()) s.detail = hp.reason;
    const std::string c = CauseOf(hp.reason);
    if (count[c]++ == 0) order.push_back(c);
  }
  // The most frequent cause; ties go to the one met first (the better-ranked handle).
  int best = -1;
  for (const auto& c : order)
    if (count[c] > best) best = count[c], s.cause = c;
  return s;
}

double ReachMap::CellFraction(int ix, int iy) const {
  int ok = 0;
  for (int k = 0; k < headings; ++k) ok += At(ix, iy, k).feasible;
  return static_cast<double>(ok) / headings;
}

double ReachMap::PickableFraction() const {
  if (samples.empty()) return 0;
  int ok = 0;
  for (const auto& s : samples) ok += s.feasible;
  return static_cast<double>(ok) / samples.size();
}

std::vector<std::pair<std::string, int>> ReachMap::Causes() const {
  std::map<std::string, int> count;
  for (const auto& s : samples)
    if (!s.feasible) ++count[s.cause];
  std::vector<std::pair<std::string, int>> out(count.begin(), count.end());
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  return out;
}

ReachMap MakeReachMap(const PickCell& cell, const CellConfig& config, const ValidationObject& object,
                      const std::string& pose, int threads) {
  ReachMap m;
  m.object = object.name;
  m.pose = pose;
  MakeGrid(cell, config.validation, object, pose, m.xs, m.ys);
  // A sphere looks the same at every heading; a box and a cylinder repeat after pi.
  m.headings = object.shape == Shape::kSphere ? 1 : config.validation.headings;
  const std::size_t n = m.xs.size() * m.ys.size() * m.headings;
  m.samples.resize(n);
  PickConfig pick = config.pick;
  pick.max_branches = std::min(pick.max_branches, config.validation.max_branches);
  std::atomic<std::size_t> next{0};
  std::mutex error_mutex;
  std::exception_ptr error;
  auto work = [&] {
    try {
      for (std::size_t i = next++; i < n; i = next++) {
        const std::size_t k = i % m.headings, cellix = i / m.headings;
        Placement at{m.xs[cellix % m.xs.size()], m.ys[cellix / m.xs.size()], M_PI * k / m.headings};
        m.samples[i] = CheckPlacement(cell, pick, object, pose, at, config.validation.max_handles);
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next = n;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, threads); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  return m;
}

}  // namespace pb
