#include "capgrasp/align/point_index.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "capgrasp/util/error.h"

namespace capgrasp::align {
namespace {
constexpr int kLeafSize = 8;
}  // namespace

PointIndex::PointIndex(std::span<const Eigen::Vector3d> points) {
  if (points.empty()) ThrowInvalid("point index: no points");
  points_.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite())
      ThrowInvalid("point index: point " + std::to_string(i) + " is not finite");
    points_.push_back(points[i].cast<float>());
  }
  ids_.resize(points.size());
  std::iota(ids_.begin(), ids_.end(), 0);
  nodes_.reserve(2 * points.size() / kLeafSize + 2);
  Build(0, static_cast<int>(points.size()));
  tree_of_.resize(ids_.size());
  for (std::size_t t = 0; t < ids_.size(); ++t) tree_of_[ids_[t]] = static_cast<int>(t);
}

int PointIndex::Build(int begin, int end) {
  const int node = static_cast<int>(nodes_.size());
  nodes_.push_back({});
  if (end - begin <= kLeafSize) {
    nodes_[node] = {-1, 0, begin, end};
    return node;
  }
  Eigen::Vector3f lo = points_[begin], hi = points_[begin];
  for (int i = begin + 1; i < end; ++i) {
    lo = lo.cwiseMin(points_[i]);
    hi = hi.cwiseMax(points_[i]);
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  const int mid = (begin + end) / 2;
  // Sort a permutation so points_ and ids_ move together.
  std::vector<int> order(end - begin);
  std::iota(order.begin(), order.end(), begin);
  std::nth_element(order.begin(), order.begin() + (mid - begin), order.end(), [&](int a, int b) {
    return points_[a][axis] < points_[b][axis];
  });
  std::vector<Eigen::Vector3f> p(order.size());
  std::vector<int> id(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) p[k] = points_[order[k]], id[k] = ids_[order[k]];
  std::copy(p.begin(), p.end(), points_.begin() + begin);
  std::copy(id.begin(), id.end(), ids_.begin() + begin);
  const float split = points_[mid][axis];
  const int left = Build(begin, mid);
  const int right = Build(mid, end);
  nodes_[node] = {axis, split, left, right};
  return node;
}

PointIndex::PointIndex(std::span<const Eigen::Vector3d> points, int grid_cells, double margin)
    : PointIndex(points) {
  if (grid_cells < 1)
    ThrowInvalid("point index: grid_cells " + std::to_string(grid_cells) + " < 1");
  if (!(margin >= 0)) ThrowInvalid("point index: negative seed-grid margin");
  BuildSeeds(grid_cells, margin);
}

PointIndex::PointIndex(std::span<const Eigen::Vector3d> points,
                       std::span<const Eigen::Vector3d> normals,
                       int grid_cells,
                       double margin)
    : PointIndex(points) {
  if (grid_cells < 0)
    ThrowInvalid("point index: grid_cells " + std::to_string(grid_cells) + " < 0");
  if (!(margin >= 0)) ThrowInvalid("point index: negative seed-grid margin");
  if (grid_cells > 0) BuildSeeds(grid_cells, margin);
  if (normals.size() != points.size())
    ThrowInvalid("point index: " + std::to_string(normals.size()) + " normals for " +
                 std::to_string(points.size()) + " points");
  normals_.resize(points.size());
  for (std::size_t t = 0; t < ids_.size(); ++t) {
    const Eigen::Vector3d& n = normals[ids_[t]];
    if (!n.allFinite())
      ThrowInvalid("point index: normal " + std::to_string(ids_[t]) + " is not finite");
    normals_[t] = n.cast<float>();
  }
}

void PointIndex::BuildSeeds(int grid_cells, double margin) {
  Eigen::Vector3f lo = points_[0], hi = points_[0];
  for (const auto& p : points_) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  lo.array() -= static_cast<float>(margin);
  hi.array() += static_cast<float>(margin);
  const float cell = std::max((hi - lo).maxCoeff() / grid_cells, 1e-9f);
  grid_origin_ = lo;
  grid_inv_cell_ = 1 / cell;
  for (int a = 0; a < 3; ++a)
    grid_dims_[a] = std::max(1, static_cast<int>(std::ceil((hi[a] - lo[a]) / cell)));
  const Eigen::Vector3i n = grid_dims_;
  auto centre = [&](int x, int y, int z) {
    return Eigen::Vector3f(lo + cell * Eigen::Vector3f(x + 0.5f, y + 0.5f, z + 0.5f));
  };
  auto at = [&](int x, int y, int z) {
    return (static_cast<std::size_t>(z) * n.y() + y) * n.x() + x;
  };
  seeds_.assign(static_cast<std::size_t>(n.prod()), -1);
  std::vector<float> dist(seeds_.size(), std::numeric_limits<float>::infinity());
  for (int i = 0; i < static_cast<int>(points_.size()); ++i) {
    const Eigen::Vector3f f = (points_[i] - lo) * grid_inv_cell_;
    const int x = std::min(static_cast<int>(f.x()), n.x() - 1),
              y = std::min(static_cast<int>(f.y()), n.y() - 1),
              z = std::min(static_cast<int>(f.z()), n.z() - 1);
    const float d = (points_[i] - centre(x, y, z)).squaredNorm();
    if (d < dist[at(x, y, z)]) dist[at(x, y, z)] = d, seeds_[at(x, y, z)] = i;
  }
  // Vector propagation (a forward and a backward sweep over the 26-neighbourhood): every cell
  // takes the nearest of its neighbours' seeds. Not always the exact nearest, which is fine:
  // Nearest only needs a bound, and Seed is documented as approximate.
  auto relax = [&](int x, int y, int z, int dx, int dy, int dz) {
    const int u = x + dx, v = y + dy, w = z + dz;
    if (u < 0 || v < 0 || w < 0 || u >= n.x() || v >= n.y() || w >= n.z()) return;
    const int s = seeds_[at(u, v, w)];
    if (s < 0) return;
    const float d = (points_[s] - centre(x, y, z)).squaredNorm();
    if (d < dist[at(x, y, z)]) dist[at(x, y, z)] = d, seeds_[at(x, y, z)] = s;
  };
  for (int pass = 0; pass < 2; ++pass) {
    const int sign = pass == 0 ? -1 : 1;  // each sweep reads the neighbours it has already visited
    for (int k = 0; k < n.prod(); ++k) {
      const int kk = pass == 0 ? k : n.prod() - 1 - k;
      const int x = kk % n.x(), y = kk / n.x() % n.y(), z = kk / (n.x() * n.y());
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const long order = (static_cast<long>(dz) * n.y() + dy) * n.x() + dx;  // raster offset
            if (order * sign < 0 || order == 0) continue;
            relax(x, y, z, dx, dy, dz);
          }
    }
  }
  for (int& s : seeds_)
    if (s < 0) s = 0;  // only when there are no points, which the constructor rules out
}

int PointIndex::SeedOf(const Eigen::Vector3f& q) const {
  Eigen::Vector3i c;
  for (int a = 0; a < 3; ++a) {
    const float f =
        (q[a] - grid_origin_[a]) * grid_inv_cell_;  // clamped as float: no overflow, NaN to 0
    c[a] = f >= 0 ? static_cast<int>(std::min(f, static_cast<float>(grid_dims_[a] - 1))) : 0;
  }
  return seeds_[(static_cast<std::size_t>(c.z()) * grid_dims_.y() + c.y()) * grid_dims_.x() +
                c.x()];
}

int PointIndex::Seed(const Eigen::Vector3d& query, double* distance2) const {
  if (seeds_.empty()) return Nearest(query, distance2);
  const int i = SeedOf(query.cast<float>());
  if (distance2) *distance2 = (points_[i].cast<double>() - query).squaredNorm();
  return ids_[i];
}

template <typename Accept>
int PointIndex::Search(const Eigen::Vector3f& q, int best_i, float best, Accept accept) const {
  // Explicit stack of (node, lower bound on the squared distance to its region along one axis).
  struct Item {
    int node;
    float bound;
  };
  Item stack[128];
  int top = 0;
  stack[top++] = {0, 0.f};
  while (top > 0) {
    const Item it = stack[--top];
    if (it.bound >= best) continue;
    const Node& n = nodes_[it.node];
    if (n.axis < 0) {
      for (int i = n.left; i < n.right; ++i) {
        const float d = (points_[i] - q).squaredNorm();
        if (d < best && accept(i)) best = d, best_i = i;
      }
      continue;
    }
    const float diff = q[n.axis] - n.split;
    const int near = diff < 0 ? n.left : n.right;
    const int far = diff < 0 ? n.right : n.left;
    stack[top++] = {far, diff * diff};
    stack[top++] = {near, 0.f};
  }
  return best_i;
}

int PointIndex::NearestFrom(const Eigen::Vector3f& q, int best_i, float best) const {
  return Search(q, best_i, best, [](int) { return true; });
}

int PointIndex::NearestFacing(const Eigen::Vector3d& query,
                              const Eigen::Vector3d& normal,
                              double min_dot,
                              double max_distance2,
                              double* distance2) const {
  if (normals_.empty()) ThrowInvalid("point index: NearestFacing on an index without normals");
  const Eigen::Vector3f nq = normal.cast<float>();
  const float lo = static_cast<float>(min_dot);
  const int best_i = Search(
      query.cast<float>(), -1, static_cast<float>(std::min(max_distance2, 3.0e38)), [&](int i) {
        return normals_[i].dot(nq) >= lo;
      });
  if (best_i < 0) return -1;
  if (distance2) *distance2 = (points_[best_i].cast<double>() - query).squaredNorm();
  return ids_[best_i];
}

int PointIndex::Nearest(const Eigen::Vector3d& query,
                        double* distance2,
                        double max_distance2,
                        int hint) const {
  const Eigen::Vector3f q = query.cast<float>();
  float best = static_cast<float>(std::min(max_distance2, 3.0e38));
  int best_i = -1;
  if (hint >= 0 && hint < static_cast<int>(tree_of_.size())) {
    const int h = tree_of_[hint];
    if (const float d = (points_[h] - q).squaredNorm(); d < best) best = d, best_i = h;
  }
  if (!seeds_.empty()) {
    const int seed = SeedOf(q);
    if (const float d = (points_[seed] - q).squaredNorm(); d < best) best = d, best_i = seed;
  }
  best_i = NearestFrom(q, best_i, best);
  if (best_i < 0) return -1;
  // Recompute in double for the caller.
  if (distance2) *distance2 = (points_[best_i].cast<double>() - query).squaredNorm();
  return ids_[best_i];
}

}  // namespace capgrasp::align
