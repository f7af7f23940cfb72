#include "capgrasp/dynamics/mass_properties.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "capgrasp/geometry/stats.h"
#include "capgrasp/util/error.h"

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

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
  std::vector<coordT> points;
  points.reserve(3 * mesh.vertices.size());
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& v : mesh.vertices) {
    for (int i = 0; i < 3; ++i) points.push_back(v(i));
    centroid += v.cast<double>();
  }
  centroid /= static_cast<double>(mesh.vertices.size());
  char* buffer = nullptr;
  std::size_t size = 0;
  FILE* messages = open_memstream(&buffer, &size);
  if (!messages) throw Error(ErrorKind::kDevice, "qhull: could not open a message stream");
  auto qh = std::make_unique<qhT>();
  qh_zero(qh.get(), messages);
  std::string flags = "qhull Qt";
  const int code = qh_new_qhull(qh.get(),
                                3,
                                static_cast<int>(mesh.vertices.size()),
                                points.data(),
                                False,
                                flags.data(),
                                nullptr,
                                messages);
  Moments m;
  if (code == 0) {
    qhT* q = qh.get();  // FORALLfacets and FOREACHvertex_ refer to `qh`
    {
      qhT* qh = q;
      facetT* facet;
      FORALLfacets {
        std::array<Eigen::Vector3d, 3> corner;
        int k = 0;
        vertexT *vertex, **vertexp;
        FOREACHvertex_(facet->vertices) {
          if (k < 3)
            corner[k] = Eigen::Vector3d(vertex->point[0], vertex->point[1], vertex->point[2]);
          ++k;
        }
        if (k != 3) continue;
        const double det =
            (corner[0] - centroid).dot((corner[1] - centroid).cross(corner[2] - centroid));
        m.AddTetrahedron(centroid, corner[0], corner[1], corner[2], det < 0 ? -1.0 : 1.0);
      }
    }
  }
  int curlong = 0, totlong = 0;
  qh_freeqhull(qh.get(), !qh_ALL);
  qh_memfreeshort(qh.get(), &curlong, &totlong);
  std::fclose(messages);
  std::string text = buffer ? std::string(buffer, size) : std::string();
  std::free(buffer);
  if (code != 0) {
    if (auto end = text.find('\n'); end != std::string::npos) text.resize(end);
    ThrowInvalid("mass properties: the open mesh's convex hull failed (qhull code " +
                 std::to_string(code) + "): " + text);
  }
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
