// Depth images rendered by ray casting an EmbreeScene through a pinhole camera.
//
// Depth is LINEAR depth in metres along the optical axis (camera z, a "w-buffer" as the seed
// paper uses), not the length of the ray; 0 means the ray hit nothing. Every pixel casts one
// ray through its centre. Rays are traced in Embree packets (the device's widest native
// packet: 16 = 4x4, 8 = 4x2 or 4 = 2x2 pixels) over 16x16-pixel tiles, the tiles spread over
// `jobs` threads; single rays (rtcIntersect1) are kept as a baseline. The result does not
// depend on jobs or packet width. RenderDepth is thread-safe (the scene is only read).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <vector>

#include "capgrasp/views/camera.h"
#include "capgrasp/views/embree_scene.h"

namespace capgrasp {

struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> depth;          // row-major (v * width + u), metres along camera z; 0 = none
  std::vector<float> cos_incidence;  // empty unless requested: |cos| of the angle between the
                                     // ray and the surface normal, in [0, 1]; 0 where no hit

  float at(int u, int v) const { return depth[static_cast<std::size_t>(v) * width + u]; }
  bool has_cos_incidence() const { return !cos_incidence.empty(); }
  // Number of pixels with a hit (depth > 0).
  int CountHits() const;
  // Copy as CV_32FC1 (metres).
  cv::Mat ToMat() const;
};

struct RenderOptions {
  // Threads to trace with; <= 0 uses every hardware thread.
  int jobs = 0;
  // Also fill DepthImage::cos_incidence (for sensor noise and grazing-angle dropout).
  bool cos_incidence = false;
  // Rays per Embree call: 0 = the device's widest native packet; 1 = single rays
  // (rtcIntersect1, the baseline); 4, 8 or 16 = packets of that size.
  int packet_width = 0;

  // Throws Error(kInvalidInput) naming the bad field.
  void Validate() const;
};

// Renders `scene` seen by a camera with `intrinsics` at `camera_to_world` (a rigid transform,
// OpenCV camera axes). Throws Error(kInvalidInput) for bad intrinsics, options or a non-rigid
// pose; Error(kDevice) when Embree reports an error.
DepthImage RenderDepth(const EmbreeScene& scene,
                       const PinholeIntrinsics& intrinsics,
                       const Eigen::Isometry3d& camera_to_world,
                       const RenderOptions& options = {});

inline DepthImage RenderDepth(const EmbreeScene& scene,
                              const PinholeIntrinsics& intrinsics,
                              const Eigen::Isometry3d& camera_to_world,
                              int jobs) {
  return RenderDepth(scene, intrinsics, camera_to_world, RenderOptions{.jobs = jobs});
}

// Throws Error(kInvalidInput) "<what>: ..." unless `pose` is finite with an orthonormal,
// right-handed rotation (tolerance 1e-6).
void ValidateRigidPose(const Eigen::Isometry3d& pose, const char* what);

}  // namespace capgrasp
