#include "capgrasp/geometry/stats.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

// Closed = every directed edge appears once and its reverse once (a consistently oriented
// 2-manifold without boundary).
bool IsClosed(const Mesh& mesh) {
  std::unordered_map<std::uint64_t, int> directed;
  directed.reserve(mesh.triangles.size() * 3);
  auto key = [](int a, int b) {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) |
           static_cast<std::uint32_t>(b);
  };
  for (const auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      if (++directed[key(t[k], t[(k + 1) % 3])] > 1) return false;
    }
  }
  for (const auto& [k, count] : directed) {
    const int a = static_cast<int>(k >> 32), b = static_cast<int>(k & 0xffffffffu);
    auto it = directed.find(key(b, a));
    if (it == directed.end() || it->second != 1) return false;
  }
  return true;
}

}  // namespace

// Ritter's sphere, then passes that pull the centre toward the farthest point while that
// shrinks the radius: within a few percent of the minimal sphere on typical meshes.
void BoundingSphere(const std::vector<Eigen::Vector3d>& pts, Eigen::Vector3d& c, double& r) {
  if (pts.empty()) ThrowInvalid("bounding sphere of no points");
  auto farthest = [&](const Eigen::Vector3d& from) {
    std::size_t best = 0;
    double bd = -1;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const double d = (pts[i] - from).squaredNorm();
      if (d > bd) bd = d, best = i;
    }
    return best;
  };
  const std::size_t a = farthest(pts[0]);
  const std::size_t b = farthest(pts[a]);
  c = (pts[a] + pts[b]) / 2;
  r = (pts[a] - pts[b]).norm() / 2;
  for (const auto& p : pts) {
    const double d = (p - c).norm();
    if (d > r) {
      const double nr = (r + d) / 2;
      c += (d - r) / 2 * (p - c) / d;
      r = nr;
    }
  }
  // Shrink: step the centre toward the farthest point with decreasing steps (Badoiu-Clarkson).
  Eigen::Vector3d best_c = c;
  double best_r = r;
  Eigen::Vector3d cc = c;
  for (int it = 1; it <= 200; ++it) {
    const std::size_t f = farthest(cc);
    const double rr = (pts[f] - cc).norm();
    if (rr < best_r) best_r = rr, best_c = cc;
    cc += (pts[f] - cc) / (it + 1.0);
  }
  c = best_c;
  r = best_r;
  for (const auto& p : pts) r = std::max(r, (p - c).norm());  // guarantee containment
}

int OutwardNormalSign(const Mesh& mesh) {
  if (mesh.empty() || !IsClosed(mesh)) return 0;
  Eigen::Vector3d lo = mesh.vertices[0].cast<double>(), hi = lo;
  for (const auto& v : mesh.vertices) {
    lo = lo.cwiseMin(v.cast<double>());
    hi = hi.cwiseMax(v.cast<double>());
  }
  const Eigen::Vector3d ref = (lo + hi) / 2;
  // Each connected part's signed volume: parts wound both ways leave no sign to trust.
  std::vector<int> parent(mesh.vertices.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<int>(i);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& t : mesh.triangles) {
    parent[find(t[1])] = find(t[0]);
    parent[find(t[2])] = find(t[0]);
  }
  std::unordered_map<int, std::pair<double, double>> parts;  // root -> (6 V, scale)
  for (const auto& t : mesh.triangles) {
    const double v6 = (mesh.vertices[t[0]].cast<double>() - ref)
                          .dot((mesh.vertices[t[1]].cast<double>() - ref)
                                   .cross(mesh.vertices[t[2]].cast<double>() - ref));
    auto& [volume6, scale] = parts[find(t[0])];
    volume6 += v6;
    scale += std::abs(v6);
  }
  int sign = 0;
  for (const auto& [root, part] : parts) {
    if (!(std::abs(part.first) > 1e-9 * part.second)) return 0;
    const int s = part.first > 0 ? 1 : -1;
    if (sign != 0 && s != sign) return 0;
    sign = s;
  }
  return sign;
}

MeshStats ComputeMeshStats(const Mesh& mesh) {
  MeshStats s;
  s.num_vertices = mesh.num_vertices();
  s.num_triangles = mesh.num_triangles();
  if (mesh.empty()) return s;

  std::vector<Eigen::Vector3d> pts(mesh.vertices.size());
  for (std::size_t i = 0; i < pts.size(); ++i) pts[i] = mesh.vertices[i].cast<double>();
  s.aabb_min = s.aabb_max = pts[0];
  for (const auto& p : pts) {
    s.aabb_min = s.aabb_min.cwiseMin(p);
    s.aabb_max = s.aabb_max.cwiseMax(p);
  }
  // Integrals relative to the box centre, for precision with far-from-origin meshes.
  const Eigen::Vector3d ref = (s.aabb_min + s.aabb_max) / 2;

  double area = 0, volume6 = 0;
  Eigen::Vector3d surface_moment = Eigen::Vector3d::Zero();
  Eigen::Vector3d volume_moment = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();  // area-weighted E[x x^T] over the surface
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = pts[t[0]] - ref, b = pts[t[1]] - ref, c = pts[t[2]] - ref;
    const double ar = 0.5 * (b - a).cross(c - a).norm();
    const Eigen::Vector3d sum = a + b + c;
    area += ar;
    surface_moment += ar * sum / 3;
    second += ar / 12 *
              (a * a.transpose() + b * b.transpose() + c * c.transpose() + sum * sum.transpose());
    const double v6 = a.dot(b.cross(c));  // 6 x signed volume of tetra (0, a, b, c)
    volume6 += v6;
    volume_moment += v6 * sum / 4;
  }
  s.surface_area_m2 = area;
  s.closed = IsClosed(mesh);
  s.volume_m3 = std::abs(volume6) / 6;
  if (s.closed && std::abs(volume6) > 1e-18) {
    s.center_of_mass = ref + volume_moment / volume6;
    s.solid_center_of_mass = true;
  } else {
    s.center_of_mass = ref + surface_moment / area;
  }

  // Principal axes of the surface distribution.
  const Eigen::Vector3d mean = surface_moment / area;
  const Eigen::Matrix3d cov = second / area - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Matrix3d axes;
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d axis = eig.eigenvectors().col(2 - k);  // largest variance first
    Eigen::Index i;
    axis.cwiseAbs().maxCoeff(&i);
    if (axis[i] < 0) axis = -axis;  // deterministic sign
    axes.col(k) = axis;
  }
  if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& p : pts) {
    const Eigen::Vector3d q = axes.transpose() * p;
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  s.obb.axes = axes;
  s.obb.size = hi - lo;
  s.obb.center = axes * ((lo + hi) / 2);

  BoundingSphere(pts, s.sphere_center, s.sphere_radius_m);
  for (const auto& p : pts)
    s.max_vertex_distance_m = std::max(s.max_vertex_distance_m, (p - s.center_of_mass).norm());
  return s;
}

}  // namespace capgrasp
