#include "capgrasp/align/point_index.h"

#include <algorithm>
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
    if (!points[i].allFinite()) ThrowInvalid("point index: point " + std::to_string(i) + " is not finite");
    points_.push_back(points[i].cast<float>());
  }
  ids_.resize(points.size());
  std::iota(ids_.begin(), ids_.end(), 0);
  nodes_.reserve(2 * points.size() / kLeafSize + 2);
  Build(0, static_cast<int>(points.size()));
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
  std::nth_element(order.begin(), order.begin() + (mid - begin), order.end(),
                   [&](int a, int b) { return points_[a][axis] < points_[b][axis]; });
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

int PointIndex::Nearest(const Eigen::Vector3d& query, double* distance2, double max_distance2) const {
  const Eigen::Vector3f q = query.cast<float>();
  float best = static_cast<float>(std::min(max_distance2, 3.0e38));
  int best_i = -1;
  // Explicit stack of (node, lower bound on the squared distance to its region along one axis).
  struct Item { int node; float bound; };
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
        if (d < best) best = d, best_i = i;
      }
      continue;
    }
    const float diff = q[n.axis] - n.split;
    const int near = diff < 0 ? n.left : n.right;
    const int far = diff < 0 ? n.right : n.left;
    stack[top++] = {far, diff * diff};
    stack[top++] = {near, 0.f};
  }
  if (best_i < 0) return -1;
  // Recompute in double for the caller.
  if (distance2) *distance2 = (points_[best_i].cast<double>() - query).squaredNorm();
  return ids_[best_i];
}

}  // namespace capgrasp::align
