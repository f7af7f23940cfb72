// The canonical 8-bit view that SIFT features are computed on, made the same way from a
// database model's rendered view and from a sensor's depth image, using only the image itself.
//
// Framing kSilhouette (reproducible from a scan): the object's silhouette (largest connected
// component of valid depth) is centred and scaled so that its radius (largest pixel distance
// from its centroid) is `fill * size` pixels; depth is mapped with a scale TIED TO THE IMAGE
// SCALE: one 8-bit level per `1 / depth_levels_per_pixel` canonical pixels of metric depth,
// starting at 255 for the nearest point (clamped at 1), background 0. Surface slopes therefore
// look the same whatever the object's size and distance. Weak perspective is assumed (the object
// is small against its distance), which holds for sensors at 0.5-1 m and database views at 3
// bounding radii to within a few percent.
//
// Framing kSphere (the seed paper's): the view of a known (or estimated) bounding sphere: its
// centre's projection at the image centre, its radius at `sphere_fill * size` pixels, depth
// [z_c - R, z_c + R] mapped to 255 .. 1.
//
// Pure functions, thread-safe.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string_view>

#include "capgrasp/views/camera.h"
#include "capgrasp/views/depth_render.h"

namespace capgrasp {

enum class Framing { kSphere = 0, kSilhouette = 1 };  // stored values: never renumber
std::string_view FramingName(Framing framing);        // "sphere", "silhouette"
Framing ParseFraming(std::string_view text);          // throws for other names

struct CanonicalViewOptions {
  // Output width and height in pixels.
  int size = 256;
  // kSilhouette: silhouette radius as a fraction of the size (0.45: 115 px of 256).
  double fill = 0.45;
  // kSilhouette: 8-bit levels per canonical pixel of depth (1: a 45-degree slope changes by
  // one level per pixel).
  double depth_levels_per_pixel = 1.0;
  // Smallest silhouette (pixels of the source image) worth a view; smaller gives an empty view.
  int min_pixels = 30;
  // Throws Error(kInvalidInput) naming the bad field.
  void Validate() const;
  // Every field as a JSON object, in declaration order (the release records it).
  std::string ToJson() const;
  // The inverse of ToJson: a missing, unknown or mistyped key throws Error(kInvalidInput)
  // naming `where`.key; the result is validated.
  static CanonicalViewOptions FromJson(const std::string& json,
                                       const std::string& where = "canonical");
};

struct CanonicalView {
  cv::Mat image8;                   // CV_8UC1, size x size; background 0
  int pixels = 0;                   // object pixels in image8
  Eigen::Vector2d center_px{0, 0};  // silhouette centroid in the source image
  double scale = 0;                 // canonical pixels per source pixel
  double metres_per_pixel = 0;      // metric size of a canonical pixel at the object's depth
};

// The silhouette framing of a depth image (metres, linear; 0 = none) seen with `intrinsics`.
CanonicalView MakeSilhouetteView(const DepthImage& depth,
                                 const PinholeIntrinsics& intrinsics,
                                 const CanonicalViewOptions& options = {});

// The sphere framing: `center_camera` is the sphere centre in the camera frame (metres);
// `sphere_fill` is the sphere's radius at its centre's depth as a fraction of the size.
// The builder's views (model_views.h, distance factor k) have SphereFill(k).
CanonicalView MakeSphereView(const DepthImage& depth,
                             const PinholeIntrinsics& intrinsics,
                             const Eigen::Vector3d& center_camera,
                             double radius_m,
                             double sphere_fill,
                             int size = 256);

// Radius of the bounding sphere (at its centre's depth) over the image size in the builder's
// framing at distance factor k: 0.5 sqrt(k^2 - 1) / k (0.4714 for k = 3).
double SphereFill(double distance_factor);

}  // namespace capgrasp
