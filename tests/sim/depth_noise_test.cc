#include "sim/depth_noise.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <vector>

#include "pipeline/core/check.h"

namespace pb {
namespace {

const float kNaN = std::numeric_limits<float>::quiet_NaN();
const CameraIntrinsics kK;  // 640 x 480, f = 525 px (FACTS.md)

cv::Mat Constant(double z) { return cv::Mat(kK.height, kK.width, CV_32FC1, cv::Scalar(z)); }

// Depth of the plane through (0, 0, z_axis) whose normal is tilted by tilt_deg from the
// optical axis about the camera y axis; NaN where a ray misses it.
cv::Mat TiltedPlane(double tilt_deg, double z_axis) {
  const double t = tilt_deg * std::numbers::pi / 180.0;
  const Eigen::Vector3d n(std::sin(t), 0.0, std::cos(t));
  const double d = n.z() * z_axis;
  cv::Mat depth(kK.height, kK.width, CV_32FC1);
  for (int v = 0; v < kK.height; ++v) {
    for (int u = 0; u < kK.width; ++u) {
      const double z = d / n.dot(kK.Backproject(u, v, 1.0));
      depth.at<float>(v, u) = z > 0.0 && std::isfinite(z) ? static_cast<float>(z) : kNaN;
    }
  }
  return depth;
}

// A wall at z_far with a box face at z_near over columns [u0, u1) and rows [v0, v1).
constexpr int kBoxU0 = 300, kBoxU1 = 380, kBoxV0 = 180, kBoxV1 = 300;
cv::Mat BoxOnWall(double z_near, double z_far) {
  cv::Mat depth = Constant(z_far);
  depth(cv::Rect(kBoxU0, kBoxV0, kBoxU1 - kBoxU0, kBoxV1 - kBoxV0)).setTo(z_near);
  return depth;
}

// A scene that reaches every random step: box on a wall, a floor at a grazing-ramp angle,
// a dark patch and a hole.
void BusyScene(cv::Mat& depth, cv::Mat& rgb) {
  depth = BoxOnWall(0.8, 1.5);
  const cv::Mat floor = TiltedPlane(70.0, 1.2);
  floor(cv::Rect(0, 360, kK.width, 120)).copyTo(depth(cv::Rect(0, 360, kK.width, 120)));
  depth(cv::Rect(20, 20, 30, 30)).setTo(kNaN);
  rgb = cv::Mat(kK.height, kK.width, CV_8UC3, cv::Scalar(200, 180, 160));
  rgb(cv::Rect(450, 100, 100, 100)).setTo(cv::Scalar(5, 5, 5));
}

bool BitIdentical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && a.isContinuous() && b.isContinuous() &&
         std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}

double NaNFraction(const cv::Mat& depth, const cv::Rect& roi) {
  int nan = 0;
  for (int v = roi.y; v < roi.y + roi.height; ++v) {
    for (int u = roi.x; u < roi.x + roi.width; ++u) nan += std::isnan(depth.at<float>(v, u));
  }
  return static_cast<double>(nan) / roi.area();
}

struct Stats {
  double mean = 0.0, std = 0.0;
  int valid = 0;
};
Stats Measure(const cv::Mat& depth) {
  Stats s;
  double sum = 0.0, sum_sq = 0.0;
  for (auto it = depth.begin<float>(); it != depth.end<float>(); ++it) {
    if (std::isnan(*it)) continue;
    sum += *it;
    sum_sq += static_cast<double>(*it) * *it;
    ++s.valid;
  }
  s.mean = sum / s.valid;
  s.std = std::sqrt(sum_sq / s.valid - s.mean * s.mean);
  return s;
}

cv::Mat Noisy(const cv::Mat& ideal, const KinectV1NoiseConfig& config, std::uint64_t seed,
              const cv::Mat& rgb = cv::Mat()) {
  cv::Mat depth = ideal.clone();
  std::mt19937_64 rng(seed);
  ApplyDepthNoise(DepthNoiseProfile::kKinectV1, config, kK, rgb, depth, rng);
  return depth;
}

TEST(DepthNoiseTest, ProfileNamesRoundTrip) {
  for (auto p : {DepthNoiseProfile::kIdeal, DepthNoiseProfile::kKinectV1, DepthNoiseProfile::kRealSenseD435}) {
    EXPECT_EQ(ParseDepthNoiseProfile(ToString(p)), p);
  }
  EXPECT_EQ(ToString(DepthNoiseProfile::kKinectV1), "kinect_v1");
  try {
    ParseDepthNoiseProfile("kinect");
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'kinect'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("ideal, kinect_v1"), std::string::npos) << e.what();
  }
}

TEST(DepthNoiseTest, IdealLeavesDepthBitIdenticalAndDrawsNothing) {
  cv::Mat depth, rgb;
  BusyScene(depth, rgb);
  depth.at<float>(5, 5) = -1.0f;
  const cv::Mat before = depth.clone();
  std::mt19937_64 rng(42), untouched(42);
  ApplyDepthNoise(DepthNoiseProfile::kIdeal, {}, kK, rgb, depth, rng);
  EXPECT_TRUE(BitIdentical(depth, before));
  ApplyDepthNoise(DepthNoiseProfile::kIdeal, {}, kK, cv::Mat(), depth, rng);
  EXPECT_TRUE(BitIdentical(depth, before));
  EXPECT_EQ(rng, untouched);
}

TEST(DepthNoiseTest, SameSeedSameImageOtherSeedDiffers) {
  cv::Mat ideal, rgb;
  BusyScene(ideal, rgb);
  const cv::Mat a = Noisy(ideal, {}, 7, rgb);
  const cv::Mat b = Noisy(ideal, {}, 7, rgb);
  const cv::Mat c = Noisy(ideal, {}, 8, rgb);
  EXPECT_TRUE(BitIdentical(a, b));
  EXPECT_FALSE(BitIdentical(a, c));
  EXPECT_FALSE(BitIdentical(a, ideal));
  // The caller's generator advances by four draws, whatever the image.
  for (const cv::Mat& scene : {ideal, Constant(1.0)}) {
    cv::Mat depth = scene.clone();
    std::mt19937_64 rng(7), expected(7);
    ApplyDepthNoise(DepthNoiseProfile::kKinectV1, {}, kK, rgb, depth, rng);
    expected.discard(4);
    EXPECT_EQ(rng, expected);
  }
  // Seeds differ in values, not only in a few pixels.
  int differing = 0;
  for (int i = 0; i < static_cast<int>(a.total()); ++i) {
    const float x = a.at<float>(i), y = c.at<float>(i);
    differing += !(x == y || (std::isnan(x) && std::isnan(y)));
  }
  EXPECT_GT(differing, static_cast<int>(a.total() / 4));
}

// Correlation of the residual (noisy - ideal) between pixels (u, v) and (u + du, v + dv), over
// the pairs where both have readings.
double ResidualCorrelation(const cv::Mat& noisy, const cv::Mat& ideal, int du, int dv) {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  long n = 0;
  for (int v = 0; v + dv < noisy.rows; ++v) {
    for (int u = 0; u + du < noisy.cols; ++u) {
      const float a = noisy.at<float>(v, u), b = noisy.at<float>(v + dv, u + du);
      if (std::isnan(a) || std::isnan(b)) continue;
      const double ra = a - ideal.at<float>(v, u), rb = b - ideal.at<float>(v + dv, u + du);
      sa += ra, sb += rb, saa += ra * ra, sbb += rb * rb, sab += ra * rb;
      ++n;
    }
  }
  const double ma = sa / n, mb = sb / n;
  return (sab / n - ma * mb) / std::sqrt((saa / n - ma * ma) * (sbb / n - mb * mb));
}

// Correlation of "no reading" between pixels (u, v) and (u + du, v + dv) inside roi.
double HoleCorrelation(const cv::Mat& depth, const cv::Rect& roi, int du, int dv) {
  double sa = 0, sb = 0, sab = 0;
  long n = 0;
  for (int v = roi.y; v + dv < roi.y + roi.height; ++v) {
    for (int u = roi.x; u + du < roi.x + roi.width; ++u) {
      const double a = std::isnan(depth.at<float>(v, u)), b = std::isnan(depth.at<float>(v + dv, u + du));
      sa += a, sb += b, sab += a * b;
      ++n;
    }
  }
  const double ma = sa / n, mb = sb / n;
  return (sab / n - ma * mb) / std::sqrt(ma * (1 - ma) * mb * (1 - mb));
}

// What the model says about a wall facing the camera at z: the reading is
// Q(b f_d / z + sigma_d n) with n ~ N(0, 1) and Q the disparity quantiser; two pixels whose
// noise has correlation rho. Integrated numerically over the bivariate normal (x1, and
// x2 = rho x1 + sqrt(1 - rho^2) y), as a cross-check of the simulation: the standard deviation
// of the depth residual and its correlation between the two pixels.
struct WallExpectation {
  double std = 0, correlation = 0;
};
WallExpectation ExpectedWall(const KinectV1NoiseConfig& c, double z, double rho) {
  const double bf = c.baseline * c.disparity_focal;
  const double sigma_d = KinectV1NoiseSigma(c, z) * bf / (z * z);
  auto residual = [&](double x) {
    const double d = bf / z + sigma_d * x;
    const double dq = c.subpixel > 0 ? std::round(d / c.subpixel) * c.subpixel : d;
    return bf / dq - z;
  };
  constexpr int kN = 801;
  constexpr double kSpan = 7.0;
  const double h = 2 * kSpan / (kN - 1);
  std::vector<double> x(kN), wgt(kN), r(kN);
  for (int i = 0; i < kN; ++i) {
    x[i] = -kSpan + i * h;
    wgt[i] = std::exp(-0.5 * x[i] * x[i]) / std::sqrt(2 * std::numbers::pi) * h;
    r[i] = residual(x[i]);
  }
  double m1 = 0, m2 = 0, m12 = 0;
  for (int i = 0; i < kN; ++i) {
    m1 += wgt[i] * r[i];
    m2 += wgt[i] * r[i] * r[i];
    double inner = 0;
    for (int j = 0; j < kN; ++j) inner += wgt[j] * residual(rho * x[i] + std::sqrt(1 - rho * rho) * x[j]);
    m12 += wgt[i] * r[i] * inner;
  }
  const double var = m2 - m1 * m1;
  return {std::sqrt(var), (m12 - m1 * m1) / var};
}

// Flat wall facing the camera: no shadows, edges or grazing angles (and the grid shift has no
// effect on it), only the axial noise. Its pixels are correlated over the 9 x 9 window, so a
// frame holds about 307200 / 81 = 3800 independent samples; the statistics below pool 8
// frames (30000), or, for the shape, one pixel per window from 16 frames (60000 independent).
TEST(DepthNoiseTest, FlatWallStdMatchesSigmaZ) {
  const KinectV1NoiseConfig defaults;
  KinectV1NoiseConfig unquantised;
  unquantised.subpixel = 0.0;
  for (double z : {1.0, 2.0}) {
    SCOPED_TRACE(z);
    const double sigma = KinectV1SigmaZ(defaults, z);
    EXPECT_NEAR(sigma, 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4), 1e-12);
    EXPECT_DOUBLE_EQ(KinectV1NoiseSigma(unquantised, z), sigma);

    // Unquantised: the Gaussian noise alone has sigma_z.
    double sum = 0, sum_sq = 0;
    long n = 0;
    int within[4] = {0, 0, 0, 0};
    int independent = 0;
    for (std::uint64_t seed = 1; seed <= 16; ++seed) {
      const cv::Mat raw = Noisy(Constant(z), unquantised, seed);
      for (int v = 0; v < raw.rows; ++v) {
        for (int u = 0; u < raw.cols; ++u) {
          const float x = raw.at<float>(v, u);
          ASSERT_FALSE(std::isnan(x));
          if (seed <= 8) sum += x, sum_sq += static_cast<double>(x) * x, ++n;
          if (u % defaults.window || v % defaults.window) continue;
          const double r = std::abs(x - z) / sigma;
          for (int k = 0; k < 4; ++k) within[k] += r < k + 1;
          ++independent;
        }
      }
    }
    const double mean = sum / n, std = std::sqrt(sum_sq / n - mean * mean);
    const double n_eff = n / 81.0;
    EXPECT_NEAR(std, sigma, 0.03 * sigma);
    EXPECT_NEAR(mean, z, 4 * sigma / std::sqrt(n_eff));
    // Gaussian shape, tails included: 68.3 / 95.4 / 99.73 % within 1 / 2 / 3 sigma (binomial
    // sd over 60000 samples: 0.19, 0.085, 0.021 %) and about 4 samples beyond 4 sigma.
    ASSERT_EQ(independent, 16 * 72 * 54);
    EXPECT_NEAR(within[0] / static_cast<double>(independent), 0.6827, 0.006);
    EXPECT_NEAR(within[1] / static_cast<double>(independent), 0.9545, 0.003);
    EXPECT_NEAR(within[2] / static_cast<double>(independent), 0.9973, 0.0008);
    EXPECT_LE(independent - within[3], 15);

    // Quantised (the default): noise and quantisation together keep sigma_z. The exact figure
    // depends on where the wall sits on the disparity lattice (1 and 2 m sit on lattice points,
    // the worst case), within +-3.6 % of sigma_z; the measurement is checked against the
    // model's own integral to 3 % and against sigma_z to 5 %.
    const double bf = defaults.baseline * defaults.disparity_focal;
    const WallExpectation expected = ExpectedWall(defaults, z, 0.0);
    sum = sum_sq = 0;
    n = 0;
    for (std::uint64_t seed = 1; seed <= 8; ++seed) {
      const cv::Mat quantised = Noisy(Constant(z), defaults, seed);
      for (auto it = quantised.begin<float>(); it != quantised.end<float>(); ++it) {
        // Every value sits on the disparity lattice b f_d / (k s).
        const double k = bf / *it / defaults.subpixel;
        ASSERT_NEAR(k, std::round(k), 1e-3) << *it;
        sum += *it, sum_sq += static_cast<double>(*it) * *it, ++n;
      }
    }
    const double q_mean = sum / n, q_std = std::sqrt(sum_sq / n - q_mean * q_mean);
    std::printf("[depth noise] wall at %.1f m: std %.3f mm unquantised, %.3f mm quantised (model "
                "%.3f mm, sigma_z %.3f mm)\n",
                z, std * 1e3, q_std * 1e3, expected.std * 1e3, sigma * 1e3);
    EXPECT_NEAR(q_std, expected.std, 0.03 * expected.std);
    EXPECT_NEAR(q_std, sigma, 0.05 * sigma);
    EXPECT_NEAR(q_mean, z, 4 * sigma / std::sqrt(n / 81.0) + 2e-4);
  }
}

// The noise is correlated over the matching window as the model says: unquantised, pixels du,
// dv apart share (9 - |du|)(9 - |dv|) / 81 of it; quantised (the default), the correlation
// of the residual is what the numerical integral of the quantiser over the bivariate normal
// gives. (Before this model the lag-1 correlation was 0.00.) The standard deviation at each
// distance matches sigma_z as in FlatWallStdMatchesSigmaZ.
TEST(DepthNoiseTest, NoiseIsCorrelatedOverTheMatchingWindow) {
  KinectV1NoiseConfig unquantised;
  unquantised.subpixel = 0.0;
  const double w = unquantised.window;
  for (double z : {1.0, 2.5}) {
    SCOPED_TRACE(z);
    const cv::Mat ideal = Constant(z);
    const cv::Mat noisy = Noisy(ideal, unquantised, 31);
    for (auto [du, dv] : {std::pair{1, 0}, std::pair{0, 1}, std::pair{1, 1}, std::pair{4, 0},
                          std::pair{0, 9}}) {
      const double expected = std::max(0.0, (w - du) / w) * std::max(0.0, (w - dv) / w);
      const double measured = ResidualCorrelation(noisy, ideal, du, dv);
      EXPECT_NEAR(measured, expected, 0.03) << "lag " << du << ", " << dv;
    }
  }
  const KinectV1NoiseConfig defaults;
  for (double z : {0.7, 1.0, 1.5, 2.0, 3.0}) {
    SCOPED_TRACE(z);
    const cv::Mat ideal = Constant(z);
    const WallExpectation expected = ExpectedWall(defaults, z, (w - 1) / w);
    double lag_u = 0, lag_v = 0, std = 0;
    constexpr int kFrames = 4;
    for (std::uint64_t seed = 1; seed <= kFrames; ++seed) {
      const cv::Mat noisy = Noisy(ideal, defaults, 40 + seed);
      lag_u += ResidualCorrelation(noisy, ideal, 1, 0) / kFrames;
      lag_v += ResidualCorrelation(noisy, ideal, 0, 1) / kFrames;
      std += Measure(noisy).std / kFrames;
    }
    std::printf("[depth noise] wall at %.1f m: residual lag-1 correlation %.3f (u), %.3f (v), "
                "model %.3f; std %.2f mm, model %.2f mm, sigma_z %.2f mm\n",
                z, lag_u, lag_v, expected.correlation, std * 1e3, expected.std * 1e3,
                KinectV1SigmaZ(defaults, z) * 1e3);
    EXPECT_NEAR(lag_u, expected.correlation, 0.03);
    EXPECT_NEAR(lag_v, expected.correlation, 0.03);
    EXPECT_GT(lag_u, 0.6);
    EXPECT_NEAR(std, expected.std, 0.03 * expected.std);
    EXPECT_NEAR(std, KinectV1SigmaZ(defaults, z), 0.05 * KinectV1SigmaZ(defaults, z));
  }
}

// Holes drawn with a probability come in window-sized blobs: a pixel is lost when the window
// field's Phi(h) < p, so at p = 0.5 two pixels whose fields have correlation rho are both lost
// with probability 1/4 + asin(rho) / (2 pi): the hole indicator's correlation is
// (2 / pi) asin(rho), 0.697 for neighbours (rho = 8/9), 0 a window apart. Each pixel is still
// lost with probability p (DarkMaterialsLoseReadingsWithTheConfiguredProbability).
TEST(DepthNoiseTest, HolesAreCorrelatedOverTheMatchingWindow) {
  cv::Mat rgb(kK.height, kK.width, CV_8UC3, cv::Scalar(10, 10, 10));  // dark: p = 0.5
  const KinectV1NoiseConfig config;
  const double w = config.window;
  const cv::Rect roi(0, 0, kK.width, kK.height);
  double lag1 = 0, lag1_v = 0, lag_w = 0;
  constexpr int kFrames = 4;
  for (std::uint64_t seed = 1; seed <= kFrames; ++seed) {
    const cv::Mat depth = Noisy(Constant(1.0), config, 60 + seed, rgb);
    lag1 += HoleCorrelation(depth, roi, 1, 0) / kFrames;
    lag1_v += HoleCorrelation(depth, roi, 0, 1) / kFrames;
    lag_w += HoleCorrelation(depth, roi, config.window, 0) / kFrames;
  }
  const double expected = 2 / std::numbers::pi * std::asin((w - 1) / w);
  std::printf("[depth noise] hole correlation at p = 0.5: lag 1 %.3f (u) %.3f (v), lag %d %.3f; "
              "model %.3f and 0\n",
              lag1, lag1_v, config.window, lag_w, expected);
  EXPECT_NEAR(lag1, expected, 0.03);
  EXPECT_NEAR(lag1_v, expected, 0.03);
  EXPECT_NEAR(lag_w, 0.0, 0.03);
}

// Window support: a strip of readings narrower than half the window between two holes
// vanishes; a wider one stays, and so do the pixels next to a single-pixel hole.
TEST(DepthNoiseTest, WindowMatchingNeedsHalfItsWindow) {
  KinectV1NoiseConfig clean;  // no random losses at the strips' edges
  clean.edge_dropout = 0.0;
  clean.lateral_px = 0.0;
  clean.projector_offset_sign = 0.0;
  cv::Mat ideal = Constant(kNaN);
  const cv::Rect narrow(100, 100, 4, 200), wide(300, 100, 5, 200);
  ideal(narrow).setTo(1.0);
  ideal(wide).setTo(1.0);
  ideal(cv::Rect(500, 100, 100, 200)).setTo(1.0);
  ideal.at<float>(200, 550) = kNaN;
  const cv::Mat depth = Noisy(ideal, clean, 3);
  // Away from the strips' ends, where the window also reaches past them along v.
  const cv::Rect wide_inside(wide.x, wide.y + 5, wide.width, wide.height - 10);
  EXPECT_EQ(NaNFraction(depth, narrow), 1.0);
  EXPECT_EQ(NaNFraction(depth, wide_inside), 0.0);
  EXPECT_EQ(NaNFraction(depth, cv::Rect(549, 199, 3, 3)), 1.0 / 9.0);
  KinectV1NoiseConfig no_support = clean;
  no_support.window_support = 0.0;
  EXPECT_EQ(NaNFraction(Noisy(ideal, no_support, 3), narrow), 0.0);
}

TEST(DepthNoiseTest, ReadingsOutsideTheWorkingRangeAreLost) {
  // 0.495 and 4.02 m: the true depth is outside, though noise would often bring the
  // reading inside; the sensor still reports nothing.
  const std::vector<double> bands = {0.3, 0.495, 0.6, 2.0, 3.5, 4.02, 6.0};
  const int rows = kK.height / static_cast<int>(bands.size());
  cv::Mat ideal = Constant(1.0);
  for (std::size_t i = 0; i < bands.size(); ++i) {
    ideal(cv::Rect(0, static_cast<int>(i) * rows, kK.width, rows)).setTo(bands[i]);
  }
  auto check = [&](const KinectV1NoiseConfig& config) {
    const cv::Mat depth = Noisy(ideal, config, 3);
    for (std::size_t i = 0; i < bands.size(); ++i) {
      SCOPED_TRACE(bands[i]);
      // Away from the band edges, where edge dropout and jitter act.
      const cv::Rect interior(0, static_cast<int>(i) * rows + 4, kK.width, rows - 8);
      const bool in_range = bands[i] >= config.min_range && bands[i] <= config.max_range;
      if (in_range) {
        EXPECT_LT(NaNFraction(depth, interior), 1e-3);
      } else {
        EXPECT_EQ(NaNFraction(depth, interior), 1.0);
      }
    }
    for (auto it = depth.begin<float>(); it != depth.end<float>(); ++it) {
      if (!std::isnan(*it)) {
        ASSERT_GE(*it, config.min_range);
        ASSERT_LE(*it, config.max_range);
      }
    }
  };
  check({});
  KinectV1NoiseConfig narrow;
  narrow.min_range = 1.0;
  narrow.max_range = 2.5;
  check(narrow);
}

// NaN count per row in columns [u0, u1), over the box's interior rows.
std::vector<int> NaNPerRow(const cv::Mat& depth, int u0, int u1) {
  std::vector<int> counts;
  for (int v = kBoxV0 + 5; v < kBoxV1 - 5; ++v) {
    int n = 0;
    for (int u = u0; u < u1; ++u) n += std::isnan(depth.at<float>(v, u));
    counts.push_back(n);
  }
  return counts;
}

double Median(std::vector<int> x) {
  std::sort(x.begin(), x.end());
  return x[x.size() / 2];
}

TEST(DepthNoiseTest, BoxCastsProjectorShadowOnOneSide) {
  const double z_near = 0.8, z_far = 1.5;
  const cv::Mat ideal = BoxOnWall(z_near, z_far);
  const KinectV1NoiseConfig config;
  const double expected_px = kK.fx * config.baseline * (1.0 / z_near - 1.0 / z_far);  // 23 px
  ASSERT_NEAR(expected_px, 22.97, 0.01);
  const int band = 40;

  // Projector on +x: the shadow is on the wall left of the box.
  const cv::Mat depth = Noisy(ideal, config, 5);
  const auto left = NaNPerRow(depth, kBoxU0 - band, kBoxU0);
  const auto right = NaNPerRow(depth, kBoxU1, kBoxU1 + band);
  EXPECT_NEAR(Median(left), expected_px, 2.0);
  EXPECT_GE(*std::min_element(left.begin(), left.end()), 20);
  EXPECT_LE(*std::max_element(left.begin(), left.end()), 26);
  // The shadow band touches the box: the wall just left of it is dark, further left is lit.
  EXPECT_EQ(NaNFraction(depth, cv::Rect(kBoxU0 - 20, kBoxV0 + 5, 19, kBoxV1 - kBoxV0 - 10)), 1.0);
  EXPECT_LT(NaNFraction(depth, cv::Rect(kBoxU0 - 60, kBoxV0 + 5, 30, kBoxV1 - kBoxV0 - 10)), 1e-3);
  // Right of the box only edge dropout (a pixel or two).
  EXPECT_LE(*std::max_element(right.begin(), right.end()), 3);
  EXPECT_LT(NaNFraction(depth, cv::Rect(kBoxU1 + 3, kBoxV0 + 5, band, kBoxV1 - kBoxV0 - 10)),
            1e-3);
  // No shadow above or below the box: the projector is offset along x only.
  EXPECT_LT(NaNFraction(depth, cv::Rect(kBoxU0 - band, kBoxV0 - 60, 160, 55)), 1e-3);
  EXPECT_LT(NaNFraction(depth, cv::Rect(kBoxU0 - band, kBoxV1 + 5, 160, 55)), 1e-3);

  // Projector on -x: the same shadow on the right; no projector: none.
  KinectV1NoiseConfig mirrored = config;
  mirrored.projector_offset_sign = -1.0;
  const cv::Mat depth_m = Noisy(ideal, mirrored, 5);
  EXPECT_NEAR(Median(NaNPerRow(depth_m, kBoxU1, kBoxU1 + band)), expected_px, 2.0);
  EXPECT_LE(Median(NaNPerRow(depth_m, kBoxU0 - band, kBoxU0)), 2.0);
  KinectV1NoiseConfig none = config;
  none.projector_offset_sign = 0.0;
  const cv::Mat depth_n = Noisy(ideal, none, 5);
  EXPECT_LE(Median(NaNPerRow(depth_n, kBoxU0 - band, kBoxU0)), 2.0);
  EXPECT_LE(Median(NaNPerRow(depth_n, kBoxU1, kBoxU1 + band)), 2.0);
}

TEST(DepthNoiseTest, DepthEdgesDropOutAndJitterLaterally) {
  KinectV1NoiseConfig config;
  config.projector_offset_sign = 0.0;  // no shadow, so both sides of the box edge are seen
  // Column 379 is the box's last, 380 the wall's first: both are edge pixels. Their losses
  // are correlated along the edge over the matching window (about 20 independent draws per
  // frame), so the fractions pool 16 frames.
  int kept = 0, dropped = 0, swapped = 0, far_untouched = 0, rows = 0;
  for (std::uint64_t seed = 13; seed < 13 + 16; ++seed) {
  const cv::Mat depth = Noisy(BoxOnWall(0.8, 1.5), config, seed);
  for (int v = kBoxV0 + 5; v < kBoxV1 - 5; ++v, ++rows) {
    for (int u : {kBoxU1 - 1, kBoxU1}) {
      const float z = depth.at<float>(v, u);
      if (std::isnan(z)) {
        ++dropped;
        continue;
      }
      ++kept;
      const bool on_box = u < kBoxU1;
      swapped += on_box ? z > 1.2f : z < 1.2f;  // took the depth from across the edge
    }
    // Three pixels away there is no edge: always read, always the wall.
    const float z3 = depth.at<float>(v, kBoxU1 + 3);
    far_untouched += !std::isnan(z3) && std::abs(z3 - 1.5f) < 0.05f;
  }
  }
  EXPECT_NEAR(static_cast<double>(dropped) / (2 * rows), config.edge_dropout, 0.1);
  // A jitter of round(1.5 N(0, 1)) px crosses the edge with probability ~0.37.
  EXPECT_GT(static_cast<double>(swapped) / kept, 0.2);
  EXPECT_LT(static_cast<double>(swapped) / kept, 0.55);
  EXPECT_EQ(far_untouched, rows);

  // edge_jump is relative: a 4 cm step at 3 m (1.3 %) is no edge, a 1.5 cm step at 0.6 m
  // (2.5 %) is one. The boundary between the two halves lies between rows 239 and 240.
  auto boundary_nan = [&](double z_top, double z_bottom) {
    cv::Mat ideal = Constant(z_top);
    ideal(cv::Rect(0, kK.height / 2, kK.width, kK.height / 2)).setTo(z_bottom);
    double fraction = 0;
    for (std::uint64_t seed = 17; seed < 17 + 16; ++seed)
      fraction += NaNFraction(Noisy(ideal, {}, seed), cv::Rect(0, kK.height / 2 - 1, kK.width, 2)) / 16;
    return fraction;
  };
  EXPECT_EQ(boundary_nan(3.0, 3.04), 0.0);
  EXPECT_NEAR(boundary_nan(0.6, 0.615), config.edge_dropout, 0.05);

  KinectV1NoiseConfig sharp = config;
  sharp.edge_dropout = 0.0;
  sharp.lateral_px = 0.0;
  const cv::Mat crisp = Noisy(BoxOnWall(0.8, 1.5), sharp, 13);
  EXPECT_EQ(NaNFraction(crisp, cv::Rect(0, 0, kK.width, kK.height)), 0.0);
}

TEST(DepthNoiseTest, GrazingSurfacesLoseTheirReadings) {
  // The window where the 85 deg plane is in range (1.05 - 2.7 m) and every ray meets it at
  // 80 - 90 deg.
  const cv::Rect window(static_cast<int>(kK.cx) - 20, 200, 40, 80);
  KinectV1NoiseConfig grazing_only;  // edges off, so that only the grazing test can act
  grazing_only.edge_dropout = 0.0;
  grazing_only.lateral_px = 0.0;
  const cv::Mat at85 = TiltedPlane(85.0, 1.5);
  EXPECT_GT(NaNFraction(Noisy(at85, grazing_only, 9), window), 0.95);
  EXPECT_GT(NaNFraction(Noisy(at85, {}, 9), window), 0.95);
  KinectV1NoiseConfig no_grazing = grazing_only;
  no_grazing.grazing_deg = 90.0;
  no_grazing.grazing_ramp_deg = 0.0;
  EXPECT_LT(NaNFraction(Noisy(at85, no_grazing, 9), window), 0.05);

  // Steep but not grazing, far away: large absolute depth steps between pixels (4 cm) but
  // small relative ones, so neither grazing nor edge loss.
  EXPECT_LT(NaNFraction(Noisy(TiltedPlane(60.0, 3.5), {}, 9), window), 0.01);

  // Facing the camera at 30 deg: kept. At 70 deg, inside the 65 - 75 deg ramp: about half.
  EXPECT_LT(NaNFraction(Noisy(TiltedPlane(30.0, 1.5), {}, 9), window), 1e-3);
  const double at70 = NaNFraction(Noisy(TiltedPlane(70.0, 1.5), {}, 9), window);
  EXPECT_GT(at70, 0.3);
  EXPECT_LT(at70, 0.7);
}

TEST(DepthNoiseTest, DarkMaterialsLoseReadingsWithTheConfiguredProbability) {
  cv::Mat rgb(kK.height, kK.width, CV_8UC3, cv::Scalar(230, 230, 230));
  rgb(cv::Rect(0, 0, kK.width / 2, kK.height)).setTo(cv::Scalar(10, 10, 10));  // luma 0.04
  const cv::Rect dark(0, 0, kK.width / 2, kK.height), bright(kK.width / 2, 0, kK.width / 2,
                                                             kK.height);
  const cv::Mat depth = Noisy(Constant(1.0), {}, 11, rgb);
  EXPECT_NEAR(NaNFraction(depth, dark), 0.5, 0.02);
  EXPECT_EQ(NaNFraction(depth, bright), 0.0);
  KinectV1NoiseConfig always;
  always.dark_dropout = 1.0;
  EXPECT_EQ(NaNFraction(Noisy(Constant(1.0), always, 11, rgb), dark), 1.0);
  // Without rgb there is nothing to call dark.
  EXPECT_EQ(NaNFraction(Noisy(Constant(1.0), always, 11), dark), 0.0);
}

TEST(DepthNoiseTest, BadInputsThrow) {
  std::mt19937_64 rng(1);
  cv::Mat wrong_type(kK.height, kK.width, CV_64FC1, cv::Scalar(1.0));
  EXPECT_THROW(ApplyDepthNoise(DepthNoiseProfile::kIdeal, {}, kK, {}, wrong_type, rng),
               CheckError);
  cv::Mat small(10, 10, CV_32FC1, cv::Scalar(1.0));
  EXPECT_THROW(ApplyDepthNoise(DepthNoiseProfile::kKinectV1, {}, kK, {}, small, rng), CheckError);
  cv::Mat depth = Constant(1.0);
  const cv::Mat gray(kK.height, kK.width, CV_8UC1);
  EXPECT_THROW(ApplyDepthNoise(DepthNoiseProfile::kKinectV1, {}, kK, gray, depth, rng),
               CheckError);
  KinectV1NoiseConfig even_window;
  even_window.window = 8;
  try {
    ApplyDepthNoise(DepthNoiseProfile::kKinectV1, even_window, kK, {}, depth, rng);
    ADD_FAILURE() << "no exception";
  } catch (const CheckError& e) {
    EXPECT_NE(std::string(e.what()).find("window = 8"), std::string::npos) << e.what();
  }
  KinectV1NoiseConfig bad;
  bad.edge_dropout = 1.5;
  try {
    ApplyDepthNoise(DepthNoiseProfile::kKinectV1, bad, kK, {}, depth, rng);
    ADD_FAILURE() << "no exception";
  } catch (const CheckError& e) {
    EXPECT_NE(std::string(e.what()).find("edge_dropout = 1.5"), std::string::npos) << e.what();
  }
}

// Prints the cost of one 640x480 frame (no bound: CI machines and debug builds vary).
TEST(DepthNoiseTest, TimingOfOneFrame) {
  cv::Mat ideal, rgb;
  BusyScene(ideal, rgb);
  std::mt19937_64 rng(1);
  cv::Mat depth;
  double best_ms = 1e9, total_ms = 0.0;
  constexpr int kRuns = 20;
  for (int i = 0; i < kRuns; ++i) {
    ideal.copyTo(depth);
    const auto start = std::chrono::steady_clock::now();
    ApplyDepthNoise(DepthNoiseProfile::kKinectV1, {}, kK, rgb, depth, rng);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count();
    best_ms = std::min(best_ms, ms);
    total_ms += ms;
  }
  std::printf("kinect_v1 noise, 640x480: best %.2f ms, mean %.2f ms\n", best_ms,
              total_ms / kRuns);
  RecordProperty("best_ms", std::to_string(best_ms));
  EXPECT_GT(Measure(depth).valid, 0);
}

}  // namespace
}  // namespace pb

namespace pb {
namespace {

// The realsense_d435 profile: Intel's depth RMS error model sigma_z = z^2 0.08 / (f b) on a
// wall facing the camera (f = 433 px at 848 x 480, b = 50 mm: 3.7 mm at 1 m, 14.8 mm at 2 m),
// correlated over its 7 x 7 window, and its working range from the camera config.
TEST(DepthNoiseTest, RealSenseD435ProfileFollowsIntelsRmsModel) {
  CameraConfig camera;
  camera.model = "realsense_d435";
  camera.noise = "realsense_d435";
  camera.width = 848;
  camera.height = 480;
  camera.fy = 240.0 / std::tan(29.0 * M_PI / 180.0);
  camera.min_range = 0.2;
  camera.max_range = 10.0;
  const KinectV1NoiseConfig c = DepthNoiseConfigFor(camera);
  CameraIntrinsics k;
  k.width = 848, k.height = 480, k.fx = k.fy = camera.fy, k.cx = 423.5, k.cy = 239.5;
  for (double z : {1.0, 2.0}) {
    SCOPED_TRACE(z);
    const double model = z * z * 0.08 / (camera.fy * 0.05);
    EXPECT_NEAR(KinectV1SigmaZ(c, z), model, 1e-12);
    double sum = 0, sum_sq = 0;
    long n = 0;
    double corr = 0;
    for (std::uint64_t seed = 1; seed <= 6; ++seed) {
      cv::Mat ideal(k.height, k.width, CV_32FC1, cv::Scalar(z));
      cv::Mat depth = ideal.clone();
      std::mt19937_64 rng(seed);
      ApplyDepthNoise(DepthNoiseProfile::kRealSenseD435, c, k, cv::Mat(), depth, rng);
      for (auto it = depth.begin<float>(); it != depth.end<float>(); ++it)
        if (!std::isnan(*it)) sum += *it, sum_sq += static_cast<double>(*it) * *it, ++n;
      corr += ResidualCorrelation(depth, ideal, 1, 0) / 6;
    }
    const double mean = sum / n, std = std::sqrt(sum_sq / n - mean * mean);
    std::printf("[depth noise] d435 wall at %.1f m: std %.2f mm (Intel's model %.2f mm), lag-1 correlation %.2f\n",
                z, std * 1e3, model * 1e3, corr);
    EXPECT_NEAR(std, model, 0.06 * model);
    EXPECT_GT(corr, 0.6);  // the 7 x 7 window: 6/7 without quantisation
  }
  // Its range: a wall at 0.15 m gives no reading, one at 0.25 m does.
  camera.noise_scale = 2.0;
  EXPECT_NEAR(DepthNoiseConfigFor(camera).sigma_quad, 2 * c.sigma_quad, 1e-15);
  for (double z : {0.15, 0.25}) {
    cv::Mat depth(k.height, k.width, CV_32FC1, cv::Scalar(z));
    std::mt19937_64 rng(3);
    ApplyDepthNoise(DepthNoiseProfile::kRealSenseD435, c, k, cv::Mat(), depth, rng);
    EXPECT_EQ(cv::countNonZero(depth == depth) > 0, z > 0.2) << z;
  }
}

}  // namespace
}  // namespace pb
