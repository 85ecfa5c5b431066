#include "sim/depth_noise.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <vector>

#include "pipeline/core/check.h"

namespace pb {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Per-pixel flags from the deterministic pass over the ideal depth.
constexpr std::uint8_t kNoReading = 1;  // no surface, out of range or projector shadow
constexpr std::uint8_t kEdge = 2;       // next to a depth discontinuity
constexpr std::uint8_t kWindowLost = 4; // scratch of MarkWindowSupport

// In the working copy of the ideal depth every pixel without a surface (NaN, <= 0, inf)
// holds 0, so that "has a surface" is the single comparison z > 0.
bool HasSurface(float z) { return z > 0.0f; }

// Tables of the 128-layer normal ziggurat (Doornik 2005, "An improved ziggurat method to
// generate normal random samples"): x[i] are the layer edges, ratio[i] = x[i + 1] / x[i].
struct Ziggurat {
  static constexpr int kLayers = 128;
  static constexpr double kR = 3.442619855899;       // start of the tail
  static constexpr double kV = 9.91256303526217e-3;  // area of each layer
  std::array<double, kLayers + 1> x{};
  std::array<double, kLayers> ratio{};

  Ziggurat() {
    double f = std::exp(-0.5 * kR * kR);
    x[0] = kV / f;  // the base layer, with the tail folded in
    x[1] = kR;
    x[kLayers] = 0.0;
    for (int i = 2; i < kLayers; ++i) {
      x[i] = std::sqrt(-2.0 * std::log(kV / x[i - 1] + f));
      f = std::exp(-0.5 * x[i] * x[i]);
    }
    for (int i = 0; i < kLayers; ++i) ratio[i] = x[i + 1] / x[i];
  }
};

const Ziggurat& ZigguratTables() {
  static const Ziggurat tables;
  return tables;
}

// The random numbers of one frame. The caller's mt19937_64 seeds a xoshiro256** stream
// (Blackman and Vigna) with exactly four draws, so that the caller's generator advances by
// the same amount whatever the image, and the per-pixel draws cost a few instructions
// (mt19937_64 through libstdc++ costs ~45 instructions). The distributions are our own formulas, so a
// seed gives the same image with any standard library (the std ones are implementation-
// defined).
class Draws {
 public:
  explicit Draws(std::mt19937_64& rng) : zig_(ZigguratTables()) {
    for (auto& word : s_) word = rng();
    if ((s_[0] | s_[1] | s_[2] | s_[3]) == 0) s_[0] = 1;  // the one forbidden state
  }

  std::uint64_t Next() {
    const std::uint64_t result = std::rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = std::rotl(s_[3], 45);
    return result;
  }

  // Uniform in [0, 1).
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

  // Standard normal by the ziggurat: one 64-bit draw and no transcendental function in
  // ~99 % of the calls, several times faster than Box-Muller. The layer comes from the
  // low 7 bits, the abscissa from the top 53, so the two are independent.
  double Gaussian() {
    const std::uint64_t bits = Next();
    const int i = static_cast<int>(bits & 0x7f);
    const double u = 2.0 * (static_cast<double>(bits >> 11) * 0x1.0p-53) - 1.0;
    if (std::abs(u) < zig_.ratio[i]) [[likely]] return u * zig_.x[i];
    return GaussianSlow(i, u);
  }

 private:
  // The rare cases of the ziggurat, kept out of line so that the fast path inlines.
  [[gnu::noinline]] double GaussianSlow(int i, double u) {
    for (;;) {
      if (i == 0) return Tail(u < 0.0);
      const double x = u * zig_.x[i];
      const double f0 = std::exp(-0.5 * (zig_.x[i] * zig_.x[i] - x * x));
      const double f1 = std::exp(-0.5 * (zig_.x[i + 1] * zig_.x[i + 1] - x * x));
      if (f1 + Uniform() * (f0 - f1) < 1.0) return x;
      const std::uint64_t bits = Next();
      i = static_cast<int>(bits & 0x7f);
      u = 2.0 * (static_cast<double>(bits >> 11) * 0x1.0p-53) - 1.0;
      if (std::abs(u) < zig_.ratio[i]) return u * zig_.x[i];
    }
  }

  // Marsaglia's tail beyond R.
  double Tail(bool negative) {
    double x, y;
    do {
      x = std::log(1.0 - Uniform()) / Ziggurat::kR;  // 1 - U is in (0, 1]: log is finite
      y = std::log(1.0 - Uniform());
    } while (-2.0 * y < x * x);
    return negative ? x - Ziggurat::kR : Ziggurat::kR - x;
  }

  const Ziggurat& zig_;
  std::uint64_t s_[4];
};

void CheckConfig(const KinectV1NoiseConfig& c) {
  PB_CHECK(c.min_range > 0.0 && c.max_range > c.min_range,
           "kinect_v1: need 0 < min_range < max_range, got min_range = "
               << c.min_range << " m, max_range = " << c.max_range << " m");
  PB_CHECK(c.sigma0 >= 0.0 && c.sigma_quad >= 0.0 && std::isfinite(c.sigma_z0),
           "kinect_v1: sigma0 = " << c.sigma0 << ", sigma_quad = " << c.sigma_quad
                                  << " must be >= 0");
  PB_CHECK(c.baseline > 0.0, "kinect_v1: baseline = " << c.baseline << " m must be > 0");
  PB_CHECK(c.disparity_focal > 0.0,
           "kinect_v1: disparity_focal = " << c.disparity_focal << " px must be > 0");
  PB_CHECK(c.subpixel >= 0.0, "kinect_v1: subpixel = " << c.subpixel << " px must be >= 0");
  // Bounds the table of quantised depths (a few thousand entries for real sensors).
  PB_CHECK(c.subpixel == 0.0 || c.baseline * c.disparity_focal / c.subpixel / c.min_range < 1e6,
           "kinect_v1: baseline * disparity_focal / subpixel / min_range = "
               << c.baseline * c.disparity_focal / c.subpixel / c.min_range
               << " disparity steps is implausibly fine (must be < 1e6)");
  PB_CHECK(c.projector_offset_sign == 1.0 || c.projector_offset_sign == -1.0 ||
               c.projector_offset_sign == 0.0,
           "kinect_v1: projector_offset_sign = " << c.projector_offset_sign
                                                 << " must be +1, -1 or 0");
  PB_CHECK(c.edge_jump > 0.0, "kinect_v1: edge_jump = " << c.edge_jump << " must be > 0");
  PB_CHECK(c.edge_dropout >= 0.0 && c.edge_dropout <= 1.0,
           "kinect_v1: edge_dropout = " << c.edge_dropout << " must be in [0, 1]");
  PB_CHECK(c.lateral_px >= 0.0 && c.lateral_px <= 10.0,
           "kinect_v1: lateral_px = " << c.lateral_px << " px must be in [0, 10]");
  PB_CHECK(c.shift_px >= 0.0 && c.shift_px <= 2.0,
           "kinect_v1: shift_px = " << c.shift_px << " px must be in [0, 2]");
  PB_CHECK(c.window >= 1 && c.window <= 31 && c.window % 2 == 1,
           "kinect_v1: window = " << c.window << " px must be odd, 1-31");
  PB_CHECK(c.window_support >= 0.0 && c.window_support <= 1.0,
           "kinect_v1: window_support = " << c.window_support << " must be in [0, 1]");
  PB_CHECK(c.grazing_deg > 0.0 && c.grazing_deg <= 90.0,
           "kinect_v1: grazing_deg = " << c.grazing_deg << " must be in (0, 90]");
  PB_CHECK(c.grazing_ramp_deg >= 0.0 && c.grazing_ramp_deg <= c.grazing_deg,
           "kinect_v1: grazing_ramp_deg = " << c.grazing_ramp_deg
                                            << " must be in [0, grazing_deg]");
  PB_CHECK(c.dark_luminance >= 0.0 && c.dark_luminance <= 1.0,
           "kinect_v1: dark_luminance = " << c.dark_luminance << " must be in [0, 1]");
  PB_CHECK(c.dark_dropout >= 0.0 && c.dark_dropout <= 1.0,
           "kinect_v1: dark_dropout = " << c.dark_dropout << " must be in [0, 1]");
}

// Marks kNoReading (no surface, out of range) and kEdge from the ideal depth.
void MarkRangeAndEdges(const KinectV1NoiseConfig& c, const cv::Mat& ideal, cv::Mat& flags) {
  const float min_range = static_cast<float>(c.min_range);
  const float max_range = static_cast<float>(c.max_range);
  const float jump = static_cast<float>(c.edge_jump);
  // A discontinuity between two pixels: one has no surface, or the relative jump is large.
  auto is_jump = [jump](float a, float b) {
    const bool sa = HasSurface(a), sb = HasSurface(b);
    if (sa != sb) return true;
    if (!sa) return false;
    return std::abs(a - b) > jump * std::min(a, b);
  };
  for (int v = 0; v < ideal.rows; ++v) {
    const float* z = ideal.ptr<float>(v);
    const float* z_down = v + 1 < ideal.rows ? ideal.ptr<float>(v + 1) : nullptr;
    std::uint8_t* f = flags.ptr<std::uint8_t>(v);
    std::uint8_t* f_down = z_down ? flags.ptr<std::uint8_t>(v + 1) : nullptr;
    for (int u = 0; u < ideal.cols; ++u) {
      if (!HasSurface(z[u]) || z[u] < min_range || z[u] > max_range) f[u] |= kNoReading;
      if (u + 1 < ideal.cols && is_jump(z[u], z[u + 1])) {
        f[u] |= kEdge;
        f[u + 1] |= kEdge;
      }
      if (z_down && is_jump(z[u], z_down[u])) {
        f[u] |= kEdge;
        f_down[u] |= kEdge;
      }
    }
  }
}

// Marks kNoReading on pixels the projector cannot light (see the header, step 2).
void MarkProjectorShadows(const KinectV1NoiseConfig& c, const CameraIntrinsics& k,
                          const cv::Mat& ideal, cv::Mat& flags) {
  if (c.projector_offset_sign == 0.0) return;
  const bool plus_x = c.projector_offset_sign > 0.0;
  // Float: u_p is needed to ~1e-4 px, and a float division is faster.
  const float fb = static_cast<float>(k.fx * c.baseline);
  const int w = ideal.cols;
  for (int v = 0; v < ideal.rows; ++v) {
    const float* z = ideal.ptr<float>(v);
    std::uint8_t* f = flags.ptr<std::uint8_t>(v);
    // In the mirrored image (-x projector) the same right-to-left scan applies.
    float min_up = std::numeric_limits<float>::infinity();
    for (int i = w - 1; i >= 0; --i) {
      const int u = plus_x ? i : w - 1 - i;
      if (!HasSurface(z[u])) continue;
      const float up = static_cast<float>(i) - fb / z[u];
      if (min_up <= up) {
        f[u] |= kNoReading;
      } else {
        min_up = up;
      }
    }
  }
}

// The per-frame buffers, kept per thread between frames: a fresh multi-megabyte buffer costs
// its pages' first-touch faults every frame (measured: more than the noise itself).
struct Scratch {
  cv::Mat ideal, flags, noise, holes;
  std::vector<float> shift, white;
  std::vector<double> sums, column;
  std::vector<int> integral;
};
Scratch& ThreadScratch() {
  thread_local Scratch scratch;
  return scratch;
}

// A standard normal field correlated over a w x w window: white noise on the image padded by
// w / 2 on every side, summed over each pixel's window and divided by w, so every pixel is
// N(0, 1) and two pixels (du, dv) apart share (w - |du|)(w - |dv|) / w^2 of it. Separable
// running sums in double; `white` and `rows` are scratch buffers.
void WindowField(Draws& draws, int w, cv::Mat& field, std::vector<float>& white,
                 std::vector<double>& rows, std::vector<double>& col) {
  const int W = field.cols, H = field.rows, r = w / 2;
  const int pw = W + 2 * r, ph = H + 2 * r;
  white.resize(static_cast<std::size_t>(pw) * ph);
  for (float& x : white) x = static_cast<float>(draws.Gaussian());
  // Horizontal sums: rows[y * W + u] = sum of white[y][u .. u + w - 1].
  rows.resize(static_cast<std::size_t>(ph) * W);
  for (int y = 0; y < ph; ++y) {
    const float* in = white.data() + static_cast<std::size_t>(y) * pw;
    double* out = rows.data() + static_cast<std::size_t>(y) * W;
    double sum = 0.0;
    for (int k = 0; k < w; ++k) sum += in[k];
    out[0] = sum;
    for (int u = 1; u < W; ++u) {
      sum += in[u + w - 1] - in[u - 1];
      out[u] = sum;
    }
  }
  // Vertical sums of those, scaled to unit variance.
  const double scale = 1.0 / w;
  col.assign(static_cast<std::size_t>(W), 0.0);
  for (int y = 0; y < w; ++y)
    for (int u = 0; u < W; ++u) col[u] += rows[static_cast<std::size_t>(y) * W + u];
  for (int v = 0; v < H; ++v) {
    float* out = field.ptr<float>(v);
    if (v > 0)
      for (int u = 0; u < W; ++u)
        col[u] += rows[static_cast<std::size_t>(v + w - 1) * W + u] -
                  rows[static_cast<std::size_t>(v - 1) * W + u];
    for (int u = 0; u < W; ++u) out[u] = static_cast<float>(col[u] * scale);
  }
}

// Step 3: clears the reading of pixels whose window (clipped to the image) has fewer than
// `support` of its pixels with a reading, from an integral image of the readings.
void MarkWindowSupport(int w, double support, cv::Mat& flags, std::vector<int>& integral) {
  if (support <= 0.0 || w <= 1) return;
  const int W = flags.cols, H = flags.rows, r = w / 2;
  integral.assign(static_cast<std::size_t>(W + 1) * (H + 1), 0);
  auto at = [&](int v, int u) -> int& { return integral[static_cast<std::size_t>(v) * (W + 1) + u]; };
  for (int v = 0; v < H; ++v) {
    const std::uint8_t* f = flags.ptr<std::uint8_t>(v);
    int row = 0;
    for (int u = 0; u < W; ++u) {
      row += (f[u] & kNoReading) ? 0 : 1;
      at(v + 1, u + 1) = at(v, u + 1) + row;
    }
  }
  for (int v = 0; v < H; ++v) {
    const int v0 = std::max(v - r, 0), v1 = std::min(v + r + 1, H);
    std::uint8_t* f = flags.ptr<std::uint8_t>(v);
    for (int u = 0; u < W; ++u) {
      if (f[u] & kNoReading) continue;
      const int u0 = std::max(u - r, 0), u1 = std::min(u + r + 1, W);
      const int lit = at(v1, u1) - at(v0, u1) - at(v1, u0) + at(v0, u0);
      if (lit < support * (v1 - v0) * (u1 - u0)) f[u] |= kWindowLost;
    }
  }
  for (int v = 0; v < H; ++v) {
    std::uint8_t* f = flags.ptr<std::uint8_t>(v);
    for (int u = 0; u < W; ++u)
      if (f[u] & kWindowLost) f[u] = static_cast<std::uint8_t>((f[u] & ~kWindowLost) | kNoReading);
  }
}

}  // namespace

DepthNoiseProfile ParseDepthNoiseProfile(const std::string& name) {
  if (name == "ideal") return DepthNoiseProfile::kIdeal;
  if (name == "kinect_v1") return DepthNoiseProfile::kKinectV1;
  if (name == "realsense_d435") return DepthNoiseProfile::kRealSenseD435;
  throw InputError("unknown depth noise profile '" + name + "' (valid: ideal, kinect_v1, realsense_d435)");
}

std::string ToString(DepthNoiseProfile profile) {
  switch (profile) {
    case DepthNoiseProfile::kIdeal:
      return "ideal";
    case DepthNoiseProfile::kKinectV1:
      return "kinect_v1";
    case DepthNoiseProfile::kRealSenseD435:
      return "realsense_d435";
  }
  PB_CHECK(false, "unknown DepthNoiseProfile " << static_cast<int>(profile));
}

KinectV1NoiseConfig RealSenseD435NoiseConfig(double focal_px) {
  KinectV1NoiseConfig c;
  c.min_range = 0.2;
  c.max_range = 10.0;
  c.baseline = 0.050;
  c.disparity_focal = focal_px;
  c.sigma0 = 0.0;
  c.sigma_quad = 0.08 / (focal_px * c.baseline);
  c.sigma_z0 = 0.0;
  c.subpixel = 1.0 / 32.0;
  c.projector_offset_sign = 1.0;
  c.window = 7;
  c.window_support = 0.5;
  c.shift_px = 0.5;
  c.lateral_px = 1.0;
  return c;
}

KinectV1NoiseConfig DepthNoiseConfigFor(const CameraConfig& camera) {
  KinectV1NoiseConfig c = ParseDepthNoiseProfile(camera.noise) == DepthNoiseProfile::kRealSenseD435
                              ? RealSenseD435NoiseConfig(camera.fy)
                              : KinectV1NoiseConfig{};
  c.min_range = camera.min_range;
  c.max_range = camera.max_range;
  c.sigma0 *= camera.noise_scale;
  c.sigma_quad *= camera.noise_scale;
  return c;
}

double KinectV1SigmaZ(const KinectV1NoiseConfig& c, double z) {
  return c.sigma0 + c.sigma_quad * (z - c.sigma_z0) * (z - c.sigma_z0);
}

double KinectV1QuantisationStep(const KinectV1NoiseConfig& c, double z) {
  return c.subpixel > 0.0 ? z * z * c.subpixel / (c.baseline * c.disparity_focal) : 0.0;
}

double KinectV1NoiseSigma(const KinectV1NoiseConfig& c, double z) {
  const double sigma = KinectV1SigmaZ(c, z), step = KinectV1QuantisationStep(c, z);
  return std::sqrt(std::max(sigma * sigma - step * step / 12.0, 0.0));
}

void ApplyDepthNoise(DepthNoiseProfile profile, const KinectV1NoiseConfig& c,
                     const CameraIntrinsics& k, const cv::Mat& rgb, cv::Mat& depth,
                     std::mt19937_64& rng) {
  PB_CHECK(depth.type() == CV_32FC1,
           "depth must be CV_32FC1 (metres), got " << cv::typeToString(depth.type()));
  PB_CHECK(depth.cols == k.width && depth.rows == k.height,
           "depth is " << depth.cols << "x" << depth.rows << " but the intrinsics say " << k.width
                       << "x" << k.height);
  PB_CHECK(rgb.empty() || (rgb.type() == CV_8UC3 && rgb.size() == depth.size()),
           "rgb must be empty or CV_8UC3 of the depth size, got "
               << cv::typeToString(rgb.type()) << " " << rgb.cols << "x" << rgb.rows);
  PB_CHECK(k.fx > 0.0 && k.fy > 0.0, "fx = " << k.fx << ", fy = " << k.fy << " must be > 0");
  CheckConfig(c);
  if (profile == DepthNoiseProfile::kIdeal) return;

  const int w = depth.cols, h = depth.rows;
  Scratch& scratch = ThreadScratch();
  cv::Mat& ideal = scratch.ideal;
  ideal.create(h, w, CV_32FC1);
  for (int v = 0; v < h; ++v) {
    const float* in = depth.ptr<float>(v);
    float* out = ideal.ptr<float>(v);
    for (int u = 0; u < w; ++u) out[u] = in[u] > 0.0f && std::isfinite(in[u]) ? in[u] : 0.0f;
  }
  cv::Mat& flags = scratch.flags;
  flags.create(h, w, CV_8UC1);
  flags.setTo(cv::Scalar(0));
  MarkRangeAndEdges(c, ideal, flags);
  MarkProjectorShadows(c, k, ideal, flags);

  // Viewing-ray directions (a_u, b_v, 1): the point at pixel (u, v) is z (a_u, b_v, 1).
  std::vector<double> a(static_cast<std::size_t>(w));
  for (int u = 0; u < w; ++u) a[static_cast<std::size_t>(u)] = (u - k.cx) / k.fx;
  const double cos_grazing = std::cos(c.grazing_deg * kDegToRad);
  const double cos_grazing_sq = cos_grazing * cos_grazing;
  const double ramp_start_deg = c.grazing_deg - c.grazing_ramp_deg;
  const double cos_ramp_start = std::cos(ramp_start_deg * kDegToRad);
  const double cos_ramp_start_sq = cos_ramp_start * cos_ramp_start;
  const int max_jitter = static_cast<int>(std::ceil(2.0 * c.lateral_px));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const bool quantise = c.subpixel > 0.0;
  // b f_d / s: the depth times the disparity in steps of s.
  const double bf_s = quantise ? c.baseline * c.disparity_focal / c.subpixel : 0.0;
  // The depth of each whole number of disparity steps, NaN outside the working range: a
  // table instead of a second division per pixel. Entry 0 (infinitely far) is NaN.
  std::vector<float> quantised_z;
  if (quantise) {
    quantised_z.resize(static_cast<std::size_t>(bf_s / c.min_range) + 2, nan);
    for (std::size_t k_steps = 1; k_steps < quantised_z.size(); ++k_steps) {
      const double z_q = bf_s / static_cast<double>(k_steps);
      if (z_q >= c.min_range && z_q <= c.max_range) quantised_z[k_steps] = static_cast<float>(z_q);
    }
  }
  // Rec. 601 luma in integers: dark when 299 R + 587 G + 114 B < dark_luminance * 255000.
  const double dark_luma_1000 = c.dark_luminance * 255000.0;
  // b f_d: the depth times the disparity in px.
  const double bf = c.baseline * c.disparity_focal;
  const float edge_jump = static_cast<float>(c.edge_jump);

  // sigma_n(z) in disparity (units of s, or px when not quantising) on a 0.5 mm grid of z over
  // the working range: a table instead of a square root and two divisions per pixel (sigma
  // changes by less than 0.1 % per 0.5 mm).
  constexpr double kSigmaTableStep = 0.0005;  // m
  const double disparity_unit = quantise ? bf_s : bf;  // b f_d / s, or b f_d
  std::vector<float> sigma_disparity(
      static_cast<std::size_t>((c.max_range - c.min_range) / kSigmaTableStep) + 2);
  for (std::size_t i = 0; i < sigma_disparity.size(); ++i) {
    const double z = c.min_range + i * kSigmaTableStep;
    sigma_disparity[i] = static_cast<float>(KinectV1NoiseSigma(c, z) * disparity_unit / (z * z));
  }
  auto sigma_at = [&](double z) {
    const double i = std::clamp((z - c.min_range) / kSigmaTableStep + 0.5, 0.0,
                                static_cast<double>(sigma_disparity.size() - 1));
    return static_cast<double>(sigma_disparity[static_cast<std::size_t>(i)]);
  };

  // 3. Window support, after range and shadows.
  MarkWindowSupport(c.window, c.window_support, flags, scratch.integral);

  // The random fields, in a fixed order and number for the image size: the grid shifts (two
  // per pixel, raster order), then the disparity noise field, then the hole field.
  Draws draws(rng);
  std::vector<float>& shift = scratch.shift;
  shift.resize(static_cast<std::size_t>(2) * w * h);
  for (float& x : shift) x = static_cast<float>(draws.Gaussian());
  cv::Mat& noise = scratch.noise;
  cv::Mat& holes = scratch.holes;
  noise.create(h, w, CV_32FC1);
  holes.create(h, w, CV_32FC1);
  WindowField(draws, c.window, noise, scratch.white, scratch.sums, scratch.column);
  WindowField(draws, c.window, holes, scratch.white, scratch.sums, scratch.column);

  for (int v = 0; v < h; ++v) {
    const float* z_row = ideal.ptr<float>(v);
    const float* z_up = ideal.ptr<float>(std::max(v - 1, 0));
    const float* z_down = ideal.ptr<float>(std::min(v + 1, h - 1));
    const std::uint8_t* f_row = flags.ptr<std::uint8_t>(v);
    const cv::Vec3b* rgb_row = rgb.empty() ? nullptr : rgb.ptr<cv::Vec3b>(v);
    const float* n_row = noise.ptr<float>(v);
    const float* h_row = holes.ptr<float>(v);
    const float* s_row = shift.data() + static_cast<std::size_t>(2) * w * v;
    const double b_v = (v - k.cy) / k.fy;
    const double b_up = (std::max(v - 1, 0) - k.cy) / k.fy;
    const double b_down = (std::min(v + 1, h - 1) - k.cy) / k.fy;
    float* out = depth.ptr<float>(v);

    for (int u = 0; u < w; ++u) {
      if (f_row[u] & kNoReading) {
        out[u] = nan;
        continue;
      }
      const double z0 = z_row[u];
      const double au = a[static_cast<std::size_t>(u)];

      // 4. Loss probability: grazing angle (from one-sided differences towards the smoother
      // neighbour), depth edge, dark material.
      double keep = 1.0;  // probability of keeping the reading
      const int ul = std::max(u - 1, 0), ur = std::min(u + 1, w - 1);
      const float zl = z_row[ul], zr = z_row[ur];
      const bool left_ok = ul != u && HasSurface(zl);
      const bool right_ok = ur != u && HasSurface(zr);
      const bool up_ok = v > 0 && HasSurface(z_up[u]);
      const bool down_ok = v + 1 < h && HasSurface(z_down[u]);
      if ((left_ok || right_ok) && (up_ok || down_ok)) {
        const bool use_right = right_ok && (!left_ok || std::abs(zr - z0) <= std::abs(zl - z0));
        const int un = use_right ? ur : ul;
        const double zn = use_right ? zr : zl;
        const bool use_down =
            down_ok && (!up_ok || std::abs(z_down[u] - z0) <= std::abs(z_up[u] - z0));
        const double zm = use_down ? z_down[u] : z_up[u];
        const double bm = use_down ? b_down : b_up;
        const double anu = a[static_cast<std::size_t>(un)];
        // Tangents P(neighbour) - P(u, v); their signs do not matter for |cos|.
        const double tx = zn * anu - z0 * au, ty = (zn - z0) * b_v, tz = zn - z0;
        const double sx = (zm - z0) * au, sy = zm * bm - z0 * b_v, sz = zm - z0;
        const double nx = ty * sz - tz * sy, ny = tz * sx - tx * sz, nz = tx * sy - ty * sx;
        // Compared as cos^2 (angle between normal and ray) times the squared norms: no
        // division, sqrt or acos outside the ramp.
        const double ray_dot_sq = (nx * au + ny * b_v + nz) * (nx * au + ny * b_v + nz);
        const double norms_sq = (nx * nx + ny * ny + nz * nz) * (au * au + b_v * b_v + 1.0);
        if (ray_dot_sq < cos_grazing_sq * norms_sq) {
          out[u] = nan;
          continue;
        }
        if (ray_dot_sq < cos_ramp_start_sq * norms_sq) {
          const double angle_deg = std::acos(std::sqrt(ray_dot_sq / norms_sq)) / kDegToRad;
          keep *= 1.0 - (angle_deg - ramp_start_deg) / c.grazing_ramp_deg;
        }
      }
      const bool edge = f_row[u] & kEdge;
      if (edge) keep *= 1.0 - c.edge_dropout;
      if (rgb_row) {
        const cv::Vec3b& p = rgb_row[u];
        const int luma_1000 = 299 * p[0] + 587 * p[1] + 114 * p[2];  // 255000 = white
        if (luma_1000 < dark_luma_1000) keep *= 1.0 - c.dark_dropout;
      }
      // Correlated draw: Phi(h) is uniform on [0, 1] at every pixel.
      if (keep < 1.0 && 0.5 * std::erfc(-h_row[u] * std::numbers::sqrt2 / 2) < 1.0 - keep) {
        out[u] = nan;
        continue;
      }

      // 5. Lateral: an edge pixel takes the true depth of a pixel nearby; elsewhere the depth
      // is interpolated at the shifted grid position (within one smooth surface only).
      double z = z0;
      const double su = s_row[2 * u], sv = s_row[2 * u + 1];
      if (edge) {
        if (c.lateral_px > 0.0) {
          const int du = std::clamp(static_cast<int>(std::lround(c.lateral_px * su)),
                                    -max_jitter, max_jitter);
          const int dv = std::clamp(static_cast<int>(std::lround(c.lateral_px * sv)),
                                    -max_jitter, max_jitter);
          const int us = std::clamp(u + du, 0, w - 1), vs = std::clamp(v + dv, 0, h - 1);
          if (flags.at<std::uint8_t>(vs, us) & kNoReading) {
            out[u] = nan;
            continue;
          }
          z = ideal.at<float>(vs, us);
        }
      } else if (c.shift_px > 0.0) {
        const double x = std::clamp(u + c.shift_px * su, 0.0, w - 1.0);
        const double y = std::clamp(v + c.shift_px * sv, 0.0, h - 1.0);
        const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
        const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
        const float c00 = ideal.at<float>(y0, x0), c10 = ideal.at<float>(y0, x1);
        const float c01 = ideal.at<float>(y1, x0), c11 = ideal.at<float>(y1, x1);
        const float z0f = z_row[u];
        auto same_surface = [&](float zc) {
          return HasSurface(zc) && std::abs(zc - z0f) <= edge_jump * std::min(zc, z0f);
        };
        if (same_surface(c00) && same_surface(c10) && same_surface(c01) && same_surface(c11)) {
          const double fx = x - x0, fy = y - y0;
          z = (1 - fy) * ((1 - fx) * c00 + fx * c10) + fy * ((1 - fx) * c01 + fx * c11);
        }
      }

      // 6. Axial noise in disparity, correlated over the window, then 7. quantisation.
      const double sigma_d = sigma_at(z);
      if (quantise) {
        // In steps of s: bf_s / z plus the noise; truncating steps + 0.5 rounds a positive
        // disparity (std::round is a libm call).
        const double steps_real = bf_s / z + sigma_d * n_row[u];
        const double half_up = steps_real > 0.0 ? steps_real + 0.5 : 0.0;
        const std::size_t steps = half_up < static_cast<double>(quantised_z.size())
                                      ? static_cast<std::size_t>(half_up)
                                      : 0;  // z < min_range
        out[u] = quantised_z[steps];
      } else {
        const double d = bf / z + sigma_d * n_row[u];
        const double zq = d > 0.0 ? bf / d : 0.0;
        out[u] = zq >= c.min_range && zq <= c.max_range ? static_cast<float>(zq) : nan;
      }
    }
  }
}

}  // namespace pb
