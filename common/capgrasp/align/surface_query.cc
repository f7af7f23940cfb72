#include "capgrasp/align/surface_query.h"

#include <cmath>

namespace capgrasp::align {

Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

namespace {

struct QueryState {
  const Mesh* mesh;
  Eigen::Vector3d p;
  SurfacePoint best;
};

bool ClosestCallback(RTCPointQueryFunctionArguments* args) {
  auto* s = static_cast<QueryState*>(args->userPtr);
  const Eigen::Vector3i& t = s->mesh->triangles[args->primID];
  const Eigen::Vector3d q = ClosestPointOnTriangle(s->p, s->mesh->vertices[t[0]].cast<double>(),
                                                   s->mesh->vertices[t[1]].cast<double>(),
                                                   s->mesh->vertices[t[2]].cast<double>());
  const double d = (q - s->p).norm();
  if (d < s->best.distance) {
    s->best.distance = d;
    s->best.point = q;
    s->best.triangle = static_cast<int>(args->primID);
    args->query->radius = static_cast<float>(d) * 1.0001f + 1e-7f;
    return true;
  }
  return false;
}

}  // namespace

MeshSurface::MeshSurface(const EmbreeDevice& device, const Mesh& mesh)
    : mesh_(mesh), scene_(std::make_unique<EmbreeScene>(device, mesh)) {}

SurfacePoint MeshSurface::Closest(const Eigen::Vector3d& query, double max_distance) const {
  QueryState s{&mesh_, query, {}};
  if (std::isfinite(max_distance)) s.best.distance = max_distance;
  RTCPointQuery q;
  q.x = static_cast<float>(query.x());
  q.y = static_cast<float>(query.y());
  q.z = static_cast<float>(query.z());
  q.time = 0;
  q.radius = std::isfinite(max_distance) ? static_cast<float>(max_distance) : 1e30f;
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(scene_->get(), &q, &context, ClosestCallback, &s);
  if (s.best.triangle < 0) return SurfacePoint{};
  s.best.normal = mesh_.TriangleNormal(static_cast<std::size_t>(s.best.triangle));
  return s.best;
}

}  // namespace capgrasp::align
