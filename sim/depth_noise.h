// Depth sensor noise for the simulated wrist camera: turns the renderer's ideal metric depth
// into what a Kinect v1 class structured-light sensor would report, so that perception is
// tested against realistic holes and noise rather than perfect depth.
//
// kinect_v1 follows the structured-light model of Handa, Whelan, McDonald and Davison 2014
// (ICL-NUIM, "A benchmark for RGB-D visual odometry, 3D reconstruction and SLAM"): the depth
// is sampled on a randomly shifted grid, turned into disparity, perturbed there and quantised
// to the sensor's 1/8 px disparity steps; and, as the Kinect's window matching does it, the
// noise and the holes are correlated over the matching window. In this order, on the ideal
// depth z of each pixel (FACTS.md, "Wrist camera"):
//  1. Working range: a true depth outside [min_range, max_range] gives no reading (NaN).
//     The final measured value is checked again, so no reading ever lies outside.
//  2. Projector shadows: the projector sits at projector_offset_sign * baseline along the
//     camera x axis. A point seen at column u with depth z lies on projector column
//     u_p = u - s f b / z (s = projector_offset_sign, f = intrinsics.fx, b = baseline, both
//     views rectified onto the same rows). Two surface points on one projector ray have
//     the same u_p, and the nearer one (smaller z) is seen further towards +s in the
//     image; so with s = +1 a pixel is shadowed when some pixel to its right has
//     u_p <= its own u_p. Each row is scanned right to left keeping the running minimum of
//     u_p (mirrored for s = -1, and s = 0 disables shadows). With the projector on the +x
//     side, the shadow falls on the -x side (left in the image) of a near object, on the
//     far surface, in a band about f b (1 / z_near - 1 / z_far) px wide.
//  3. Window support: the sensor matches a window x window patch of the speckle pattern, so
//     a pixel whose window holds fewer than window_support of pixels with a reading after
//     (1-2) gets none either: slivers and specks between holes vanish, holes keep their
//     outline (a majority of the window decides).
//  4. Losses with a probability p per pixel: grazing angles (the surface normal, estimated
//     from the ideal depth image, more than grazing_deg from the viewing ray: always; from
//     grazing_deg - grazing_ramp_deg the probability ramps up linearly), depth edges (a
//     4-neighbour's true depth differs by more than edge_jump relative to the nearer one, or
//     has no surface: edge_dropout), dark materials (rgb luma, Rec. 601 gamma-encoded 0..1,
//     below dark_luminance: dark_dropout). The causes combine as independent ones,
//     p = 1 - prod(1 - p_i), but the draw is correlated: the pixel is lost when
//     Phi(h) < p, with h a standard normal field averaged over the matching window (below),
//     so holes come in window-sized blobs, as window matching makes them, and each pixel
//     is still lost with probability p.
//  5. Lateral: the sampling grid is shifted per pixel by Gaussian noise (Handa et al.):
//     off edges the depth is interpolated bilinearly at (u, v) + shift_px N(0, 1)^2 (a
//     tilted surface gets depth noise of its slope times the shift; a wall facing the
//     camera none); an edge pixel takes the true depth of the pixel at the rounded offset
//     lateral_px N(0, 1)^2 (clamped to 2 lateral_px), which moves edges by 1-2 px; if that
//     pixel has no reading, neither does this one.
//  6. Axial noise, in disparity: d = b f_d / z + sigma_d(z) n, where n is a standard normal
//     field averaged over the window x window matching window, so two pixels du, dv apart
//     share (window - |du|)(window - |dv|) / window^2 of their noise (lag-1 correlation 8/9
//     for window 9). sigma_d(z) = sigma_n(z) b f_d / z^2 with
//     sigma_n(z)^2 = sigma_z(z)^2 - q(z)^2 / 12, sigma_z(z) = sigma0 + sigma_quad (z -
//     sigma_z0)^2 (Nguyen, Izadi, Lovell 2012, measured on a real sensor's output) and
//     q(z) = z^2 s / (b f_d) the quantisation step of (7): the noise and the quantisation
//     together keep the standard deviation sigma_z(z).
//  7. Disparity quantisation, last: z_q = b f_d / (round(d / s) s) with f_d =
//     disparity_focal, s = subpixel (Handa et al.'s 35130 / z[cm] is b f_d / s in cm with
//     f_d = 585.6 px); subpixel = 0 disables it (then sigma_n = sigma_z).
// Randomness: kinect_v1 takes exactly four draws from the caller's generator, whatever the
// image, to seed its own xoshiro256** stream (kIdeal takes none); that stream fills, in raster
// order, the per-pixel shifts and the two window fields, a fixed number of draws for the image
// size, with our own uniform and ziggurat normal formulas. So a seed and an input always give
// the same image, on any standard library. Cost: single-threaded, about 1.5 times the
// uncorrelated model's (13.6 against 9.0 ms of CPU per 640x480 frame, both measured on one
// busy 2-core machine); the buffers (the ideal depth, flags, the fields) are kept per thread
// between frames, nothing is allocated per pixel.
#pragma once

#include <opencv2/core.hpp>
#include <random>
#include <string>

#include "pipeline/core/rgbd_frame.h"
#include "pipeline/robot/cell.h"

namespace pb {

enum class DepthNoiseProfile {
  kIdeal,          // the rendered depth as it is
  kKinectV1,       // structured light, Kinect v1 class (see above)
  kRealSenseD435,  // active stereo, RealSense D435: the same model with its figures (below)
};

// "ideal" | "kinect_v1" | "realsense_d435"; anything else throws pb::InputError listing the
// valid names.
DepthNoiseProfile ParseDepthNoiseProfile(const std::string& name);
std::string ToString(DepthNoiseProfile profile);

// Parameters of the kinect_v1 profile; the defaults describe a Kinect v1 (FACTS.md).
struct KinectV1NoiseConfig {
  // Working range; a true depth outside gives no reading.
  double min_range = 0.5;  // m
  double max_range = 4.0;  // m

  // Axial noise sigma_z(z) = sigma0 + sigma_quad (z - sigma_z0)^2.
  double sigma0 = 0.0012;      // m
  double sigma_quad = 0.0019;  // 1/m
  double sigma_z0 = 0.4;       // m

  // Structured light geometry and disparity quantisation.
  double baseline = 0.075;             // m, projector to IR camera
  double disparity_focal = 580.0;      // px, IR camera focal length the disparity is counted in
  double subpixel = 1.0 / 8.0;         // px, disparity step; 0 disables quantisation
  double projector_offset_sign = 1.0;  // +1: projector on the +x side of the camera, -1: -x,
                                       // 0: no projector shadows

  // Window matching: the correlation window and the share of it that must have a reading.
  int window = 9;               // px, odd (Handa et al.'s window matching uses 9 x 9)
  double window_support = 0.5;  // 0-1

  // Lateral: the sampling-grid shift (Handa et al.: 0.5 px) and the edge jitter.
  double shift_px = 0.5;      // px, standard deviation of the bilinear grid shift off edges

  // Depth edges.
  double edge_jump = 0.02;    // 1, relative depth jump between 4-neighbours (0.02 = 2 cm at 1 m)
  double edge_dropout = 0.5;  // probability that an edge pixel loses its reading
  double lateral_px = 1.5;    // px, standard deviation of the lateral jitter at edges

  // Grazing angles between surface normal and viewing ray.
  double grazing_deg = 75.0;       // deg, no reading above
  double grazing_ramp_deg = 10.0;  // deg, loss probability ramps up over this below grazing_deg

  // Dark (IR-absorbing) materials.
  double dark_luminance = 0.06;  // 1, rgb luma below which a pixel counts as dark
  double dark_dropout = 0.5;     // probability that a dark pixel loses its reading
};

// realsense_d435: active stereo (an IR projector textures the scene, two imagers 50 mm apart
// match windows, the depth is the left imager's). The same steps as kinect_v1 with the D435's
// figures: the right imager (not a projector) on the +x side makes the occlusion band on the
// left of near objects; Intel's depth RMS error model sigma_z = z^2 * subpixel_rms / (f b)
// with subpixel_rms = 0.08 px (Grunnet-Jepsen et al., Intel's D400 tuning guide), i.e.
// sigma0 = 0, sigma_quad = 0.08 / (f b), sigma_z0 = 0; f is the depth image's focal length, set
// from the camera's fy by DepthNoiseConfigFor. Window size, subpixel step and dropout figures
// are *unverified* choices (Intel does not publish them).
KinectV1NoiseConfig RealSenseD435NoiseConfig(double focal_px);

// The noise config of a cell's camera: its profile's figures, its working range, and its
// noise_scale applied to the axial noise (sigma0, sigma_quad).
KinectV1NoiseConfig DepthNoiseConfigFor(const CameraConfig& camera);

// Axial standard deviation sigma_z(z) of the config, m (z in m): of the final reading, noise
// and quantisation together.
double KinectV1SigmaZ(const KinectV1NoiseConfig& config, double z);
// Depth step of the disparity quantisation at z, m (0 when subpixel = 0).
double KinectV1QuantisationStep(const KinectV1NoiseConfig& config, double z);
// Standard deviation of the Gaussian part (6) at z, m: sqrt(sigma_z^2 - step^2 / 12), 0 if the
// quantisation alone exceeds sigma_z.
double KinectV1NoiseSigma(const KinectV1NoiseConfig& config, double z);

// depth: CV_32FC1 metres (NaN = no reading) of the size in intrinsics, modified in place;
// rgb: CV_8UC3 R, G, B of the same size, used for dark materials (may be empty); all
// randomness from rng (no global RNG). kIdeal leaves depth untouched. Throws pb::CheckError
// on a bad image type or size or a config value out of range (naming the field).
void ApplyDepthNoise(DepthNoiseProfile profile, const KinectV1NoiseConfig& config,
                     const CameraIntrinsics& intrinsics, const cv::Mat& rgb, cv::Mat& depth,
                     std::mt19937_64& rng);

}  // namespace pb
