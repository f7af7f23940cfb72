// SIFT features of one 8-bit depth view (seed paper II-C: about 24 per 256 x 256 view).
//
// Input: the canonical 8-bit view (CV_8UC1, near bright, background 0), the same for database
// views and scans. Output: keypoints (x, y, size in px, angle in degrees) and 128-D
// descriptors as uint8 (OpenCV scales SIFT values by 512 and saturates them to [0, 255];
// they are checked, rounded and clamped here). Keypoints are sorted (y, x, size, angle) before
// description, so the result does not depend on OpenCV's internal threading.
// Sampling: the SIFT detector (default, the paper's), or an optional dense grid of upright
// keypoints on the silhouette (bag-of-features style; an improvement to measure, never the
// default).
// Thread-safe: each call creates its own cv::SIFT. Cost: O(pixels) per view (a few ms at 256^2).
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace capgrasp {

enum class SiftSampling { kDetector, kDense };
std::string_view SiftSamplingName(SiftSampling sampling);  // "detector", "dense"

struct SiftOptions {
  // Keypoints kept per view, strongest first; 0 keeps all (OpenCV nfeatures). >= 0.
  int max_features = 0;
  // Scale-space layers per octave (OpenCV nOctaveLayers), in [1, 10].
  int octave_layers = 3;
  // Contrast threshold on DoG extrema (OpenCV contrastThreshold), > 0. Measured on 4
  // psb-subset models x 60 views at 256 x 256: 0.04 gives 36.4 features per view, 0.01 gives
  // 40.1 (the paper reports about 24; max_features caps the count if wanted).
  double contrast_threshold = 0.04;
  // Edge-response threshold (OpenCV edgeThreshold, Lowe's r), > 0.
  double edge_threshold = 10.0;
  // Gaussian sigma of the first octave (OpenCV sigma), > 0.
  double sigma = 1.6;
  // Keypoint sampling; kDense ignores the four detector fields above.
  SiftSampling sampling = SiftSampling::kDetector;
  // Dense: grid step in pixels, >= 1.
  int dense_step_px = 8;
  // Dense: keypoint diameter in pixels (OpenCV KeyPoint::size), > 0.
  double dense_size_px = 16.0;

  // Throws Error(kInvalidInput) naming the bad field and value.
  void Validate() const;
  // Every field as a JSON object (the release records it with the features).
  std::string ToJson() const;
  // The inverse of ToJson (the fields of the recorded sampling; the others keep their
  // defaults). A missing, unknown or mistyped key throws Error(kInvalidInput) naming
  // `where`.key; the result is validated.
  static SiftOptions FromJson(const std::string& json, const std::string& where = "sift");
};

struct SiftKeypoint {
  float x = 0, y = 0;  // pixels, origin at the top-left pixel's centre
  float size = 0;      // diameter, pixels
  float angle = 0;     // degrees in [0, 360); 0 for dense keypoints
};

struct ViewFeatures {
  int view_index = -1;                    // 0..59 for database views; -1 for scans
  std::vector<SiftKeypoint> keypoints;    // count
  std::vector<std::uint8_t> descriptors;  // count x 128, row-major

  int count() const { return static_cast<int>(keypoints.size()); }
  std::span<const std::uint8_t> descriptor(int i) const {
    return {descriptors.data() + static_cast<std::size_t>(i) * 128, 128};
  }
};

// Throws Error(kInvalidInput) for an empty or non-CV_8UC1 image or bad options.
ViewFeatures ExtractSift(const cv::Mat& image8, const SiftOptions& options = {});

}  // namespace capgrasp
