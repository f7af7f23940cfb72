// A cap distance beyond the paper's Jaccard (eq. 3), measured against it and never the default:
// word weights, each codeword counting w_j instead of 1 (IdfWeights: w_j = log(N / n_j) over N
// caps of which n_j hold word j, as text retrieval weighs terms; a word in every cap weighs 0,
// so saturated words stop deciding the ranking; a word in none weighs 0 too: it can match
// nothing, and a weight would only add the same amount to every model's denominator). With
// I = w(A n B) for a query cap A and a database cap B, D = 1 - I / (w(A) + w(B) - I): eq. 3
// when every word weighs 1. D(empty, empty) = 1 as in eq. 3. (Tversky's asymmetric ratio was
// measured here and lost: docs/results.md, "What we tried".) Values; thread-safe.
#pragma once

#include <span>
#include <utility>
#include <vector>

#include "capgrasp/features/bag.h"

namespace capgrasp {

struct CapDistanceOptions {
  std::vector<double> weights;  // per codeword, >= 0; empty: every word weighs 1
  bool IsJaccard() const { return weights.empty(); }
  // Throws Error(kInvalidInput) naming the bad field (weights of the wrong length or negative).
  void Validate(int num_bits) const;
};

// w_j = log(N / n_j) over the given caps (all of num_bits bits), 0 where n_j = 0; throws for
// no caps or caps of different sizes.
std::vector<double> IdfWeights(std::span<const Bag> caps);

// Weighted size w(A) (|A| without weights). Throws when the weights do not fit the bag.
double WeightedCount(const Bag& a, const CapDistanceOptions& options);

// D(query, cap) as above; query_weight / cap_weight are WeightedCount of each (precomputed by
// callers that compare one cap many times). Throws for bags of different sizes or weights that
// do not fit them.
double CapDistance(const Bag& query, const Bag& cap, const CapDistanceOptions& options);
double CapDistance(const Bag& query,
                   double query_weight,
                   const Bag& cap,
                   double cap_weight,
                   const CapDistanceOptions& options);

// A database of CapSets for the weighted distance: eq. 1 (a query cap) and eq. 2 (a query
// CapSet: min over pairs) for every model, in model order. By brute force over set bits: about
// 14 times the popcount CapIndex's time (bench/cap_search_bench.cc), an option for evaluation
// and small databases. Add throws for bad options or caps of another size than the first.
class WeightedCapIndex {
 public:
  explicit WeightedCapIndex(CapDistanceOptions options) : options_(std::move(options)) {}
  void Add(const CapSet& set);
  int size() const { return static_cast<int>(sets_.size()); }
  std::vector<double> DistancesTo(const Bag& query) const;
  std::vector<double> DistancesTo(const CapSet& query) const;

 private:
  CapDistanceOptions options_;
  std::vector<CapSet> sets_;
  std::vector<std::vector<double>> cap_weights_;
};

}  // namespace capgrasp
