// Contact points between a hand link's collision primitives and the object mesh for the
// dynamic test: each primitive is shrunk to a core c inside its surface (its edges become
// rounded by c), and every place where the core comes within c + skin of the mesh is a contact
// with depth c - d along the closest pair (core to mesh). Exact distances throughout
// (grasp/collision.h for the primitive-triangle pairs, Ericson's closest points for the rest).
//
// A single closest pair per primitive-triangle pair is not a contact manifold: a box edge lying
// along one large triangle would touch at one point and pivot about it. So besides each pair's
// closest points, the core's own vertices (box corners, capsule segment ends, sphere centre)
// are tested against each nearby triangle, and the triangle's vertices against the core; per
// primitive the deepest candidates at least `spacing` apart are kept, up to `max_per_primitive`.
// Pure functions of their inputs; thread-safe. Units: metres, object frame.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/grasp/collision.h"

namespace capgrasp {

struct CoreContact {
  int primitive = -1;
  Eigen::Vector3d on_mesh = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, from the core into the object
  double depth = 0.0;                                 // margin - distance (< 0: a gap)
};

struct CoreContactOptions {
  double skin = 2e-4;      // contacts up to this gap outside the primitive's surface (m)
  double spacing = 0.004;  // kept contacts of one primitive at least this far apart (m)
  int max_per_primitive = 6;
};

// Appends the contacts of `cores` (already shrunk by margins[i]) to *out. Returns the index of
// a core that meets the mesh (penetration deeper than its margin: no defined normal), or -1.
int FindCoreContacts(const MeshCollider& collider,
                     const Mesh& mesh,
                     std::span<const Primitive> cores,
                     std::span<const double> margins,
                     const CoreContactOptions& options,
                     std::vector<CoreContact>* out);

}  // namespace capgrasp
