// Scan points bucketed on a uniform grid over their own bounding box, so a query for the points
// in an axis-aligned box visits only the cells it overlaps: the scan check and the seating test
// each hand link against the few points near it rather than every scan point. The points may be
// given in any frame (the seating uses one aligned with the approach, where a link's sweep is a
// thin box). A query passes every point of the overlapped cells, a superset of those in the
// box: callers test each point exactly.
// Immutable after construction: concurrent queries are safe.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

namespace capgrasp::plan {

class PointGrid {
 public:
  // At most `cells_on_longest_side` cells along the box's longest side (>= 1).
  PointGrid(std::span<const Eigen::Vector3d> points, int cells_on_longest_side);

  // f(i) for the index i (into the constructor's points) of every point in a cell that `box`
  // overlaps.
  template <typename F>
  void ForEachNear(const Eigen::AlignedBox3d& box, F&& f) const {
    if (order_.empty() || box.isEmpty()) return;
    Eigen::Vector3i lo, hi;
    for (int a = 0; a < 3; ++a) {
      const double l = (box.min()[a] - origin_[a]) * inv_cell_;
      const double h = (box.max()[a] - origin_[a]) * inv_cell_;
      if (!(h >= 0) || !(l < dims_[a])) return;  // beside the grid (or NaN)
      lo[a] = l <= 0 ? 0 : static_cast<int>(l);
      hi[a] = std::min(dims_[a] - 1, static_cast<int>(h));
    }
    for (int z = lo.z(); z <= hi.z(); ++z)
      for (int y = lo.y(); y <= hi.y(); ++y) {
        const std::size_t row = (static_cast<std::size_t>(z) * dims_.y() + y) * dims_.x();
        for (int i = start_[row + lo.x()]; i < start_[row + hi.x() + 1]; ++i) f(order_[i]);
      }
  }

 private:
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double inv_cell_ = 0;
  Eigen::Vector3i dims_ = Eigen::Vector3i::Ones();
  std::vector<int> start_;  // per cell (raster order) its first entry in order_, then the end
  std::vector<int> order_;  // point indices by cell
};

}  // namespace capgrasp::plan
