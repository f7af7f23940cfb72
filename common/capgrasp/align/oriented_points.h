// Points with unit normals, the common currency of alignment: a scan's back-projected pixels
// (normals from the depth image, facing the camera) or a model's surface samples (normals of
// their triangles). Sampling, thinning and principal axes. Pure functions, thread-safe.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <span>
#include <vector>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/query/scan_cap.h"

namespace capgrasp::align {

struct OrientedPoints {
  std::vector<Eigen::Vector3d> points;   // metres
  std::vector<Eigen::Vector3d> normals;  // unit, same length as points
  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  Eigen::Vector3d Centroid() const;
  // x -> transform * x (normals rotated).
  OrientedPoints Transformed(const Eigen::Isometry3d& transform) const;
};

// `count` points on the surface, area-weighted and stratified over triangles (seeded), each with
// its triangle's unit normal. Degenerate triangles get no samples. Throws Error(kInvalidInput)
// for an empty mesh, zero area or count < 1.
OrientedPoints SampleSurface(const Mesh& mesh, int count, std::uint64_t seed = 1);

// One point per occupied voxel of side `voxel_m` (the mean of its points, normals averaged and
// renormalised), in first-seen order. Throws for voxel_m <= 0.
OrientedPoints VoxelDownsample(const OrientedPoints& in, double voxel_m);

// At most `max_count` points, an evenly strided subset (deterministic).
OrientedPoints Subsample(const OrientedPoints& in, std::size_t max_count);

// Object points of each frame (largest connected component of valid depth, every `stride`-th
// pixel), in the world frame, each with the normal of the depth surface there (central
// differences over `stride` pixels, oriented toward its camera). Pixels at a depth
// discontinuity or on the image border get no normal and are left out.
OrientedPoints BackProjectOriented(std::span<const DepthFrame> frames, int stride = 2);
// The same from frames prepared once (their depth and object masks, not recomputed).
OrientedPoints BackProjectOriented(const ScanFrames& scan, int stride = 2);

// Principal axes of points (columns, by decreasing variance, right-handed) about their centroid.
Eigen::Matrix3d PrincipalAxes(std::span<const Eigen::Vector3d> points);

}  // namespace capgrasp::align
