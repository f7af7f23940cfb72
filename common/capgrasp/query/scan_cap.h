// Query caps from sensor data (seed paper, section III): one or more metric depth images of an
// unseen object, with pinhole intrinsics and camera poses in a common (world) frame, become one
// Cap descriptor: segment the object in each image, bring each image to the builder's canonical
// framing using only the scan itself (views/canonical.h), extract SIFT, quantise on the release's
// codebook, OR the views' bags. Also estimates what the database search and the alignment need:
// the object's centroid (biased toward the sensors: it is of the visible surface), the centre
// view direction v (object -> most central camera) and the solid angle Omega the cameras span.
// The builder's views and these scans go through the same canonical function.
// Options beyond the paper, measured against it and off by default: a median or a Gaussian over
// the sensor depth, and re-rendering the scan (range-image meshes) in the builder's own camera at
// the database cap's view layout (QueryViews::kRerendered), and fusing all frames in a TSDF
// first (QueryFusion::kTsdf, query/tsdf.h).
// A scan's frames are prepared once (PrepareScanFrames: each frame's metric depth, object mask
// and points) and shared by the query cap, the alignment's scan source and the plan; the Embree
// device the re-rendered views are traced on is the caller's. The canonical views and points of
// the QueryCap (debugging, pictures) are kept only when QueryCapOptions::keep_debug asks.
// Thread-safe: everything is per call (the Quantiser, the ScanFrames and the device are only
// read).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <span>
#include <vector>

#include "capgrasp/features/bag.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/features/sift.h"
#include "capgrasp/geometry/mesh.h"
#include "capgrasp/query/tsdf.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/canonical.h"
#include "capgrasp/views/depth_render.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp {

class EmbreeDevice;

struct DepthFrame {
  cv::Mat depth_mm;  // CV_16UC1, linear depth along the optical axis in millimetres; 0 = missing
  PinholeIntrinsics intrinsics;
  Eigen::Isometry3d camera_to_world = Eigen::Isometry3d::Identity();  // OpenCV camera axes
};

// How the scan's frames become the canonical views that SIFT runs on.
enum class QueryViews {
  // The paper's: each sensor frame is brought to the canonical framing on its own.
  kSensorFrames = 0,
  // Beyond the paper: each frame's object pixels become a range-image triangle mesh, the
  // frames' meshes are rendered by the builder's own camera and framing, their depths averaged
  // per pixel where several frames saw the same surface (within mesh_max_jump_px footprints of
  // the nearest; a plain z-buffer keeps the nearest noisy copy and speckles), the builder's
  // framing (model_views.h: canonical.size pixels, sphere_distance_factor radii, the scan's
  // estimated bounding sphere) from the database cap's layout of views around the scan's
  // centre direction, for the standard Omega nearest the scan's (scan_cameras.h,
  // CapLayoutDirections). The query then has the views a database cap has, seen as the
  // database saw them; surfaces no sensor saw are simply missing.
  kRerendered = 1,
};

// Whether the frames are fused before the canonical views are made.
enum class QueryFusion {
  kNone = 0,  // the paper's: each frame on its own
  // Beyond the paper: every frame (after the optional median and smoothing) is integrated into
  // one truncated signed distance volume over the scan's estimated bounding sphere (tsdf.h).
  // With kSensorFrames each frame's depth is replaced by the volume ray-cast from its own pose
  // (denoised, holes bridged by the other frames); with kRerendered the volume is ray-cast
  // directly in the builder's camera at the database cap's views (no range-image meshes).
  // Measured on psb-subset at pi (ring, 200 queries, one run): NN 0.340 / 0.210 with noise and
  // 0.395 / 0.230 without, against the paper's 0.545 / 0.555; the volume adds words of its own
  // (thin parts, ragged edges, holes), so it stays off.
  kTsdf = 1,
};

struct QueryCapOptions {
  // Must equal the release's framing (its parameters record it).
  Framing framing = Framing::kSilhouette;
  CanonicalViewOptions canonical;
  // kSphere: the builder's distance factor (gives the sphere's fill of the image).
  double sphere_distance_factor = 3.0;
  // Must equal the release's SIFT options.
  SiftOptions sift;
  // Beyond the paper (0 = off, the paper's): a masked median of the metric depth over a
  // window of this odd size before the canonical view, over valid pixels only; a missing pixel with
  // at least half of its window valid gets the median too, so dropout holes (which SIFT sees as
  // strong blobs) are filled without growing the silhouette.
  int depth_median_px = 0;
  // Beyond the paper (0 = off): a Gaussian of this sigma (pixels) over each frame's metric
  // depth (after the median), over valid pixels whose depth is within mesh_max_jump_px pixel
  // footprints of the centre pixel's (so edges and depth jumps are kept); in metres, so it also
  // removes the sensor's 1 mm steps, which a median keeps.
  double depth_smooth_px = 0;
  QueryViews views = QueryViews::kSensorFrames;
  QueryFusion fusion = QueryFusion::kNone;
  // Beyond the paper (1 = the paper's): each feature adds the words of its this many nearest
  // codewords (Quantiser::NearestWords); the database's view bags must be made alike.
  int words_per_feature = 1;
  TsdfOptions tsdf;  // kTsdf: the volume (its max_jump_px is taken from mesh_max_jump_px)
  // kRerendered (and the smoothing's gate): neighbouring pixels are joined into triangles when
  // their depths differ by less than this many pixel footprints (z / f): steeper than about 83
  // degrees is a jump.
  double mesh_max_jump_px = 8.0;
  // Keep QueryCap::canonical_views, view_directions and points (pictures, debugging); off, the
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
  // CV_8UC1 (for pictures and debugging): per frame, or per re-rendered view (kRerendered)
  std::vector<cv::Mat> canonical_views;
  std::vector<Eigen::Vector3d> view_directions;  // kRerendered: sphere centre -> camera, unit
  std::vector<Eigen::Vector3d> points;           // object points (world, metres), every 2nd pixel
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

// The bag of one canonical 8-bit view: its SIFT features (`sift`) quantised on `quantiser`
// (each to its words_per_feature nearest codewords);
// adds the feature count to *features. An empty bag for a view without features.
Bag CanonicalViewBag(const cv::Mat& image8,
                     const Quantiser& quantiser,
                     const SiftOptions& sift,
                     int* features,
                     int words_per_feature = 1);

// The masked median of QueryCapOptions::depth_median_px on a CV_16UC1 millimetre image
// (window: odd, >= 3; 0 and missing pixels never enter a median).
cv::Mat MedianFilterDepth(const cv::Mat& depth_mm, int window);

// The object's pixels: CV_8UC1, 255 on the largest 8-connected component of valid depth, 0
// elsewhere (all 0 when no pixel is valid).
cv::Mat ObjectMask(const DepthImage& depth);

// The smoothing of QueryCapOptions::depth_smooth_px on a metric depth image (0 = none stays 0).
DepthImage SmoothDepth(const DepthImage& depth,
                       double sigma_px,
                       double max_jump_px,
                       const PinholeIntrinsics& intrinsics);

// The object pixels of a frame (largest connected component, as BackProject) as a triangle
// mesh in the world frame: each 2 x 2 pixel block gives up to two triangles whose corner depths
// differ by at most max_jump_px pixel footprints, facing the camera.
Mesh RangeImageMesh(const DepthFrame& frame, double max_jump_px = 8.0);

// Back-projects the object pixels (largest connected component) of a frame to world points.
std::vector<Eigen::Vector3d> BackProject(const DepthFrame& frame, int stride = 1);

// Throws Error(kInvalidInput) for no frames, a frame that is not CV_16UC1 or does not match
// its intrinsics, a non-rigid pose, or frames without any object pixel.
QueryCap BuildQueryCap(std::span<const DepthFrame> frames,
                       const Quantiser& quantiser,
                       const QueryCapOptions& options = {});
// The same from prepared frames; `device` traces the re-rendered views (kRerendered; null: a
// device made for the call). Same result as the overload above.
QueryCap BuildQueryCap(const ScanFrames& scan,
                       const Quantiser& quantiser,
                       const QueryCapOptions& options,
                       const EmbreeDevice* device);

// The standard solid angle whose cap half-angle is nearest `half_angle_rad`.
SolidAngle NearestStandardSolidAngle(double half_angle_rad);

}  // namespace capgrasp
