// Query caps from sensor data (seed paper, section III): one or more metric depth images of an
// unseen object, with pinhole intrinsics and camera poses in a common (world) frame, become one
// Cap descriptor: segment the object in each image, bring each image to the builder's canonical
// framing using only the scan itself (views/canonical.h), extract SIFT, quantise on the release's
// codebook, OR the views' bags. Also estimates what the database search and the alignment need:
// the object's centroid (biased toward the sensors: it is of the visible surface), the centre
// view direction v (object -> most central camera) and the solid angle Omega the cameras span.
// The builder's views and these scans go through the same canonical function.
// The scan's pixels go to SIFT as the sensor gave them: what was tried on them and lost (a
// Gaussian or a median over the depth, several codewords per feature, re-rendering the scan at
// the database cap's views, TSDF fusion) and a query of several caps (the words kept per frame
// direction, searched by eq. 2) are in docs/results.md, "What we tried".
// A scan's frames are prepared once (PrepareScanFrames: each frame's metric depth, object mask
// and points) and shared by the query cap, the alignment's scan source and the plan; the frames'
// canonical views and SIFT run on the caller's pool when given one (the same cap with any pool or
// none). The canonical views and points of the QueryCap (debugging, pictures) are kept only when
// QueryCapOptions::keep_debug asks.
// Thread-safe: everything is per call (the Quantiser and the ScanFrames are only read).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <span>
#include <vector>

#include "capgrasp/features/bag.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/features/sift.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/canonical.h"
#include "capgrasp/views/depth_render.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp {

class ThreadPool;

struct DepthFrame {
  cv::Mat depth_mm;  // CV_16UC1, linear depth along the optical axis in millimetres; 0 = missing
  PinholeIntrinsics intrinsics;
  Eigen::Isometry3d camera_to_world = Eigen::Isometry3d::Identity();  // OpenCV camera axes
};

struct QueryCapOptions {
  // Must equal the release's framing (its parameters record it).
  Framing framing = Framing::kSilhouette;
  CanonicalViewOptions canonical;
  // kSphere: the builder's distance factor (gives the sphere's fill of the image).
  double sphere_distance_factor = 3.0;
  // Must equal the release's SIFT options.
  SiftOptions sift;
  // Keep QueryCap::canonical_views and points (pictures, debugging); off, the
  // query carries only what the search and the alignment use.
  bool keep_debug = false;
  // Throws Error(kInvalidInput) naming the bad field.
  void Validate() const;
};

struct QueryCap {
  Bag cap;                                                      // OR of the frames' bags
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();           // of all object points, world
  Eigen::Vector3d center_direction = Eigen::Vector3d::UnitZ();  // unit, centroid -> central camera
  int central_frame = 0;              // frame whose direction is nearest the mean direction
  double half_angle_rad = 0;          // largest angle between a frame's direction and the centre's
  double omega_sr = 0;                // 2 pi (1 - cos half_angle)
  SolidAngle omega = SolidAngle::k0;  // the standard solid angle whose cap half-angle is nearest
  int features = 0;                   // SIFT features over all frames
  std::vector<Bag> frame_bags;        // per canonical view (empty bag for one without features)
  // Only with QueryCapOptions::keep_debug (empty otherwise):
  std::vector<cv::Mat> canonical_views;  // CV_8UC1 per frame (pictures and debugging)
  std::vector<Eigen::Vector3d> points;   // object points (world, metres), every 2nd pixel
};

// A scan's frames prepared once for every consumer: the query cap, the alignment's scan source
// (align::ScanSource) and the plan's scan points.
struct ScanFrames {
  std::vector<DepthFrame> frames;  // as given (cv::Mat shares the pixels)
  std::vector<DepthImage> depth;   // DepthImageFromMillimetres of each frame
  std::vector<cv::Mat> masks;      // ObjectMask of each depth
  // Each frame's object points (BackProject at stride 2: world, metres).
  std::vector<std::vector<Eigen::Vector3d>> points;
  std::size_t size() const { return frames.size(); }
  // Every frame's points, in frame order (QueryCap::points).
  std::vector<Eigen::Vector3d> AllPoints() const;
};

// Throws Error(kInvalidInput) as BuildQueryCap does for bad frames.
ScanFrames PrepareScanFrames(std::span<const DepthFrame> frames);

// The bag of one canonical 8-bit view: its SIFT features (`sift`), each to its nearest codeword
// on `quantiser` (as the builder's bags); adds the feature count to *features. An empty bag for
// a view without features.
Bag CanonicalViewBag(const cv::Mat& image8,
                     const Quantiser& quantiser,
                     const SiftOptions& sift,
                     int* features);

// The object's pixels: CV_8UC1, 255 on the valid depth of the largest 8-connected component of
// the valid pixels grown by 2 px (so bands of 1-2 px a sensor loses along depth jumps do not
// split the object), 0 elsewhere (all 0 when no pixel is valid).
cv::Mat ObjectMask(const DepthImage& depth);

// Back-projects the object pixels (largest connected component) of a frame to world points.
std::vector<Eigen::Vector3d> BackProject(const DepthFrame& frame, int stride = 1);

// Throws Error(kInvalidInput) for no frames, a frame that is not CV_16UC1 or does not match
// its intrinsics, a non-rigid pose, or frames without any object pixel.
QueryCap BuildQueryCap(std::span<const DepthFrame> frames,
                       const Quantiser& quantiser,
                       const QueryCapOptions& options = {});
// The same from prepared frames, the frames' views and SIFT on `pool` when given (null: this
// thread). Same result as the overload above, with any pool.
QueryCap BuildQueryCap(const ScanFrames& scan,
                       const Quantiser& quantiser,
                       const QueryCapOptions& options,
                       ThreadPool* pool = nullptr);

// The standard solid angle whose cap half-angle is nearest `half_angle_rad`.
SolidAngle NearestStandardSolidAngle(double half_angle_rad);

}  // namespace capgrasp
