#include "capgrasp/grasp/collision.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "capgrasp/geometry/closest_point.h"
#include "capgrasp/util/error.h"

namespace capgrasp {

namespace {

using Vec3 = Eigen::Vector3d;

// Ericson 5.1.9: closest points c1 on [p1, q1] and c2 on [p2, q2]; returns squared distance.
double ClosestSegmentSegment(
    const Vec3& p1, const Vec3& q1, const Vec3& p2, const Vec3& q2, Vec3* c1, Vec3* c2) {
  constexpr double kEps = 1e-30;
  const Vec3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0, t = 0;
  if (a <= kEps && e <= kEps) {
    s = t = 0;
  } else if (a <= kEps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > 0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  *c1 = p1 + d1 * s;
  *c2 = p2 + d2 * t;
  return (*c1 - *c2).squaredNorm();
}

double BoxBoxSquaredDistance(const Eigen::AlignedBox3d& x, const Eigen::AlignedBox3d& y) {
  double sum = 0;
  for (int i = 0; i < 3; ++i) {
    const double gap = std::max({0.0, y.min()(i) - x.max()(i), x.min()(i) - y.max()(i)});
    sum += gap * gap;
  }
  return sum;
}

// Separating-axis overlap of the box [-h, h] and triangle (v0, v1, v2) in the box frame
// (Akenine-Moller's 13 axes); touching counts as overlap.
bool BoxTriangleOverlap(const Vec3& h, const Vec3& v0, const Vec3& v1, const Vec3& v2) {
  for (int i = 0; i < 3; ++i) {
    if (std::min({v0(i), v1(i), v2(i)}) > h(i)) return false;
    if (std::max({v0(i), v1(i), v2(i)}) < -h(i)) return false;
  }
  const std::array<Vec3, 3> edges = {v1 - v0, v2 - v1, v0 - v2};
  const Vec3 normal = edges[0].cross(edges[1]);
  if (std::abs(normal.dot(v0)) > h.dot(normal.cwiseAbs())) return false;
  for (const Vec3& e : edges) {
    for (int k = 0; k < 3; ++k) {
      const Vec3 axis = e.cross(Vec3::Unit(k));
      if (axis.squaredNorm() < 1e-30) continue;
      const double p0 = axis.dot(v0), p1 = axis.dot(v1), p2 = axis.dot(v2);
      const double r = h.dot(axis.cwiseAbs());
      if (std::min({p0, p1, p2}) > r || std::max({p0, p1, p2}) < -r) return false;
    }
  }
  return true;
}

// Box [-h, h] (box frame) against a triangle given in the box frame; closest points in the box
// frame.
// Returns false (nothing written) when the triangle is certainly farther than `bound`.
bool BoxTriangle(const Vec3& h,
                 const Vec3& a,
                 const Vec3& b,
                 const Vec3& c,
                 double bound,
                 double* distance,
                 Vec3* on_triangle,
                 Vec3* on_box) {
  // Lower bound: the triangle's bounds in the box frame against the box.
  double gap2 = 0;
  for (int i = 0; i < 3; ++i) {
    const double g =
        std::max({0.0, std::min({a(i), b(i), c(i)}) - h(i), -h(i) - std::max({a(i), b(i), c(i)})});
    gap2 += g * g;
  }
  if (gap2 > bound * bound) return false;
  if (BoxTriangleOverlap(h, a, b, c)) {
    *on_triangle = ClosestPointOnTriangle(Vec3::Zero(), a, b, c);
    *on_box = on_triangle->cwiseMax(-h).cwiseMin(h);
    *distance = 0;
    return true;
  }
  double best = std::numeric_limits<double>::infinity();
  auto consider = [&](const Vec3& on_t, const Vec3& on_b) {
    const double d2 = (on_t - on_b).squaredNorm();
    if (d2 < best) {
      best = d2;
      *on_triangle = on_t;
      *on_box = on_b;
    }
  };
  const std::array<Vec3, 3> tri = {a, b, c};
  for (const Vec3& v : tri) consider(v, v.cwiseMax(-h).cwiseMin(h));
  std::array<Vec3, 8> corners;
  for (int i = 0; i < 8; ++i)
    corners[i] = Vec3(i & 1 ? h(0) : -h(0), i & 2 ? h(1) : -h(1), i & 4 ? h(2) : -h(2));
  // A corner farther from the triangle's bounds than the best pair cannot improve it (a margin
  // of 1e-9 keeps the rounding of the closest point out of the decision).
  const Vec3 tri_min = a.cwiseMin(b).cwiseMin(c), tri_max = a.cwiseMax(b).cwiseMax(c);
  for (const Vec3& v : corners) {
    const double lower = (tri_min - v).cwiseMax(v - tri_max).cwiseMax(0.0).squaredNorm();
    if (lower > best * (1 + 1e-9)) continue;
    consider(ClosestPointOnTriangle(v, a, b, c), v);
  }
  // The 12 box edges join corners differing in one bit. A pair is skipped when the bounds of
  // the triangle edge are already farther from the box edge than the best pair so far.
  std::array<Vec3, 3> edge_min, edge_max;
  for (int e = 0; e < 3; ++e) {
    edge_min[e] = tri[e].cwiseMin(tri[(e + 1) % 3]);
    edge_max[e] = tri[e].cwiseMax(tri[(e + 1) % 3]);
  }
  for (int i = 0; i < 8; ++i) {
    for (int bit = 1, axis = 0; bit < 8; bit <<= 1, ++axis) {
      if (i & bit) continue;
      const Vec3& p = corners[i];
      const Vec3& q = corners[i | bit];
      for (int e = 0; e < 3; ++e) {
        double lower = 0;
        for (int k = 0; k < 3; ++k) {
          const double lo = k == axis ? -h(k) : p(k), hi = k == axis ? h(k) : p(k);
          const double g = std::max({0.0, edge_min[e](k) - hi, lo - edge_max[e](k)});
          lower += g * g;
        }
        if (lower >= best) continue;
        Vec3 on_b, on_t;
        ClosestSegmentSegment(p, q, tri[e], tri[(e + 1) % 3], &on_b, &on_t);
        consider(on_t, on_b);
      }
    }
  }
  *distance = std::sqrt(best);
  return true;
}

// Segment [p, q] against a triangle (same frame): squared distance and closest points.
double SegmentTriangle(const Vec3& p,
                       const Vec3& q,
                       const Vec3& a,
                       const Vec3& b,
                       const Vec3& c,
                       Vec3* on_segment,
                       Vec3* on_triangle) {
  const Vec3 n = (b - a).cross(c - a);
  const double dp = n.dot(p - a), dq = n.dot(q - a);
  if ((dp <= 0 && dq >= 0) || (dp >= 0 && dq <= 0)) {
    if (dp != dq) {
      const Vec3 x = p + (dp / (dp - dq)) * (q - p);
      const Vec3 y = ClosestPointOnTriangle(x, a, b, c);
      if ((x - y).squaredNorm() <= 1e-24) {
        *on_segment = x;
        *on_triangle = y;
        return 0;
      }
    }
  }
  double best = std::numeric_limits<double>::infinity();
  auto consider = [&](const Vec3& on_s, const Vec3& on_t) {
    const double d2 = (on_s - on_t).squaredNorm();
    if (d2 < best) {
      best = d2;
      *on_segment = on_s;
      *on_triangle = on_t;
    }
  };
  consider(p, ClosestPointOnTriangle(p, a, b, c));
  consider(q, ClosestPointOnTriangle(q, a, b, c));
  const std::array<Vec3, 3> tri = {a, b, c};
  for (int e = 0; e < 3; ++e) {
    Vec3 on_s, on_t;
    ClosestSegmentSegment(p, q, tri[e], tri[(e + 1) % 3], &on_s, &on_t);
    consider(on_s, on_t);
  }
  return best;
}

// A core point set swollen by `radius` (sphere: a point, capsule: a segment): distance and
// closest point on the swollen surface.
void Swell(double core_distance,
           double radius,
           const Vec3& on_core,
           const Vec3& on_triangle,
           Proximity* result) {
  result->distance = std::max(0.0, core_distance - radius);
  result->on_mesh = on_triangle;
  if (core_distance > radius)
    result->on_primitive = on_core + (on_triangle - on_core) * (radius / core_distance);
  else
    result->on_primitive = on_triangle;
}

// Squared lower bounds on the distance from a primitive to anything inside a node's box: the
// largest of (1) the box against the primitive's mesh-frame bounds, (2) against its bounding
// sphere and, for a box primitive, (3) the node box's bounds in the box frame against the box
// (tight when the box is turned, where (1) is loose).
class NodeBound {
 public:
  NodeBound(const Primitive& primitive, const Eigen::AlignedBox3d& query)
      : query_(query),
        centre_(primitive.pose.translation()),
        sphere_(primitive.MaxDistanceFrom(centre_)),
        is_box_(primitive.kind == Primitive::Kind::kBox),
        rotation_t_(primitive.pose.linear().transpose()),
        abs_rotation_t_(rotation_t_.cwiseAbs()),
        half_(primitive.half_size) {}

  // Stops at the first bound above `prune2` (the caller's squared cutoff, which only shrinks):
  // such a node is pruned whatever its exact bound, and pruned nodes are never ordered
  // against kept ones differently, so the traversal visits what it would with every bound.
  double operator()(const Eigen::AlignedBox3d& box, double prune2) const {
    double best = BoxBoxSquaredDistance(box, query_);
    if (best > prune2) return best;
    const double to_centre = std::sqrt(box.squaredExteriorDistance(centre_));
    const double s = std::max(0.0, to_centre - sphere_);
    best = std::max(best, s * s);
    if (best > prune2) return best;
    if (is_box_) {
      const Vec3 c = rotation_t_ * (box.center() - centre_);
      const Vec3 e = abs_rotation_t_ * (0.5 * box.sizes());
      const Vec3 gap = (c.cwiseAbs() - e - half_).cwiseMax(0.0);
      best = std::max(best, gap.squaredNorm());
    }
    return best;
  }

 private:
  Eigen::AlignedBox3d query_;
  Vec3 centre_;
  double sphere_;
  bool is_box_;
  Eigen::Matrix3d rotation_t_, abs_rotation_t_;
  Vec3 half_;
};

}  // namespace

Primitive Primitive::FromShape(const CollisionShape& shape,
                               const Eigen::Isometry3d& shape_to_mesh) {
  Primitive p;
  p.pose = shape_to_mesh;
  switch (shape.kind) {
    case CollisionShape::Kind::kBox:
      p.kind = Kind::kBox;
      p.half_size = 0.5 * shape.size;
      break;
    case CollisionShape::Kind::kCapsule:
      p.kind = Kind::kCapsule;
      p.radius = shape.radius;
      p.half_length = 0.5 * shape.length;
      break;
    case CollisionShape::Kind::kSphere:
      p.kind = Kind::kSphere;
      p.radius = shape.radius;
      break;
    case CollisionShape::Kind::kMesh:
      ThrowInvalid("collision shape '" + shape.name +
                   "': mesh shapes are not supported by the mesh collider (use boxes, capsules or "
                   "spheres)");
  }
  return p;
}

Eigen::AlignedBox3d Primitive::Bounds() const {
  const Vec3 c = pose.translation();
  switch (kind) {
    case Kind::kBox: {
      const Vec3 e = pose.linear().cwiseAbs() * half_size;
      return Eigen::AlignedBox3d(c - e, c + e);
    }
    case Kind::kCapsule: {
      const Vec3 axis = pose.linear().col(2) * half_length;
      const Vec3 e = axis.cwiseAbs() + Vec3::Constant(radius);
      return Eigen::AlignedBox3d(c - e, c + e);
    }
    case Kind::kSphere:
      break;
  }
  return Eigen::AlignedBox3d(c - Vec3::Constant(radius), c + Vec3::Constant(radius));
}

double Primitive::MaxDistanceFrom(const Vec3& point) const {
  switch (kind) {
    case Kind::kBox: {
      // The farthest corner: per box axis, the side away from the point.
      const Vec3 local = pose.inverse() * point;
      Vec3 corner;
      for (int i = 0; i < 3; ++i) corner(i) = local(i) >= 0 ? -half_size(i) : half_size(i);
      return (corner - local).norm();
    }
    case Kind::kCapsule: {
      const Vec3 axis = pose.linear().col(2) * half_length;
      const Vec3 c = pose.translation();
      return std::max((c + axis - point).norm(), (c - axis - point).norm()) + radius;
    }
    case Kind::kSphere:
      break;
  }
  return (pose.translation() - point).norm() + radius;
}

namespace {

// The exact distance, or distance infinity when the pair is certainly farther than `bound`.
// `to_box` is the box primitive's inverse pose (unused otherwise).
Proximity Distance(const Primitive& primitive,
                   const Eigen::Isometry3d& to_box,
                   const Vec3& a,
                   const Vec3& b,
                   const Vec3& c,
                   double bound) {
  Proximity result;
  result.primitive = 0;
  result.triangle = 0;
  switch (primitive.kind) {
    case Primitive::Kind::kBox: {
      Vec3 on_t, on_b;
      if (!BoxTriangle(primitive.half_size,
                       to_box * a,
                       to_box * b,
                       to_box * c,
                       bound,
                       &result.distance,
                       &on_t,
                       &on_b))
        return result;
      result.on_mesh = primitive.pose * on_t;
      result.on_primitive = primitive.pose * on_b;
      break;
    }
    case Primitive::Kind::kCapsule: {
      const Vec3 axis = primitive.pose.linear().col(2) * primitive.half_length;
      const Vec3 centre = primitive.pose.translation();
      Vec3 on_s, on_t;
      const double d2 = SegmentTriangle(centre - axis, centre + axis, a, b, c, &on_s, &on_t);
      Swell(std::sqrt(d2), primitive.radius, on_s, on_t, &result);
      break;
    }
    case Primitive::Kind::kSphere: {
      const Vec3 centre = primitive.pose.translation();
      const Vec3 on_t = ClosestPointOnTriangle(centre, a, b, c);
      Swell((on_t - centre).norm(), primitive.radius, centre, on_t, &result);
      break;
    }
  }
  return result;
}

}  // namespace

Proximity PrimitiveTriangleDistance(const Primitive& primitive,
                                    const Vec3& a,
                                    const Vec3& b,
                                    const Vec3& c) {
  return Distance(
      primitive, primitive.pose.inverse(), a, b, c, std::numeric_limits<double>::infinity());
}

MeshCollider::MeshCollider(const Mesh& mesh) {
  if (mesh.empty()) ThrowInvalid("mesh collider: the mesh has no triangles");
  const int n = static_cast<int>(mesh.num_triangles());
  std::vector<int> ids(n);
  std::vector<Vec3> centroids(n);
  normals_.resize(n);
  for (int t = 0; t < n; ++t) {
    const auto& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k)
      if (tri(k) < 0 || tri(k) >= static_cast<int>(mesh.num_vertices()))
        ThrowInvalid("mesh collider: triangle " + std::to_string(t) + " has vertex index " +
                     std::to_string(tri(k)) + " out of range");
    ids[t] = t;
    centroids[t] =
        (mesh.vertices[tri(0)] + mesh.vertices[tri(1)] + mesh.vertices[tri(2)]).cast<double>() /
        3.0;
    normals_[t] = mesh.TriangleNormal(static_cast<std::size_t>(t));
  }
  nodes_.reserve(2 * n / 4 + 2);
  Build(ids, centroids, 0, n);
  triangle_ids_ = std::move(ids);
  triangles_.resize(n);
  for (int s = 0; s < n; ++s) {
    const auto& tri = mesh.triangles[triangle_ids_[s]];
    triangles_[s] = {mesh.vertices[tri(0)].cast<double>(),
                     mesh.vertices[tri(1)].cast<double>(),
                     mesh.vertices[tri(2)].cast<double>()};
  }
  // Leaf boxes were built from centroids' triangles; recompute all boxes bottom-up from the
  // stored vertices (children follow their parent in nodes_, so a reverse sweep suffices).
  for (int i = static_cast<int>(nodes_.size()) - 1; i >= 0; --i) {
    Node& node = nodes_[i];
    node.box.setEmpty();
    if (node.count > 0) {
      for (int s = node.first; s < node.first + node.count; ++s) {
        node.box.extend(triangles_[s].a);
        node.box.extend(triangles_[s].b);
        node.box.extend(triangles_[s].c);
      }
    } else {
      node.box.extend(nodes_[i + 1].box);
      node.box.extend(nodes_[node.first].box);
    }
  }
}

int MeshCollider::Build(std::vector<int>& ids, std::vector<Vec3>& centroids, int begin, int end) {
  const int index = static_cast<int>(nodes_.size());
  nodes_.push_back({});
  if (end - begin <= 4) {
    nodes_[index].first = begin;
    nodes_[index].count = end - begin;
    return index;
  }
  Eigen::AlignedBox3d box;
  box.setEmpty();
  for (int i = begin; i < end; ++i) box.extend(centroids[ids[i]]);
  Eigen::Index axis = 0;
  box.sizes().maxCoeff(&axis);
  const int mid = (begin + end) / 2;
  std::nth_element(ids.begin() + begin, ids.begin() + mid, ids.begin() + end, [&](int x, int y) {
    return centroids[x](axis) < centroids[y](axis);
  });
  Build(ids, centroids, begin, mid);
  const int right = Build(ids, centroids, mid, end);
  nodes_[index].first = right;
  nodes_[index].count = 0;
  return index;
}

// Calls visit(proximity) for every triangle within `bound` of the primitive (bound is read
// afresh at each node and triangle, so a shrinking best prunes more); visit returns true to
// stop.
template <typename Visit>
void MeshCollider::Traverse(const Primitive& primitive, const double& bound, Visit&& visit) const {
  const Eigen::AlignedBox3d query = primitive.Bounds();
  const Eigen::Isometry3d to_box = primitive.pose.inverse();
  const NodeBound lower2(primitive, query);
  struct Entry {
    int node;
    double lower2;
  };
  std::array<Entry, 128> stack;
  int top = 0;
  stack[top++] = {0, lower2(nodes_[0].box, bound * bound)};
  while (top > 0) {
    const Entry entry = stack[--top];
    if (entry.lower2 > bound * bound) continue;
    const Node& node = nodes_[entry.node];
    if (node.count > 0) {
      for (int s = node.first; s < node.first + node.count; ++s) {
        const Triangle& t = triangles_[s];
        Eigen::AlignedBox3d tri_box(t.a);
        tri_box.extend(t.b);
        tri_box.extend(t.c);
        if (BoxBoxSquaredDistance(tri_box, query) > bound * bound) continue;
        Proximity r = Distance(primitive, to_box, t.a, t.b, t.c, bound);
        if (!(r.distance <= bound)) continue;
        r.triangle = triangle_ids_[s];
        if (visit(r)) return;
      }
      continue;
    }
    const int left = entry.node + 1, right = node.first;
    const double dl = lower2(nodes_[left].box, bound * bound);
    const double dr = lower2(nodes_[right].box, bound * bound);
    CAPGRASP_CHECK(top + 2 <= static_cast<int>(stack.size()), "BVH deeper than the stack");
    // Nearer child on top.
    if (dl <= dr) {
      stack[top++] = {right, dr};
      stack[top++] = {left, dl};
    } else {
      stack[top++] = {left, dl};
      stack[top++] = {right, dr};
    }
  }
}

Proximity MeshCollider::Closest(std::span<const Primitive> primitives, double max_distance) const {
  Proximity best;
  double bound = max_distance;
  for (std::size_t p = 0; p < primitives.size(); ++p) {
    bool done = false;
    Traverse(primitives[p], bound, [&](Proximity& r) {
      if (r.distance < bound || (!best.found() && r.distance <= bound)) {
        r.primitive = static_cast<int>(p);
        best = r;
        bound = r.distance;
        done = bound <= 0;
      }
      return done;
    });
    if (done) break;
  }
  if (!best.found()) best.distance = std::numeric_limits<double>::infinity();
  return best;
}

double MeshCollider::LowerBound(std::span<const Primitive> primitives, double max_distance) const {
  double best = max_distance;
  for (const Primitive& primitive : primitives) {
    const NodeBound lower2(primitive, primitive.Bounds());
    // Each node's bound is computed once, when pushed (nodes at or beyond the best so far
    // are skipped at pop whatever their exact bound, see NodeBound).
    struct Entry {
      int node;
      double lower2;
    };
    std::array<Entry, 128> stack;
    int top = 0;
    stack[top++] = {0, lower2(nodes_[0].box, best * best)};
    while (top > 0) {
      const Entry entry = stack[--top];
      const Node& node = nodes_[entry.node];
      const double d2 = entry.lower2;
      if (d2 >= best * best) continue;
      if (node.count > 0) {
        best = std::sqrt(d2);
        if (best <= 0) return 0;
        continue;
      }
      CAPGRASP_CHECK(top + 2 <= static_cast<int>(stack.size()), "BVH deeper than the stack");
      const int left = entry.node + 1;
      const double dl = lower2(nodes_[left].box, best * best);
      const double dr = lower2(nodes_[node.first].box, best * best);
      if (dl <= dr) {
        stack[top++] = {node.first, dr};
        stack[top++] = {left, dl};
      } else {
        stack[top++] = {left, dl};
        stack[top++] = {node.first, dr};
      }
    }
  }
  return best < max_distance ? best : std::numeric_limits<double>::infinity();
}

bool MeshCollider::Collides(std::span<const Primitive> primitives) const {
  return Closest(primitives, 0.0).found();
}

void MeshCollider::Within(std::span<const Primitive> primitives,
                          double tolerance,
                          std::vector<Proximity>* out) const {
  for (std::size_t p = 0; p < primitives.size(); ++p) {
    Traverse(primitives[p], tolerance, [&](Proximity& r) {
      r.primitive = static_cast<int>(p);
      out->push_back(r);
      return false;
    });
  }
}

Eigen::Vector3d MeshCollider::TriangleNormal(int t) const {
  CAPGRASP_CHECK(t >= 0 && t < static_cast<int>(normals_.size()), "triangle index out of range");
  return normals_[t];
}

}  // namespace capgrasp
