// The seen object completed from the scan alone, for grasps planned on the scan itself when no
// stored model resembles it (the pipeline's scan grasps, pipeline.h).
//
// A partial scan shows the surface facing the cameras. Many objects are near-symmetric about
// a plane facing the viewer, so the seen points are mirrored through a plane normal to the
// scan's centre direction (Bohg et al. 2011, "Mind the gap: robotic grasping under incomplete
// observation"), placed by what the cameras saw: a mirrored point that would lie in front of a
// seen depth (the camera saw through it), or off the object's pixels in some frame (the camera
// saw past it), contradicts the frames. Of `offsets` depths from the scan's front to a scan
// size behind its back, the middle of the run around the fewest contradictions (within 1% of
// the tested points of it, for noise) is kept. The completed object is the convex hull of the
// seen and mirrored points: closed, wound outward, a shape the grasp planner and the analyses
// take. Measured on the grasp experiment against the shallowest plane free space allows, over
// tilted normals, the least completed volume (docs/results/grasping.md): that lost.
// The scan's own fit to the hull (the share of scan points within inlier_radius_fraction of its
// radius from its surface) says how much the hull is the object: near 1 for convex objects,
// low for concave ones (the inner faces of an L are far from its hull).
// Pure functions over const data; thread-safe. Units: SI.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/query/scan_cap.h"

namespace capgrasp::plan {

struct ScanHullOptions {
  int offsets = 32;                      // mirror-plane depths tried, >= 2
  std::size_t test_points = 400;         // mirrored points tested against the frames, >= 10
  std::size_t hull_points = 3000;        // seen points (and as many mirrored) of the hull, >= 10
  double depth_tolerance_m = 0.004;      // in front of a seen depth by more: seen through
  int silhouette_margin_px = 3;          // off the object's pixels by more: seen past the object
  double inlier_radius_fraction = 0.05;  // of the hull's radius (as the aligner's inlier share)
  // Throws Error(kInvalidInput) naming the bad field.
  void Validate() const;
};

struct ScanHull {
  Mesh mesh;                                           // world frame, closed, outward
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // the hull's bounding sphere, world
  double radius_m = 0;
  double plane_offset_m = 0;      // the mirror plane: x . center_direction = this
  double contradicted_share = 0;  // of the tested mirrored points, at that plane
  double inlier_fraction = 0;     // scan points within the inlier radius of the surface
};

// `points`: the scan's object points (world); `center_direction`: unit, object -> central
// camera. Throws Error(kInvalidInput) for bad options, fewer than 10 points, or points that
// span no volume.
ScanHull CompleteScan(const ScanFrames& scan,
                      std::span<const Eigen::Vector3d> points,
                      const Eigen::Vector3d& center_direction,
                      const ScanHullOptions& options = {});

// Distance from a point inside (or on) a closed convex mesh to its surface: the smallest
// distance to its triangles' planes; 0 outside.
double DepthInsideConvex(const Mesh& hull, const Eigen::Vector3d& p);

}  // namespace capgrasp::plan
