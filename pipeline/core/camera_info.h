// Camera intrinsics on disk in the ROS / OpenCV camera_info YAML format, the format users
// already have for their real cameras (camera_calibration, camera_info_manager).
//
// The pipeline models an ideal pinhole, so a file is accepted only if it describes one:
// all distortion coefficients zero (give rectified images), no skew, an identity
// rectification matrix and projection_matrix = [camera_matrix | 0].
#pragma once

#include <filesystem>
#include <string>

#include "pipeline/core/rgbd_frame.h"

namespace pb {

// Writes intrinsics as camera_info YAML (plumb_bob, zero distortion, identity rectification,
// projection_matrix = [K | 0]). Numbers are written so that they read back exactly.
// Throws pb::InputError naming the path if the file cannot be written.
void WriteCameraInfoYaml(const std::filesystem::path& path, const CameraIntrinsics& intrinsics,
                         const std::string& camera_name);

// Reads camera_info YAML; camera_name, if given, receives the camera_name key. Throws
// pb::InputError "file:line: key: problem" on a syntax error, a missing, unknown or
// ill-typed key, or a file that is not an undistorted pinhole (see above).
CameraIntrinsics ReadCameraInfoYaml(const std::filesystem::path& path,
                                    std::string* camera_name = nullptr);

}  // namespace pb
