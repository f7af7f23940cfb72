#include "capgrasp/align/surface_query.h"

#include <cmath>

namespace capgrasp::align {

namespace {

struct QueryState {
  const Mesh* mesh;
  Eigen::Vector3d p;
  SurfacePoint best;
};

bool ClosestCallback(RTCPointQueryFunctionArguments* args) {
  auto* s = static_cast<QueryState*>(args->userPtr);
  const Eigen::Vector3i& t = s->mesh->triangles[args->primID];
  const Eigen::Vector3d q = ClosestPointOnTriangle(s->p,
                                                   s->mesh->vertices[t[0]].cast<double>(),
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

MeshSurface::MeshSurface(const EmbreeDevice& device, const Mesh& mesh, double normal_sign)
    : mesh_(mesh), normal_sign_(normal_sign), scene_(std::make_unique<EmbreeScene>(device, mesh)) {}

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
  s.best.normal = normal_sign_ * mesh_.TriangleNormal(static_cast<std::size_t>(s.best.triangle));
  return s.best;
}

}  // namespace capgrasp::align
