// Exact closest point on a triangle mesh's surface (Embree rtcPointQuery over the scene's BVH,
// closest point on each candidate triangle after Ericson, Real-Time Collision Detection 5.1.5).
// The alternative to PointIndex over dense surface samples for ICP correspondences and for the
// scan-to-model surface distance. Holds a copy of the mesh; immutable after construction, so
// concurrent queries are safe.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <memory>

#include "capgrasp/geometry/closest_point.h"
#include "capgrasp/geometry/mesh.h"
#include "capgrasp/views/embree_scene.h"

namespace capgrasp::align {

struct SurfacePoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal =
      Eigen::Vector3d::UnitZ();  // of the triangle (outward if consistently wound)
  double distance = std::numeric_limits<double>::infinity();  // inf: nothing within the radius
  int triangle = -1;
};

class MeshSurface {
 public:
  // normal_sign multiplies the triangles' normals (-1: a closed mesh wound inward, turned out).
  MeshSurface(const EmbreeDevice& device, const Mesh& mesh, double normal_sign = 1.0);
  SurfacePoint Closest(const Eigen::Vector3d& query,
                       double max_distance = std::numeric_limits<double>::infinity()) const;
  const EmbreeScene& scene() const { return *scene_; }
  const Mesh& mesh() const { return mesh_; }

 private:
  Mesh mesh_;
  double normal_sign_ = 1.0;
  std::unique_ptr<EmbreeScene> scene_;
};

}  // namespace capgrasp::align
