#include "capgrasp/geometry/convex_hull.h"

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "capgrasp/util/error.h"

namespace capgrasp {

Mesh ConvexHullMesh(std::span<const Eigen::Vector3d> points) {
  if (points.size() < 4)
    ThrowInvalid("convex hull: " + std::to_string(points.size()) +
                 " points given, at least 4 needed");
  std::vector<coordT> coords;
  coords.reserve(3 * points.size());
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite())
      ThrowInvalid("convex hull: point " + std::to_string(i) + " is not finite");
    for (int k = 0; k < 3; ++k) coords.push_back(points[i](k));
    centroid += points[i];
  }
  centroid /= static_cast<double>(points.size());
  char* buffer = nullptr;
  std::size_t size = 0;
  FILE* messages = open_memstream(&buffer, &size);
  if (!messages) throw Error(ErrorKind::kDevice, "qhull: could not open a message stream");
  auto qh = std::make_unique<qhT>();
  qh_zero(qh.get(), messages);
  std::string flags = "qhull Qt";
  const int code = qh_new_qhull(qh.get(),
                                3,
                                static_cast<int>(points.size()),
                                coords.data(),
                                False,
                                flags.data(),
                                nullptr,
                                messages);
  Mesh mesh;
  if (code == 0) {
    qhT* q = qh.get();
    std::vector<int> index(points.size(), -1);  // point id -> mesh vertex
    qhT* qh = q;                                // FORALLfacets and FOREACHvertex_ refer to `qh`
    facetT* facet;
    FORALLfacets {
      int corner[3];
      int k = 0;
      vertexT *vertex, **vertexp;
      FOREACHvertex_(facet->vertices) {
        if (k < 3) {
          const int id = qh_pointid(qh, vertex->point);
          if (index[id] < 0) {
            index[id] = static_cast<int>(mesh.vertices.size());
            mesh.vertices.push_back(points[id].cast<float>());
          }
          corner[k] = index[id];
        }
        ++k;
      }
      if (k != 3) continue;
      // Wound so the normal points away from the interior (qhull's vertex order is not).
      const Eigen::Vector3d a = mesh.vertices[corner[0]].cast<double>();
      const Eigen::Vector3d b = mesh.vertices[corner[1]].cast<double>();
      const Eigen::Vector3d c = mesh.vertices[corner[2]].cast<double>();
      const bool outward = (b - a).cross(c - a).dot(a - centroid) >= 0;
      mesh.triangles.emplace_back(
          corner[0], outward ? corner[1] : corner[2], outward ? corner[2] : corner[1]);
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
    ThrowInvalid("convex hull: qhull failed (code " + std::to_string(code) + "): " + text);
  }
  return mesh;
}

}  // namespace capgrasp
