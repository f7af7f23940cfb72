// A hand's collision geometry as triangle meshes, for pictures (views/grasp_render.h) and for
// anything else that wants the hand as triangles. Boxes are exact (8 vertices, 12 triangles);
// spheres and capsules are tessellated with their vertices on the surface (so the mesh lies
// inside the primitive by at most r * (1 - cos(pi / slices))); mesh shapes are read with
// LoadMesh in their declared units. Each shape is placed by its pose in its link's frame.
// Pure functions on immutable values: thread-safe.
#pragma once

#include <Eigen/Geometry>
#include <vector>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/hand/hand_model.h"

namespace capgrasp {

struct HandTessellation {
  // Segments around a sphere's or capsule's axis, >= 3.
  int slices = 24;
  // Segments from pole to pole of a sphere (a capsule's two caps together), even, >= 2.
  int stacks = 12;

  // Throws Error(kInvalidInput) naming the bad field and its value.
  void Validate() const;
};

// The triangles of one collision shape in its link's frame. Throws Error(kInvalidInput or
// kIo) for a mesh shape whose file cannot be read.
Mesh ShapeMesh(const CollisionShape& shape, const HandTessellation& options = {});

// One mesh per link (index = link index) in that link's frame: the union of its shapes (a link
// without collision geometry gets an empty mesh). Mesh files are read once here.
std::vector<Mesh> LinkMeshes(const HandModel& hand, const HandTessellation& options = {});

// The links' meshes placed by `link_poses` (link frame -> palm frame, as from
// HandModel::ForwardKinematics) and merged into one mesh in the palm frame. Throws
// Error(kInvalidInput) when the two lists differ in length.
Mesh PosedHandMesh(const std::vector<Mesh>& link_meshes,
                   const std::vector<Eigen::Isometry3d>& link_poses);

}  // namespace capgrasp
