#include "capgrasp/plan/point_grid.h"

#include "capgrasp/util/error.h"

namespace capgrasp::plan {

PointGrid::PointGrid(std::span<const Eigen::Vector3d> points, int cells_on_longest_side) {
  if (cells_on_longest_side < 1) ThrowInvalid("point grid: cells_on_longest_side must be >= 1");
  if (points.empty()) return;
  Eigen::AlignedBox3d bounds;
  for (const Eigen::Vector3d& p : points) bounds.extend(p);
  const double cell = std::max(bounds.sizes().maxCoeff() / cells_on_longest_side, 1e-9);
  origin_ = bounds.min();
  inv_cell_ = 1 / cell;
  for (int a = 0; a < 3; ++a)
    dims_[a] = std::max(1,
                        std::min(cells_on_longest_side,
                                 static_cast<int>(std::ceil(bounds.sizes()[a] * inv_cell_))));
  auto cell_of = [&](const Eigen::Vector3d& p) {
    std::size_t c = 0;
    for (int a = 2; a >= 0; --a) {
      const int k = std::clamp(static_cast<int>((p[a] - origin_[a]) * inv_cell_), 0, dims_[a] - 1);
      c = c * static_cast<std::size_t>(dims_[a]) + static_cast<std::size_t>(k);
    }
    return c;
  };
  // A counting sort by cell.
  const std::size_t cells = static_cast<std::size_t>(dims_.x()) * dims_.y() * dims_.z();
  start_.assign(cells + 1, 0);
  std::vector<std::size_t> of(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) ++start_[(of[i] = cell_of(points[i])) + 1];
  for (std::size_t c = 0; c < cells; ++c) start_[c + 1] += start_[c];
  order_.resize(points.size());
  std::vector<int> next(start_.begin(), start_.end() - 1);
  for (std::size_t i = 0; i < points.size(); ++i) order_[next[of[i]]++] = static_cast<int>(i);
}

}  // namespace capgrasp::plan
