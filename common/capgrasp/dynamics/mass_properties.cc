#include "capgrasp/dynamics/mass_properties.h"

#include <cmath>
#include <string>
#include <vector>

#include "capgrasp/geometry/convex_hull.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

// Volume integrals of a set of tetrahedra (apex, a, b, c), signed by orientation.
struct Moments {
  double volume = 0.0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();   // integral of x dV
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();  // integral of x x^T dV

  void AddTetrahedron(const Eigen::Vector3d& o,
                      const Eigen::Vector3d& a,
                      const Eigen::Vector3d& b,
                      const Eigen::Vector3d& c,
                      double sign = 1.0) {
    const double v = sign * (a - o).dot((b - o).cross(c - o)) / 6.0;
    volume += v;
    first += v * (o + a + b + c) / 4.0;
    // Integral of x x^T over a tetrahedron: V/20 (sum v_i v_i^T + s s^T), s = sum v_i.
    const Eigen::Vector3d s = o + a + b + c;
    second += v / 20.0 *
              (o * o.transpose() + a * a.transpose() + b * b.transpose() + c * c.transpose() +
               s * s.transpose());
  }
};

// The solid convex hull of the mesh's vertices, as tetrahedra from an interior point.
Moments HullMoments(const Mesh& mesh) {
  std::vector<Eigen::Vector3d> points;
  points.reserve(mesh.vertices.size());
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& v : mesh.vertices) {
    points.push_back(v.cast<double>());
    centroid += points.back();
  }
  centroid /= static_cast<double>(points.size());
  Mesh hull;
  try {
    hull = ConvexHullMesh(points);
  } catch (const Error& e) {
    ThrowInvalid(std::string("mass properties: the open mesh's convex hull failed: ") + e.what());
  }
  Moments m;
  for (const Eigen::Vector3i& t : hull.triangles)  // wound outward: positive volumes
    m.AddTetrahedron(centroid,
                     hull.vertices[t(0)].cast<double>(),
                     hull.vertices[t(1)].cast<double>(),
                     hull.vertices[t(2)].cast<double>());
  return m;
}

}  // namespace

std::string_view MassSourceName(MassSource source) {
  return source == MassSource::kClosedMesh ? "closed_mesh" : "convex_hull";
}

void MassOptions::Validate() const {
  if (!(density_kg_m3 > 0) || !std::isfinite(density_kg_m3))
    ThrowInvalid("MassOptions.density_kg_m3 = " + std::to_string(density_kg_m3) + ": must be > 0");
  if (mass_kg && (!(*mass_kg > 0) || !std::isfinite(*mass_kg)))
    ThrowInvalid("MassOptions.mass_kg = " + std::to_string(*mass_kg) + ": must be > 0");
}

MassProperties ComputeMassProperties(const Mesh& mesh, const MassOptions& options) {
  options.Validate();
  if (mesh.empty()) ThrowInvalid("mass properties: the mesh has no triangles");
  const MeshStats stats = ComputeMeshStats(mesh);
  MassProperties out;
  Moments m;
  if (stats.closed) {
    out.source = MassSource::kClosedMesh;
    const Eigen::Vector3d o = Eigen::Vector3d::Zero();
    for (const auto& t : mesh.triangles)
      m.AddTetrahedron(o,
                       mesh.vertices[t(0)].cast<double>(),
                       mesh.vertices[t(1)].cast<double>(),
                       mesh.vertices[t(2)].cast<double>());
    if (m.volume < 0) {  // wound inward: every integral has the wrong sign
      m.volume = -m.volume;
      m.first = -m.first;
      m.second = -m.second;
    }
  } else {
    out.source = MassSource::kConvexHull;
    m = HullMoments(mesh);
  }
  const double scale = mesh.vertices.empty() ? 0.0 : stats.sphere_radius_m;
  if (!(m.volume > 1e-12 * scale * scale * scale) || !std::isfinite(m.volume))
    ThrowInvalid(std::string("mass properties: the ") +
                 (stats.closed ? "closed mesh" : "open mesh's convex hull") +
                 " encloses no volume (" + std::to_string(m.volume) + " m^3)");
  out.volume_m3 = m.volume;
  out.mass_kg = options.mass_kg ? *options.mass_kg : options.density_kg_m3 * m.volume;
  const double density = out.mass_kg / m.volume;
  out.center_of_mass = m.first / m.volume;
  const Eigen::Matrix3d about_com =
      density * (m.second - m.volume * out.center_of_mass * out.center_of_mass.transpose());
  out.inertia = about_com.trace() * Eigen::Matrix3d::Identity() - about_com;
  out.inertia = 0.5 * (out.inertia + out.inertia.transpose());
  return out;
}

}  // namespace capgrasp
