// Exact nearest-neighbour queries over a fixed set of 3-D points (a k-d tree), the
// correspondence search of ICP and of the alignment measures (ADD-S, surface distance).
//
// Built once (median splits on the widest axis, leaves of up to 8 points, float coordinates for
// cache density; distances are returned in double). Immutable after construction: concurrent
// queries from any number of threads are safe. Ties between equidistant points go to either.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <span>
#include <vector>

namespace capgrasp::align {

class PointIndex {
 public:
  PointIndex() = default;
  // Throws Error(kInvalidInput) for no points or a non-finite point.
  explicit PointIndex(std::span<const Eigen::Vector3d> points);

  // Index (into the constructor's points) of the point nearest `query`, and its squared
  // distance; -1 when no point lies within sqrt(max_distance2).
  int Nearest(const Eigen::Vector3d& query, double* distance2 = nullptr,
              double max_distance2 = std::numeric_limits<double>::infinity()) const;

  std::size_t size() const { return ids_.size(); }

 private:
  struct Node {
    int axis = -1;     // -1: leaf holding points [begin, end)
    float split = 0;
    int left = 0, right = 0;  // children (inner) or [begin, end) (leaf)
  };
  int Build(int begin, int end);

  std::vector<Eigen::Vector3f> points_;  // in tree order
  std::vector<int> ids_;                 // tree order -> constructor index
  std::vector<Node> nodes_;
};

}  // namespace capgrasp::align
