// The "capgrasp-depth" sidecar JSON that capgrasp-render writes beside a depth PNG (intrinsics
// fx fy cx cy, the camera-to-world pose as 4 x 4 rows, metres) and its translation into one
// image entry of a grasp-plan request (camera_info with K, camera_to_world as a matrix).
// Pure functions: thread-safe.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "capgrasp/views/camera.h"

namespace capgrasp::serve {

struct DepthSidecar {
  std::filesystem::path depth_png;  // resolved against the sidecar's directory
  PinholeIntrinsics intrinsics;
  Eigen::Isometry3d camera_to_world = Eigen::Isometry3d::Identity();
};

// Throws Error(kIo) for an unreadable file, Error(kInvalidInput) naming the field otherwise.
DepthSidecar ReadDepthSidecar(const std::filesystem::path& path);

// {"camera_info": {width, height, K, distortion_model: "none"}, "camera_to_world": {"matrix"}}.
nlohmann::json RequestImageJson(const PinholeIntrinsics& intrinsics,
                                const Eigen::Isometry3d& camera_to_world);

}  // namespace capgrasp::serve
