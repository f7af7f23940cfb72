// The 60 synthetic depth views of a database model (seed paper II-C), and one view from any
// direction (used by alignment).
//
// Framing (FrameModelView): the model's bounding sphere (centre c, radius R) is seen by a
// square perspective camera at c + direction * d, d = distance_factor * R, looking at c; the
// field of view is the sphere's angular diameter 2 asin(R/d), so the whole sphere fits the
// image and touches its border. Image "up" (-y) is the projection of world +z (every one of
// the 60 views is at least 11.6 deg away from ±z; for an arbitrary direction parallel to z,
// LookAt's deterministic fallback axis applies).
// 8-bit image (NormaliseViewDepth, the one place the normalisation lives): linear depth over
// the sphere's depth range [d-R, d+R] maps to 255 (near) .. 1 (far), background 0.
// All functions are thread-safe (the scene is only read); RenderModelViews spreads views over
// `jobs` threads and its result does not depend on jobs.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <vector>

#include "capgrasp/views/camera.h"
#include "capgrasp/views/depth_render.h"
#include "capgrasp/views/embree_scene.h"

namespace capgrasp {

struct ModelViewOptions {
  // Width and height of each view, pixels, in [8, 4096].
  int resolution = 256;
  // Camera distance from the centre in bounding radii, > 1 (3: a moderate perspective).
  double distance_factor = 3.0;
  // Threads; <= 0 uses every hardware thread.
  int jobs = 0;

  // Throws Error(kInvalidInput) naming the bad field.
  void Validate() const;
};

// Camera and depth range of a view framed on a bounding sphere.
struct ViewFrame {
  PinholeIntrinsics intrinsics;
  Eigen::Isometry3d camera_to_world = Eigen::Isometry3d::Identity();
  double distance_m = 0;  // camera to sphere centre
  double near_m = 0;      // d - R: linear depth of the sphere's nearest point
  double far_m = 0;       // d + R: linear depth of the sphere's farthest point
};

struct ModelView {
  int index = -1;                                        // view index in [0, 60); -1: arbitrary
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  // unit, centre -> camera
  ViewFrame frame;
  DepthImage depth;
  cv::Mat image8;         // CV_8UC1, NormaliseViewDepth(depth, frame.near_m, frame.far_m)
  cv::Mat mask;           // CV_8UC1, 255 where depth > 0, else 0
  float depth_min_m = 0;  // smallest / largest hit depth; both 0 when nothing was hit
  float depth_max_m = 0;
  int pixels = 0;  // hit pixels
};

// The framing described above. Throws Error(kInvalidInput) for a non-finite centre, a
// radius <= 0, a zero direction or bad options.
ViewFrame FrameModelView(const Eigen::Vector3d& center,
                         double radius_m,
                         const Eigen::Vector3d& direction,
                         const ModelViewOptions& options = {});

// The canonical 8-bit view: depth z in [near, far] -> 1 + round(254 (far - z) / (far - near)),
// clamped to [1, 255]; no hit -> 0. Requires 0 <= near < far.
cv::Mat NormaliseViewDepth(const DepthImage& depth, double near_m, double far_m);

// One view from `direction` (centre -> camera), rendered with options.jobs threads.
ModelView RenderModelView(const EmbreeScene& scene,
                          const Eigen::Vector3d& center,
                          double radius_m,
                          const Eigen::Vector3d& direction,
                          const ModelViewOptions& options = {},
                          int index = -1);

// The 60 views, result[i] from ViewDirections()[i].
std::vector<ModelView> RenderModelViews(const EmbreeScene& scene,
                                        const Eigen::Vector3d& center,
                                        double radius_m,
                                        const ModelViewOptions& options = {});

}  // namespace capgrasp
