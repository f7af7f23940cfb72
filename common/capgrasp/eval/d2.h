// The D2 shape distribution (Osada, Funkhouser, Chazelle & Dobkin, "Shape Distributions", 2002):
// the histogram of distances between random pairs of points on a model's surface, a sanity-check
// baseline for whole-model retrieval (the Princeton Shape Benchmark paper: NN 31.1%, first tier
// 15.8%, DCG 43.4% on its base test set).
//
// Sampling: `pairs` pairs of points; each point picks a triangle with probability proportional
// to its area (binary search in the cumulative areas) and a uniform point in it (the
// square-root barycentric rule). Random numbers: a SplitMix64 stream from `seed` (the same
// numbers on every platform), so a descriptor depends only on the mesh, its triangle order and
// the options. Distances are divided by their mean (scale invariance) and binned over
// [0, max_ratio) in `bins` equal bins (a distance at or beyond max_ratio times the mean goes to
// the last bin); the histogram is normalised to sum 1. Distance between two histograms: L1.
// Rotation and translation invariant by construction (only distances between points are used).
// Pure functions; thread-safe; deterministic.
#pragma once

#include <cstdint>
#include <vector>

#include "capgrasp/geometry/mesh.h"

namespace capgrasp::eval {

struct D2Options {
  // Point pairs sampled, >= 1000.
  int pairs = 1 << 18;
  // Histogram bins, >= 2.
  int bins = 64;
  // Upper end of the histogram in multiples of the mean distance, > 1.
  double max_ratio = 3.0;
  // Seed of the random stream.
  std::uint64_t seed = 1;

  // Throws Error(kInvalidInput) naming the bad field.
  void Validate() const;
};

// The normalised histogram (bins values summing to 1). Throws Error(kInvalidInput) for a mesh
// without any triangle of positive area or with non-finite vertices.
std::vector<double> D2Descriptor(const Mesh& mesh, const D2Options& options = {});

// Sum of absolute differences; throws Error(kInvalidInput) for different lengths.
double L1Distance(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace capgrasp::eval
