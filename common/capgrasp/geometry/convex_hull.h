// The convex hull of a point set as a closed triangle mesh (qhull, triangulated facets), wound
// counter-clockwise seen from outside, with only the points on the hull as vertices.
// Pure function; thread-safe (reentrant qhull). Units: those of the points.
#pragma once

#include <Eigen/Core>
#include <span>

#include "capgrasp/geometry/mesh.h"

namespace capgrasp {

// Throws Error(kInvalidInput) for fewer than 4 points, non-finite coordinates, or points that
// span no volume (all on a plane or a line: qhull's message is named).
Mesh ConvexHullMesh(std::span<const Eigen::Vector3d> points);

}  // namespace capgrasp
