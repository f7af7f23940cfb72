// Exact nearest-neighbour kernels in squared Euclidean distance over row-major float matrices:
// the k nearest rows of every row (self excluded), and the nearest centre of every query.
//
// Distances are ||q||^2 + ||p||^2 - 2 q.p with the dot products from a blocked, register-tiled
// kernel (AVX2+FMA when the CPU has it, chosen at run time; a portable kernel otherwise; the
// library is built for baseline x86-64). For integer-valued inputs with 128 x 255^2 < 2^24
// (SIFT descriptors as uint8) every sum is an exact integer in float, so distances and
// rankings are exact; for other data NearestCentres rescores near-ties in double so its
// answer is the exact nearest (ties to the lower index), and KNearest ranks by float
// distances (rounding only). KNearest on such non-negative integer rows uses an int16 AVX-512
// VNNI kernel when the CPU has one (about 4x the float kernel; the same exact distances, so
// the same lists).
// Cost: KNearest is O(n^2 d) multiply-adds plus O(n k) memory (234,000 x 128-D uint8 values,
// k = 500: see bench/codebook_bench.cc); NearestCentres is O(n m d). Both parallel over blocks
// of rows; results do not depend on the number of jobs. All functions are pure and thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace capgrasp {

class Progress;

// An owning row-major float matrix.
struct FloatRows {
  std::size_t rows = 0;
  int cols = 0;
  std::vector<float> data;  // rows x cols

  FloatRows() = default;
  FloatRows(std::size_t r, int c) : rows(r), cols(c), data(r * static_cast<std::size_t>(c), 0.f) {}
  const float* row(std::size_t i) const { return data.data() + i * static_cast<std::size_t>(cols); }
  float* row(std::size_t i) { return data.data() + i * static_cast<std::size_t>(cols); }
  // uint8 rows (N x cols, row-major) widened to float.
  static FloatRows FromBytes(std::span<const std::uint8_t> bytes, int cols);
};

// k nearest neighbours of each row, row-major n x k, each row sorted by (distance, index).
struct KnnLists {
  std::size_t n = 0;
  int k = 0;                         // min(requested k, n - 1)
  std::vector<std::uint32_t> index;  // n x k neighbour indices (never the row itself)
  std::vector<float> dist2;          // n x k squared distances
};

// Exact k nearest neighbours (brute force). k >= 1. Throws Error(kInvalidInput) for k < 1,
// more than 2^32 - 1 rows or non-finite values. `progress` (optional) advances once per row.
KnnLists KNearest(const FloatRows& points, int k, int jobs, Progress* progress = nullptr);

// For every query, the index of its nearest centre (ties to the lower index) and the squared
// distance (computed in double from the rows). Requires centres.rows >= 1 and equal cols.
void NearestCentres(const FloatRows& queries,
                    const FloatRows& centres,
                    int jobs,
                    std::vector<int>* index,
                    std::vector<double>* dist2);

// Centres packed once for repeated NearestCentres calls (a codebook used by many views).
// Immutable after construction: concurrent const calls are safe.
class PackedCentres {
 public:
  explicit PackedCentres(FloatRows centres);
  const FloatRows& centres() const { return centres_; }
  // As NearestCentres(queries, centres(), ...) on the calling thread plus `jobs` - 1 others.
  void Nearest(const FloatRows& queries,
               int jobs,
               std::vector<int>* index,
               std::vector<double>* dist2) const;

 private:
  FloatRows centres_;
  std::vector<float> panels_;  // see nearest.cc: 16-row panels, column-interleaved
  std::vector<float> norms_;
};

}  // namespace capgrasp
