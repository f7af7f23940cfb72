// Exact nearest-neighbour queries over a fixed set of 3-D points (a k-d tree), the
// correspondence search of ICP and of the alignment measures (ADD-S, surface distance).
//
// Built once (median splits on the widest axis, leaves of up to 8 points, float coordinates for
// cache density; distances are returned in double). Optionally a seed grid: for each cell of a
// regular grid over the points' box (grown by a margin) the point nearest its centre. A query
// starts from the seed of its cell (clamped into the grid) as the bound to beat, so the search
// stays exact but prunes nearly the whole tree at once; a caller's hint (the previous match)
// tightens that bound further. ICP spends most of its time here.
// Immutable after construction: concurrent queries from any number of threads are safe. Ties
// between equidistant points go to either.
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
  // With a seed grid of at most `grid_cells` cells along the longest side of the box, grown by
  // `margin` (metres) on every side. Throws as above, or for grid_cells < 1 or margin < 0.
  PointIndex(std::span<const Eigen::Vector3d> points, int grid_cells, double margin);
  // With each point's unit normal as well (same order), for NearestFacing; grid_cells 0: no
  // seed grid. Throws as above, or when the counts differ or a normal is not finite.
  PointIndex(std::span<const Eigen::Vector3d> points,
             std::span<const Eigen::Vector3d> normals,
             int grid_cells,
             double margin);

  // Index (into the constructor's points) of the point nearest `query`, and its squared
  // distance; -1 when no point lies within sqrt(max_distance2). `hint` (a constructor index, or
  // -1): a point likely near, e.g. the previous ICP iteration's match; its distance is the bound
  // to beat, which makes the search faster, not different.
  int Nearest(const Eigen::Vector3d& query,
              double* distance2 = nullptr,
              double max_distance2 = std::numeric_limits<double>::infinity(),
              int hint = -1) const;

  // The nearest point whose normal n satisfies n . normal >= min_dot, within
  // sqrt(max_distance2); -1 when none. Exact; it visits more of the tree the farther the
  // nearest such point lies, so callers bound max_distance2. Throws Error(kInvalidInput) when
  // the index holds no normals.
  int NearestFacing(const Eigen::Vector3d& query,
                    const Eigen::Vector3d& normal,
                    double min_dot,
                    double max_distance2,
                    double* distance2 = nullptr) const;
  bool has_normals() const { return !normals_.empty(); }

  // Approximate and O(1): the seed of the query's cell (the point nearest the cell centre; the
  // query is clamped into the grid), its squared distance to `query`; Nearest without a grid.
  int Seed(const Eigen::Vector3d& query, double* distance2 = nullptr) const;
  bool has_seed_grid() const { return !seeds_.empty(); }

  std::size_t size() const { return ids_.size(); }

 private:
  struct Node {
    int axis = -1;  // -1: leaf holding points [begin, end)
    float split = 0;
    int left = 0, right = 0;  // children (inner) or [begin, end) (leaf)
  };
  int Build(int begin, int end);
  void BuildSeeds(int grid_cells, double margin);
  int SeedOf(const Eigen::Vector3f& q) const;                               // tree order
  int NearestFrom(const Eigen::Vector3f& q, int best_i, float best) const;  // tree order in and out
  // The nearest point (tree order) closer than sqrt(best) that `accept(tree index)` takes.
  template <typename Accept>
  int Search(const Eigen::Vector3f& q, int best_i, float best, Accept accept) const;

  std::vector<Eigen::Vector3f> points_;   // in tree order
  std::vector<Eigen::Vector3f> normals_;  // in tree order; empty without normals
  std::vector<int> ids_;                  // tree order -> constructor index
  std::vector<int> tree_of_;              // constructor index -> tree order
  std::vector<Node> nodes_;
  // Seed grid (empty without one): tree-order index of the point nearest each cell centre.
  std::vector<int> seeds_;
  Eigen::Vector3f grid_origin_ = Eigen::Vector3f::Zero();
  float grid_inv_cell_ = 0;
  Eigen::Vector3i grid_dims_ = Eigen::Vector3i::Zero();
};

}  // namespace capgrasp::align
