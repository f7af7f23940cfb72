// Mass, centre of mass and inertia tensor of a rigid object from its triangle mesh, for the
// dynamic grasp test (dynamic_grasp.h).
//
// A closed mesh (every edge shared by two consistently oriented triangles, ComputeMeshStats's
// test) is integrated exactly as a uniform solid: signed tetrahedra from the origin to each
// triangle (volume, first and second moments), so an inward-wound closed mesh gives the same
// answer as an outward one. An open mesh encloses no volume; its documented fallback is the
// solid convex hull of its vertices (qhull), which over-estimates the volume of concave shapes
// (a mug's hull includes its bore) but gives a positive-definite inertia of the right size.
// Mass: the caller's (a release's mass_kg), else density times volume.
//
// Pure functions; thread-safe (reentrant qhull). Units: SI (kg, m, kg m^2).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string_view>

#include "capgrasp/geometry/mesh.h"

namespace capgrasp {

enum class MassSource {
  kClosedMesh = 0,  // the mesh itself, closed
  kConvexHull = 1,  // the mesh is open: its convex hull
};
std::string_view MassSourceName(MassSource source);  // "closed_mesh", "convex_hull"

struct MassProperties {
  double mass_kg = 0.0;
  double volume_m3 = 0.0;  // of the solid integrated (the mesh, or its hull)
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();  // mesh frame, metres
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();         // about the centre of mass, mesh axes
  MassSource source = MassSource::kClosedMesh;
};

struct MassOptions {
  // Used when mass_kg is not given: kg / m^3 (water; household objects of the YCB set range
  // from about 100 (foam, hollow boxes) to 2700 (metal)).
  double density_kg_m3 = 1000.0;
  std::optional<double> mass_kg;  // e.g. the release's mass for the model

  // Throws Error(kInvalidInput) naming the bad field and its value.
  void Validate() const;
};

// Throws Error(kInvalidInput) for an empty mesh, a mesh (or hull) without volume, or bad
// options.
MassProperties ComputeMassProperties(const Mesh& mesh, const MassOptions& options = {});

}  // namespace capgrasp
