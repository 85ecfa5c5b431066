// Images on disk in the usual RGB-D conventions: depth as 16-bit PNG in millimetres
// (0 = no reading), colour as 8-bit PNG. Used for golden files, trial artefacts and
// recorded frames from real cameras.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>

namespace pb {

// Writes CV_32FC1 depth in metres as a 16-bit PNG in millimetres: values rounded to the
// nearest mm, NaN / <= 0 -> 0 (no reading), clamped to 65535 (65.535 m). The file is PNG
// whatever the extension. Throws pb::CheckError (with the path) if depth is not CV_32FC1,
// pb::InputError (with the path) if the file cannot be written.
void WriteDepthPng16(const std::filesystem::path& path, const cv::Mat& depth_m);

// Reads a 16-bit single-channel PNG in millimetres into CV_32FC1 metres, 0 -> NaN.
// Throws pb::InputError with the path if the file is missing, unreadable or not 16-bit
// single channel.
cv::Mat ReadDepthPng16(const std::filesystem::path& path);

// Writes CV_8UC3 colour in R, G, B channel order (as in RgbdFrame) as an 8-bit PNG; the
// channels are swapped for OpenCV, which stores B, G, R. Throws like WriteDepthPng16.
void WriteRgbPng(const std::filesystem::path& path, const cv::Mat& rgb);

}  // namespace pb
