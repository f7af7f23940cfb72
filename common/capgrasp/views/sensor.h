// Simulated range-sensor views and the 16-bit depth PNG format of RGB-D cameras.
//
// RenderSensorView uses the same renderer as the model views (RenderDepth: linear depth along
// the optical axis) and returns CV_16UC1 depth in millimetres, 0 = missing. With noise
// disabled the depth is only rounded to the millimetre. With noise enabled, per hit pixel and
// in this order: incidence angle > grazing_max_deg -> missing; missing with probability
// `dropout`; z += N(0, sigma), sigma = sigma_per_m * z (LINEAR in depth); z rounded to a
// multiple of quantisation_m; then to millimetres. Depths outside [1, 65535] mm are missing.
// The random numbers are a counter-based hash of (seed, pixel), so the image depends only on
// the seed, never on jobs or thread timing. All functions are thread-safe.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <span>
#include <string>

#include "capgrasp/views/camera.h"
#include "capgrasp/views/depth_render.h"
#include "capgrasp/views/embree_scene.h"

namespace capgrasp {

// Defaults resemble a Kinect-class structured-light sensor at grasping range (0.5-1.5 m).
struct SensorNoise {
  // Off: an ideal sensor (depth rounded to the millimetre, nothing missing but background).
  bool enabled = false;
  // Gaussian depth noise sigma per metre of depth: sigma = sigma_per_m * z (1.5 mm at 1 m).
  double sigma_per_m = 0.0015;
  // Depth step in metres after the noise (0 = none; output is whole millimetres anyway).
  double quantisation_m = 0.001;
  // Pixels seen at an incidence angle (ray vs surface normal) above this go missing, degrees.
  double grazing_max_deg = 78.0;
  // Share of the remaining hit pixels that go missing at random, in [0, 1].
  double dropout = 0.01;
  // Seed of the per-pixel random numbers.
  std::uint64_t seed = 1;

  // Throws Error(kInvalidInput) naming the bad field.
  void Validate() const;
};

// A sensor depth image: CV_16UC1 millimetres, 0 = missing. Throws as RenderDepth does.
cv::Mat RenderSensorView(const EmbreeScene& scene,
                         const PinholeIntrinsics& intrinsics,
                         const Eigen::Isometry3d& camera_to_world,
                         const SensorNoise& noise = {},
                         int jobs = 0);

// Converts a CV_16UC1 millimetre image to a DepthImage in metres (0 stays 0).
DepthImage DepthImageFromMillimetres(const cv::Mat& depth_mm);

// Writes a CV_16UC1 millimetre image as a 16-bit grayscale PNG (whatever the extension).
// Throws Error(kInvalidInput) for another image type, Error(kIo) naming the file otherwise.
void WriteDepthPng(const std::filesystem::path& path, const cv::Mat& depth_mm);

// Reads a 16-bit grayscale PNG of millimetres into CV_16UC1. The PNG chunk structure and CRCs
// are checked before decoding, so a truncated or corrupt file is rejected, not half-decoded.
// Throws Error(kIo) for a missing or unreadable file; Error(kInvalidInput) for a file that is
// not a PNG, truncated, corrupt, not 16-bit or not single-channel: both name the file.
cv::Mat ReadDepthPng(const std::filesystem::path& path);
// The same from bytes in memory (`name` names them in messages, e.g. a request's part). A
// caller that limits image sizes checks the IHDR's (PngSize) before decoding.
cv::Mat DecodeDepthPng(std::span<const unsigned char> bytes, const std::string& name);

}  // namespace capgrasp
