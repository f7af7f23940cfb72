#include "capgrasp/features/weighted_distance.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp {

void CapDistanceOptions::Validate(int num_bits) const {
  if (!weights.empty() && static_cast<int>(weights.size()) != num_bits)
    throw Error(ErrorKind::kInvalidInput,
                "cap distance: " + std::to_string(weights.size()) + " word weights for bags of " +
                    std::to_string(num_bits) + " bits");
  for (std::size_t j = 0; j < weights.size(); ++j)
    if (!(weights[j] >= 0 && std::isfinite(weights[j])))
      throw Error(
          ErrorKind::kInvalidInput,
          "cap distance: weight of word " + std::to_string(j) + " is not a finite value >= 0");
}

std::vector<double> IdfWeights(std::span<const Bag> caps) {
  const std::vector<int> n = WordCounts(caps, "IdfWeights");  // throws for no caps, mixed sizes
  std::vector<double> out(n.size(), 0.0);
  const double total = static_cast<double>(caps.size());
  for (std::size_t j = 0; j < n.size(); ++j)
    if (n[j] > 0) out[j] = std::log(total / n[j]);
  return out;
}

namespace {

void CheckFits(const Bag& a, const std::vector<double>& weights) {
  if (!weights.empty() && static_cast<int>(weights.size()) != a.num_bits())
    throw Error(ErrorKind::kInvalidInput,
                "cap distance: " + std::to_string(weights.size()) + " word weights for a bag of " +
                    std::to_string(a.num_bits()) + " bits");
}

// w(A n B), or |A n B| without weights. Callers check the sizes.
double WeightedIntersection(const Bag& a, const Bag& b, const std::vector<double>& weights) {
  if (weights.empty()) return IntersectionCount(a, b);
  const auto& x = a.words();
  const auto& y = b.words();
  double sum = 0;
  for (std::size_t k = 0; k < x.size(); ++k)
    for (std::uint64_t m = x[k] & y[k]; m; m &= m - 1)
      sum += weights[k * 64 + static_cast<std::size_t>(std::countr_zero(m))];
  return sum;
}

}  // namespace

double WeightedCount(const Bag& a, const CapDistanceOptions& options) {
  CheckFits(a, options.weights);
  if (options.weights.empty()) return a.Count();
  return WeightedIntersection(a, a, options.weights);
}

double CapDistance(const Bag& query,
                   double query_weight,
                   const Bag& cap,
                   double cap_weight,
                   const CapDistanceOptions& options) {
  if (query.num_bits() != cap.num_bits())
    throw Error(ErrorKind::kInvalidInput,
                "cap distance: bags of " + std::to_string(query.num_bits()) + " and " +
                    std::to_string(cap.num_bits()) + " bits");
  CheckFits(query, options.weights);
  const double i = WeightedIntersection(query, cap, options.weights);
  // |A u B| as the sum of its three parts (the order of the additions fixes the rounding the
  // release's neighbour stage has always had).
  const double denominator = i + (query_weight - i) + (cap_weight - i);
  // Empty bags (or only zero-weight words on both sides): no evidence of similarity.
  if (!(denominator > 0)) return 1.0;
  return std::clamp(1.0 - i / denominator, 0.0, 1.0);
}

double CapDistance(const Bag& query, const Bag& cap, const CapDistanceOptions& options) {
  return CapDistance(
      query, WeightedCount(query, options), cap, WeightedCount(cap, options), options);
}

void WeightedCapIndex::Add(const CapSet& set) {
  if (set.caps.empty())
    throw Error(ErrorKind::kInvalidInput, "WeightedCapIndex: a CapSet without caps");
  if (sets_.empty()) options_.Validate(set.caps.front().num_bits());
  const int bits =
      sets_.empty() ? set.caps.front().num_bits() : sets_.front().caps.front().num_bits();
  std::vector<double> w;
  for (const Bag& c : set.caps) {
    if (c.num_bits() != bits)
      throw Error(ErrorKind::kInvalidInput,
                  "WeightedCapIndex: a cap of " + std::to_string(c.num_bits()) +
                      " bits in an index of " + std::to_string(bits));
    w.push_back(WeightedCount(c, options_));
  }
  sets_.push_back(set);
  cap_weights_.push_back(std::move(w));
}

std::vector<double> WeightedCapIndex::DistancesTo(const Bag& query) const {
  const double qw = WeightedCount(query, options_);
  std::vector<double> out(sets_.size(), 1.0);
  for (std::size_t m = 0; m < sets_.size(); ++m)
    for (std::size_t c = 0; c < sets_[m].caps.size(); ++c)
      out[m] =
          std::min(out[m], CapDistance(query, qw, sets_[m].caps[c], cap_weights_[m][c], options_));
  return out;
}

std::vector<double> WeightedCapIndex::DistancesTo(const CapSet& query) const {
  std::vector<double> qw;
  for (const Bag& c : query.caps) qw.push_back(WeightedCount(c, options_));
  std::vector<double> out(sets_.size(), 1.0);
  for (std::size_t m = 0; m < sets_.size(); ++m)
    for (std::size_t q = 0; q < query.caps.size(); ++q)
      for (std::size_t c = 0; c < sets_[m].caps.size(); ++c)
        out[m] = std::min(
            out[m],
            CapDistance(query.caps[q], qw[q], sets_[m].caps[c], cap_weights_[m][c], options_));
  return out;
}

}  // namespace capgrasp
