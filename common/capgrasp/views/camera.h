// Pinhole cameras in the OpenCV convention: camera frame x right, y down, z forward (the
// optical axis); pixel (u, v) has its centre at integer coordinates, so a W x H image centred
// on the axis has cx = (W-1)/2, cy = (H-1)/2. A pose is an Eigen::Isometry3d from camera to
// world coordinates (metres). Plain values and pure functions: thread-safe.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace capgrasp {

struct PinholeIntrinsics {
  int width = 640;    // pixels, in [1, 16384]
  int height = 480;   // pixels, in [1, 16384]
  double fx = 525.0;  // focal lengths in pixels, finite and > 0
  double fy = 525.0;
  double cx = 319.5;  // principal point in pixels, finite (may lie outside the image)
  double cy = 239.5;

  // Throws Error(kInvalidInput) naming the first bad field and its value.
  void Validate() const;
  // Camera-frame direction (x, y, 1) through the centre of pixel (u, v): its z is 1, so a ray
  // parameter t along it is the linear depth.
  Eigen::Vector3d PixelRay(double u, double v) const { return {(u - cx) / fx, (v - cy) / fy, 1.0}; }
  // Pixel coordinates of a camera-frame point with z > 0.
  Eigen::Vector2d Project(const Eigen::Vector3d& p_camera) const {
    return {fx * p_camera.x() / p_camera.z() + cx, fy * p_camera.y() / p_camera.z() + cy};
  }
  // The camera of the pixel window [u0, u1] x [v0, v1] sampled every `stride` (>= 1) pixels:
  // its pixel (i, j) sees what pixel (u0 + i stride, v0 + j stride) of this one sees.
  PinholeIntrinsics Crop(int u0, int v0, int u1, int v1, int stride) const {
    PinholeIntrinsics c = *this;
    c.width = (u1 - u0) / stride + 1;
    c.height = (v1 - v0) / stride + 1;
    c.fx = fx / stride;
    c.fy = fy / stride;
    c.cx = (cx - u0) / stride;
    c.cy = (cy - v0) / stride;
    return c;
  }
};

// A camera at `eye` looking at `target`, with image "up" (-y) as close to `up` as possible.
// When `up` is (nearly) parallel to the viewing direction (|sin| < 1e-6) or zero, the world axis
// least aligned with the viewing direction is used instead (ties: x, then y, then z), so the
// result is deterministic. Throws Error(kInvalidInput) when eye == target or inputs are not
// finite.
Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye,
                         const Eigen::Vector3d& target,
                         const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

}  // namespace capgrasp
