#include "capgrasp/dynamics/core_contacts.h"

#include <algorithm>
#include <cmath>

#include "capgrasp/geometry/closest_point.h"

namespace capgrasp {
namespace {

using Eigen::Vector3d;

constexpr double kTouching = 1e-9;      // m: closer gives no direction
constexpr double kSameDirection = 0.8;  // cosine: within 37 degrees of the closest pair's

// The core's vertices and the radius around them (box corners with 0; a capsule's segment
// ends or a sphere's centre with the core radius).
void CoreVertices(const Primitive& p, std::vector<Vector3d>* v, double* radius) {
  v->clear();
  switch (p.kind) {
    case Primitive::Kind::kBox:
      for (int i = 0; i < 8; ++i)
        v->push_back(p.pose * Vector3d(i & 1 ? p.half_size.x() : -p.half_size.x(),
                                       i & 2 ? p.half_size.y() : -p.half_size.y(),
                                       i & 4 ? p.half_size.z() : -p.half_size.z()));
      *radius = 0;
      break;
    case Primitive::Kind::kCapsule:
      v->push_back(p.pose * Vector3d(0, 0, -p.half_length));
      v->push_back(p.pose * Vector3d(0, 0, p.half_length));
      *radius = p.radius;
      break;
    case Primitive::Kind::kSphere:
      v->push_back(p.pose.translation());
      *radius = p.radius;
      break;
  }
}

// The closest point of the core to `x` (x itself when inside).
Vector3d ClosestOnCore(const Primitive& p, const Vector3d& x) {
  const Vector3d local = p.pose.inverse() * x;
  switch (p.kind) {
    case Primitive::Kind::kBox:
      return p.pose * local.cwiseMax(-p.half_size).cwiseMin(p.half_size);
    case Primitive::Kind::kCapsule: {
      const Vector3d axis(0, 0, std::clamp(local.z(), -p.half_length, p.half_length));
      const Vector3d off = local - axis;
      const double n = off.norm();
      return p.pose * (n <= p.radius ? local : Vector3d(axis + off * (p.radius / n)));
    }
    case Primitive::Kind::kSphere: {
      const double n = local.norm();
      return p.pose * (n <= p.radius ? local : Vector3d(local * (p.radius / n)));
    }
  }
  return x;
}

}  // namespace

int FindCoreContacts(const MeshCollider& collider,
                     const Mesh& mesh,
                     std::span<const Primitive> cores,
                     std::span<const double> margins,
                     const CoreContactOptions& options,
                     std::vector<CoreContact>* out) {
  double tolerance = 0;
  for (double m : margins) tolerance = std::max(tolerance, m + options.skin);
  std::vector<Proximity> near;
  collider.Within(cores, tolerance, &near);
  if (near.empty()) return -1;
  std::stable_sort(near.begin(), near.end(), [](const Proximity& a, const Proximity& b) {
    return a.primitive < b.primitive;
  });
  int deep = -1;
  std::vector<CoreContact> candidates;
  std::vector<Vector3d> vertices;
  // `along`: the pair's exact closest-pair direction; a vertex candidate pointing elsewhere
  // is a vertex beyond the triangle's plane but outside its edges (not a contact with it).
  auto add =
      [&](int prim, const Vector3d& on_mesh, const Vector3d& on_core, const Vector3d* along) {
        const double d = (on_mesh - on_core).norm();
        if (d >= margins[prim] + options.skin) return;
        if (d <= kTouching) {
          if (!along && deep < 0) deep = prim;
          return;
        }
        const Vector3d n = (on_mesh - on_core) / d;
        if (along && n.dot(*along) < kSameDirection) return;
        candidates.push_back({prim, on_mesh, n, margins[prim] - d});
      };
  std::size_t i = 0;
  while (i < near.size()) {
    const int prim = near[i].primitive;
    const Primitive& core = cores[prim];
    double radius = 0;
    CoreVertices(core, &vertices, &radius);
    candidates.clear();
    for (; i < near.size() && near[i].primitive == prim; ++i) {
      const Proximity& p = near[i];
      add(prim, p.on_mesh, p.on_primitive, nullptr);
      if (p.distance <= kTouching) continue;
      const Vector3d along = (p.on_mesh - p.on_primitive) / p.distance;
      const auto& t = mesh.triangles[p.triangle];
      const Vector3d a = mesh.vertices[t(0)].cast<double>();
      const Vector3d b = mesh.vertices[t(1)].cast<double>();
      const Vector3d c = mesh.vertices[t(2)].cast<double>();
      for (const Vector3d& v : vertices) {
        const Vector3d q = ClosestPointOnTriangle(v, a, b, c);
        const double n = (q - v).norm();
        if (n > radius) add(prim, q, v + (q - v) * (radius / n), &along);
      }
      for (const Vector3d* v : {&a, &b, &c}) add(prim, *v, ClosestOnCore(core, *v), &along);
    }
    std::stable_sort(candidates.begin(),
                     candidates.end(),
                     [](const CoreContact& x, const CoreContact& y) { return x.depth > y.depth; });
    const std::size_t begin = out->size();
    for (const CoreContact& c : candidates) {
      if (static_cast<int>(out->size() - begin) >= options.max_per_primitive) break;
      bool spaced = true;
      for (std::size_t k = begin; k < out->size() && spaced; ++k)
        spaced = ((*out)[k].on_mesh - c.on_mesh).norm() >= options.spacing;
      if (spaced) out->push_back(c);
    }
  }
  return deep;
}

}  // namespace capgrasp
