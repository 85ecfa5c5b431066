#include "pipeline/perception/handle_search.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "pipeline/core/check.h"

namespace pb {

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Candidate {
  Eigen::Isometry3d X_BT;
  double width = 0.0, opening = 0.0, score = 0.0;
  int group = 0;
};

Eigen::Vector3d Rotate(const Eigen::Vector3d& v, const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()) * v;
}

// Counts scene points inside the finger and hand volumes of X_BT (stops at the first when
// count_all is false). Tool-frame boxes, see HandleIsClear.
int CountHits(const Eigen::Isometry3d& X_BT, double opening, const std::vector<Eigen::Vector3f>& pts,
              const GripperSpec& g, const HandleSearchParams& p, bool count_all) {
  const Eigen::Matrix3f Rt = X_BT.linear().transpose().cast<float>();
  const Eigen::Vector3f t = X_BT.translation().cast<float>();
  const float cl = static_cast<float>(p.clearance);
  const float fx = static_cast<float>(g.finger_width / 2) + cl;
  const float y_in = static_cast<float>(opening / 2) - cl;
  const float y_out = static_cast<float>(opening / 2 + g.finger_thickness) + cl;
  const float z_lo = static_cast<float>(-g.finger_depth / 2 - p.approach_travel);
  const float z_hi = static_cast<float>(g.finger_depth / 2) + cl;
  const float gap = static_cast<float>(g.TcpDepth(std::clamp(opening, 0.0, kRg2MaxOpening)) - g.HousingDepth());
  const float hx = static_cast<float>(p.hand_half_x) + cl, hy = static_cast<float>(p.hand_half_y) + cl;
  const float hz_hi = -gap + cl, hz_lo = -gap - static_cast<float>(p.hand_check_depth);
  int hits = 0;
  for (const Eigen::Vector3f& pt : pts) {
    const Eigen::Vector3f q = Rt * (pt - t);
    const float ay = std::abs(q.y());
    bool in = std::abs(q.x()) <= fx && ay >= y_in && ay <= y_out && q.z() >= z_lo && q.z() <= z_hi;
    if (!in && p.check_hand)
      in = std::abs(q.x()) <= hx && ay <= hy && q.z() >= hz_lo && q.z() <= hz_hi;
    if (in) {
      ++hits;
      if (!count_all) return hits;
    }
  }
  return hits;
}

double RotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

std::string Mm(double m) {
  std::ostringstream os;
  os.precision(3);
  os << m * 1000.0 << " mm";
  return os.str();
}

}  // namespace

void ValidateParams(const HandleSearchParams& p) {
  PB_CHECK(p.width_margin >= 0.0, "HandleSearchParams.width_margin = " << p.width_margin);
  PB_CHECK(p.opening_margin >= 0.0, "HandleSearchParams.opening_margin = " << p.opening_margin);
  PB_CHECK(p.clearance >= 0.0, "HandleSearchParams.clearance = " << p.clearance);
  PB_CHECK(p.approach_travel >= 0.0, "HandleSearchParams.approach_travel = " << p.approach_travel);
  PB_CHECK(p.search_step > 0.0, "HandleSearchParams.search_step = " << p.search_step);
  PB_CHECK(p.max_pullback >= 0.0 && p.pullback_step > 0.0,
           "HandleSearchParams.max_pullback = " << p.max_pullback << ", pullback_step = "
                                                << p.pullback_step);
  PB_CHECK(p.max_steps_each_side >= 0 && p.max_steps_each_side <= 100,
           "HandleSearchParams.max_steps_each_side = " << p.max_steps_each_side);
  PB_CHECK(p.sphere_closing_angles >= 1 && p.sphere_closing_angles <= 90,
           "HandleSearchParams.sphere_closing_angles = " << p.sphere_closing_angles);
  PB_CHECK(p.approach_tilt >= 0.0 && p.approach_tilt < kPi / 2,
           "HandleSearchParams.approach_tilt = " << p.approach_tilt);
  PB_CHECK(p.max_upward_approach >= -1.0 && p.max_upward_approach <= 1.0,
           "HandleSearchParams.max_upward_approach = " << p.max_upward_approach);
  PB_CHECK(p.scene_radius > 0.0, "HandleSearchParams.scene_radius = " << p.scene_radius);
  PB_CHECK(p.max_handles >= 1, "HandleSearchParams.max_handles = " << p.max_handles);
  PB_CHECK(p.hand_half_x > 0.0 && p.hand_half_y > 0.0 && p.hand_check_depth >= 0.0,
           "HandleSearchParams hand box: " << p.hand_half_x << ", " << p.hand_half_y << ", "
                                           << p.hand_check_depth);
}

SceneCloud MakeSceneCloud(const RgbdFrame& frame, int stride) {
  PB_CHECK(stride >= 1, "stride = " << stride);
  if (frame.depth.type() != CV_32FC1 || frame.depth.cols != frame.intrinsics.width ||
      frame.depth.rows != frame.intrinsics.height)
    throw InputError("MakeSceneCloud: frame '" + frame.camera_name +
                     "': depth must be CV_32FC1 of the intrinsics' size");
  SceneCloud s;
  s.stride = stride;
  s.camera_B = frame.X_BC.translation();
  const CameraIntrinsics& k = frame.intrinsics;
  const Eigen::Matrix3f R = frame.X_BC.linear().cast<float>();
  const Eigen::Vector3f t = frame.X_BC.translation().cast<float>();
  s.points_B.reserve(static_cast<std::size_t>(k.width / stride + 1) * static_cast<std::size_t>(k.height / stride + 1));
  for (int v = 0; v < k.height; v += stride) {
    const float* row = frame.depth.ptr<float>(v);
    const float yz = static_cast<float>((v - k.cy) / k.fy);
    for (int u = 0; u < k.width; u += stride) {
      const float z = row[u];
      if (!(z > 0.0f) || !std::isfinite(z)) continue;
      const Eigen::Vector3f p_C(static_cast<float>((u - k.cx) / k.fx) * z, yz * z, z);
      s.points_B.push_back(R * p_C + t);
    }
  }
  return s;
}

bool HandleIsClear(const Eigen::Isometry3d& X_BT, double opening, const SceneCloud& scene,
                   const GripperSpec& gripper, const HandleSearchParams& params, int* hits) {
  ValidateParams(params);
  const int n = CountHits(X_BT, opening, scene.points_B, gripper, params, hits != nullptr);
  if (hits) *hits = n;
  return n == 0;
}

HandleSearchResult SearchHandles(const PrimitiveFit& fit, const std::vector<SurfaceSegment>& segs,
                                 const RgbdFrame& frame, const SceneCloud& scene,
                                 const GripperSpec& g, const HandleSearchParams& p) {
  ValidateParams(p);
  PB_CHECK(g.max_opening > 0.0 && g.finger_width > 0.0 && g.finger_depth > 0.0 &&
               g.finger_thickness > 0.0,
           "GripperSpec: max_opening " << g.max_opening << ", finger width " << g.finger_width
                                       << ", depth " << g.finger_depth << ", thickness "
                                       << g.finger_thickness);
  HandleSearchResult out;
  if (!fit.ok()) {
    out.reason = "no grasp: no primitive shape (" + fit.reason + ")";
    return out;
  }
  const Eigen::Vector3d centre = fit.pose.translation();
  const Eigen::Vector3d cam = frame.X_BC.translation();
  // Obstacles near the object, once per search.
  std::vector<Eigen::Vector3f> local;
  const float r2 = static_cast<float>(p.scene_radius * p.scene_radius);
  const Eigen::Vector3f cf = centre.cast<float>();
  for (const auto& q : scene.points_B)
    if ((q - cf).squaredNorm() <= r2) local.push_back(q);

  const double max_span = g.max_opening - 2 * p.width_margin;
  const double half_pad = g.finger_depth / 2;
  std::vector<Candidate> cands;
  int group = 0;
  auto view_angle = [&](const Eigen::Vector3d& tcp, const Eigen::Vector3d& approach) {
    return std::acos(std::clamp(approach.dot((tcp - cam).normalized()), -1.0, 1.0));
  };
  // Adds one candidate if its finger volumes are clear.
  auto consider = [&](const Eigen::Vector3d& tcp, const Eigen::Vector3d& approach,
                      const Eigen::Vector3d& closing, double width, double base_score) {
    ++out.candidates;
    Candidate c;
    c.width = width;
    c.opening = std::min(g.max_opening, width + 2 * p.opening_margin);
    // Deepest first; when a finger or the hand touches the scene (typically the bin floor
    // under a low object), pull the tool back along the approach in steps while the pads
    // still overlap the object by min_pad_overlap.
    double pulled = -1;
    for (double back = 0.0; back <= p.max_pullback + 1e-9; back += p.pullback_step) {
      c.X_BT = ToolFrame(tcp - back * approach, approach, closing);
      if (CountHits(c.X_BT, c.opening, local, g, p, false) == 0) {
        pulled = back;
        break;
      }
    }
    if (pulled < 0) {
      ++out.rejected_collision;
      return;
    }
    // Higher on the object is better in a bin: the wrist and the camera stay above the
    // front lip and the neighbours.
    c.score = base_score - 0.3 * view_angle(tcp, approach) / (kPi / 2) -
              0.2 * pulled / std::max(p.max_pullback, 1e-9) +
              p.height_preference * (c.X_BT.translation().z() - centre.z());
    c.group = group;
    cands.push_back(c);
  };
  // Positions along `axis` from the centre outward: 0, +step, -step, ... within max_off.
  auto offsets = [&](double span) {
    std::vector<double> o{0.0};
    const double max_off = std::max(0.0, span / 2 - g.finger_width / 2 - p.clearance);
    for (int k = 1; k <= p.max_steps_each_side; ++k) {
      if (k * p.search_step > max_off + 1e-9) break;
      o.push_back(k * p.search_step);
      o.push_back(-k * p.search_step);
    }
    return std::make_pair(o, max_off);
  };

  const Eigen::Matrix3d R = fit.pose.linear();
  if (fit.shape == Shape::kBox) {
    for (int f : fit.box_faces) {
      const SurfaceSegment& s = segs.at(static_cast<std::size_t>(f));
      const Eigen::Vector3d n = frame.X_BC.linear() * s.normal;
      const Eigen::Vector3d approach = -n;
      if (approach.z() > p.max_upward_approach) continue;
      int ia = 0;
      for (int a = 1; a < 3; ++a)
        if (std::abs(R.col(a).dot(n)) > std::abs(R.col(ia).dot(n))) ia = a;
      const double depth = fit.extent(ia);
      const double insert = depth > 0 ? std::min(depth / 2, half_pad) : half_pad;
      const Eigen::Vector3d face_pt = frame.X_BC * s.centroid;
      const Eigen::Vector3d base = centre + n * (n.dot(face_pt - centre)) - n * insert;
      for (int ic = 0; ic < 3; ++ic) {
        if (ic == ia) continue;
        const int is = 3 - ia - ic;
        const double width = fit.extent(ic);
        if (!(width > 0.0)) continue;
        if (width > max_span) {
          ++out.rejected_width;
          continue;
        }
        const auto [offs, max_off] = offsets(fit.extent(is));
        // Closing across the narrower span first (the paper's minor axis).
        const double axis_pref = width <= fit.extent(is) ? 0.0 : 0.1;
        // Level against the face, and (when the fingers close horizontally across a side
        // face) pitched down about the closing axis, pads still on the two faces: the hand
        // passes higher over the bin's front lip.
        for (double pitch : {0.0, p.approach_pitch}) {
          if (pitch != 0.0 && (p.approach_pitch == 0.0 || std::abs(R.col(ic).z()) > 0.3 ||
                               std::abs(approach.z()) > 0.5))
            continue;
          Eigen::Vector3d d = Rotate(approach, R.col(ic), pitch);
          if (d.z() > approach.z() + 1e-9) d = Rotate(approach, R.col(ic), -pitch);
          if (d.z() > p.max_upward_approach) continue;
          for (double o : offs) {
            consider(base + o * R.col(is), d, R.col(ic), width,
                     1.0 - axis_pref - 0.3 * std::abs(o) / (max_off + p.search_step) - 0.05 * pitch);
          }
          ++group;
        }
      }
    }
  } else if (fit.shape == Shape::kCylinder) {
    const Eigen::Vector3d a = R.col(2);
    const double width = 2 * fit.radius;
    const double insert = std::min(fit.radius, half_pad);
    if (width > max_span) {
      ++out.rejected_width;
    } else {
      const Eigen::Vector3d v = centre - cam;
      const Eigen::Vector3d side = v - v.dot(a) * a;
      if (side.norm() > 1e-6) {
        const Eigen::Vector3d d0 = side.normalized();
        for (double tilt : {0.0, p.approach_tilt, -p.approach_tilt}) {
          if (tilt != 0.0 && p.approach_tilt == 0.0) continue;
          const Eigen::Vector3d d_level = Rotate(d0, a, tilt);
          const Eigen::Vector3d closing = a.cross(d_level);
          // Level with the axis, then pitched down about the closing axis (the pads still
          // close across the diameter): the hand passes higher over the bin's front lip.
          for (double pitch : {0.0, p.approach_pitch}) {
            if (pitch != 0.0 && p.approach_pitch == 0.0) continue;
            Eigen::Vector3d d = Rotate(d_level, closing, pitch);
            if (d.z() > d_level.z() + 1e-9) d = Rotate(d_level, closing, -pitch);
            if (d.z() > p.max_upward_approach) continue;
            const auto [offs, max_off] = offsets(fit.length);
            for (double o : offs)
              consider(centre + o * a - d * (fit.radius - insert), d, closing, width,
                       1.0 - 0.3 * std::abs(o) / (max_off + p.search_step) - 0.1 * std::abs(tilt) -
                           0.05 * pitch);
            ++group;
          }
        }
      }
      // Across the end cap facing the camera.
      const Eigen::Vector3d ac = a.dot(cam - centre) > 0 ? a : Eigen::Vector3d(-a);
      if (fit.cap_segment >= 0 || ac.dot((cam - centre).normalized()) > 0.5) {
        const Eigen::Vector3d approach = -ac;
        if (approach.z() <= p.max_upward_approach) {
          const Eigen::Vector3d tcp = centre + ac * (fit.length / 2 - std::min(fit.length / 2, half_pad));
          for (int k = 0; k < p.sphere_closing_angles; ++k) {
            const double th = kPi * k / p.sphere_closing_angles;
            consider(tcp, approach, std::cos(th) * R.col(0) + std::sin(th) * R.col(1), width, 0.8);
          }
          ++group;
        }
      }
    }
  } else if (fit.shape == Shape::kSphere) {
    const double width = 2 * fit.radius;
    const double insert = std::min(fit.radius, half_pad);
    if (width > max_span) {
      ++out.rejected_width;
    } else {
      const Eigen::Vector3d d0 = (centre - cam).normalized();
      // The view direction, then turned left and right about the vertical, then each of
      // those levelled to horizontal.
      std::vector<Eigen::Vector3d> dirs;
      for (double yaw : {0.0, p.approach_tilt, -p.approach_tilt}) {
        if (yaw != 0.0 && p.approach_tilt == 0.0) continue;
        const Eigen::Vector3d d = Rotate(d0, Eigen::Vector3d::UnitZ(), yaw);
        dirs.push_back(d);
        const Eigen::Vector3d horiz(d.x(), d.y(), 0.0);
        if (horiz.norm() > 0.3 && horiz.normalized().dot(d) < std::cos(0.1))
          dirs.push_back(horiz.normalized());
      }
      for (const Eigen::Vector3d& d : dirs) {
        if (d.z() > p.max_upward_approach) continue;
        Eigen::Vector3d e1 = d.cross(Eigen::Vector3d::UnitZ());
        e1 = e1.norm() > 1e-6 ? Eigen::Vector3d(e1.normalized()) : d.unitOrthogonal();
        const Eigen::Vector3d e2 = d.cross(e1);
        for (int k = 0; k < p.sphere_closing_angles; ++k) {
          const double th = kPi * k / p.sphere_closing_angles;
          const Eigen::Vector3d closing = std::cos(th) * e1 + std::sin(th) * e2;
          consider(centre - d * (fit.radius - insert), d, closing, width,
                   1.0 - 0.1 * std::abs(closing.z()) - (&d != &dirs[0] ? 0.05 : 0.0));
        }
        ++group;
      }
    }
  }

  // Diverse order: the best of each group (face, approach) first, then the second best of
  // each, ...; near-duplicates dropped.
  std::map<int, std::vector<Candidate>> by_group;
  for (const Candidate& c : cands) by_group[c.group].push_back(c);
  std::vector<std::pair<int, Candidate>> ranked;  // (rank in group, candidate)
  for (auto& [gid, v] : by_group) {
    std::stable_sort(v.begin(), v.end(), [](const Candidate& x, const Candidate& y) { return x.score > y.score; });
    for (std::size_t i = 0; i < v.size(); ++i) ranked.emplace_back(static_cast<int>(i), v[i]);
  }
  std::stable_sort(ranked.begin(), ranked.end(), [](const auto& x, const auto& y) {
    return x.first < y.first || (x.first == y.first && x.second.score > y.second.score);
  });
  for (const auto& [rank, c] : ranked) {
    (void)rank;
    if (static_cast<int>(out.handles.size()) >= p.max_handles) break;
    bool dup = false;
    for (const GraspHandle& h : out.handles)
      if ((h.position() - c.X_BT.translation()).norm() < p.distinct_distance &&
          RotationAngle(h.X_BT.linear(), c.X_BT.linear()) < p.distinct_angle)
        dup = true;
    if (dup) continue;
    GraspHandle h;
    h.X_BT = c.X_BT;
    h.width = c.width;
    h.score = c.score;
    h.shape = fit.shape;
    out.handles.push_back(h);
  }
  if (out.handles.empty()) {
    std::ostringstream os;
    os << "no grasp for the " << ToString(fit.shape) << ": " << out.candidates
       << " candidate(s), " << out.rejected_collision << " with a finger or the hand in the scene";
    if (out.rejected_width > 0)
      os << "; " << out.rejected_width << " span(s) wider than D - 2 margin = " << Mm(max_span);
    if (out.candidates == 0 && out.rejected_width == 0) os << "; no approach from the visible side";
    out.reason = os.str();
  }
  return out;
}

}  // namespace pb
