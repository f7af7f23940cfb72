// Mesh statistics stored per model: counts, area, volume and closedness, centre of mass
// (solid when closed, surface otherwise), axis-aligned and oriented (principal-axes) boxes,
// bounding sphere and the largest vertex distance from the centre of mass.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "capgrasp/geometry/mesh.h"

namespace capgrasp {

struct OrientedBox {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  // columns: principal axes, right-handed
  Eigen::Vector3d size = Eigen::Vector3d::Zero();      // full side lengths along the axes, metres
};

struct MeshStats {
  std::size_t num_vertices = 0;
  std::size_t num_triangles = 0;
  double surface_area_m2 = 0;
  double volume_m3 = 0;  // |signed volume|; meaningful when closed
  bool closed = false;   // every edge shared by exactly two triangles, consistently oriented
  bool solid_center_of_mass = false;  // center_of_mass from the solid (closed) or the surface
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();
  Eigen::Vector3d aabb_min = Eigen::Vector3d::Zero();
  Eigen::Vector3d aabb_max = Eigen::Vector3d::Zero();
  OrientedBox obb;
  Eigen::Vector3d sphere_center = Eigen::Vector3d::Zero();  // bounding sphere (Ritter, refined)
  double sphere_radius_m = 0;
  double max_vertex_distance_m = 0;  // from center_of_mass: the torque radius of grasp quality

  Eigen::Vector3d aabb_size() const { return aabb_max - aabb_min; }
};

MeshStats ComputeMeshStats(const Mesh& mesh);

// +1 when the mesh is closed (MeshStats::closed) and every connected part is wound outward
// (positive signed volume), -1 when every part is wound inward, 0 when open, non-manifold,
// without volume or wound both ways: then the sign of its triangle normals cannot be trusted
// and a stage must not use it.
int OutwardNormalSign(const Mesh& mesh);

// A bounding sphere of points (Ritter's, then shrunk toward the minimal one; always contains
// every point). Throws Error(kInvalidInput) for no points.
void BoundingSphere(const std::vector<Eigen::Vector3d>& points,
                    Eigen::Vector3d& center,
                    double& radius);

}  // namespace capgrasp
