// The shape of one canonical view (views/canonical.h) as a short vector that does not change
// when the view is turned in the image plane: the magnitudes of the 2D Zernike moments of its
// silhouette and of its depth relief, after the light field descriptor's view comparison (Chen
// et al., "On Visual Similarity Based 3D Model Retrieval", 2003). The canonical framing has
// already removed the view's position and size (silhouette centroid at the centre, largest
// radius a fixed share of the image), so two views of one shape from one direction give nearly
// the same vector at any distance, size and roll of the camera. A scan's frames and a model's
// stored views go through the same canonical function, so they compare directly: a model's
// view-shape distance to a scan is, over the scan's frames, the mean of each frame's smallest
// distance to the model's views. Bag words say which local features a view shows; this says
// what the view's outline and relief look like as a whole.
// Pure functions and an immutable basis; thread-safe.
#pragma once

#include <opencv2/core.hpp>
#include <span>
#include <vector>

namespace capgrasp {

struct ViewShapeOptions {
  int order = 10;            // largest Zernike order n (moments with n - |m| even, m >= 0)
  int grid = 64;             // the canonical view is reduced to grid x grid pixels first
  double relief_weight = 1;  // the relief moments' share of the distance (silhouette: 1)
  // Throws Error(kInvalidInput) naming the bad field.
  void Validate() const;
};

// Silhouette moments first, then the relief's; empty when the view showed nothing.
struct ViewShape {
  std::vector<float> values;
  bool Empty() const { return values.empty(); }
};

// The Zernike basis on the grid, built once and shared by every view (read-only after
// construction).
class ViewShaper {
 public:
  explicit ViewShaper(const ViewShapeOptions& options = {});
  // `image8`: a canonical view (CV_8UC1, square, background 0). Throws Error(kInvalidInput)
  // for another type or a non-square image.
  ViewShape Describe(const cv::Mat& image8) const;
  // L1 over the silhouette moments plus relief_weight times L1 over the relief's; +inf when
  // either is empty.
  double Distance(const ViewShape& a, const ViewShape& b) const;
  // Over the scan's non-empty frames, the mean of each one's smallest distance to the model's
  // views; +inf when no frame or no view has a shape.
  double ScanDistance(std::span<const ViewShape> frames, std::span<const ViewShape> views) const;
  const ViewShapeOptions& options() const { return options_; }
  int moments() const { return static_cast<int>(orders_.size()); }

 private:
  ViewShapeOptions options_;
  std::vector<int> orders_;       // n of each moment
  std::vector<int> repetitions_;  // m of each moment
  // Per moment, per grid pixel (row-major): the real and imaginary parts of the conjugate basis
  // times the normalisation (n + 1) / pi times the pixel's area; 0 outside the unit disk.
  std::vector<std::vector<float>> basis_re_, basis_im_;
};

}  // namespace capgrasp
