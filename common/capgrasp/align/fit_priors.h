// Hub correction of verified rankings. Some models fit many partial scans fairly well (a
// roundish head fits vases and pots; a ship's long hull fits swords and jets): they win the
// verified first place for scans of other classes. A model's prior is its mean verified score
// (Rerank's score: fit plus the weighted bag distance) over scans of other models; subtracting
// a share of it from the model's score takes away the edge it has on every scan.
//
// FitPriors gathers the scores from verified rankings of scans of known models (the
// benchmark's scans of a release's own models; a build stage would simulate them the same
// way) and answers the mean with one scan model's contributions left out, so a query of an
// object never sees statistics from its own scans. Add is not thread-safe; Mean and HubCorrect
// only read.
#pragma once

#include <map>
#include <span>
#include <utility>

#include "capgrasp/align/verify.h"

namespace capgrasp::align {

class FitPriors {
 public:
  // The verified entries of one scan's ranking (those with a finite fit), the scan being of
  // model `scan_model` (any id; -1 when unknown).
  void Add(int scan_model, std::span<const VerifiedMatch> ranking);

  // The mean score of `model` over the scans added, those of `leave_out` left out (-1: none);
  // NaN when fewer than `min_count` scores remain.
  double Mean(int model, int leave_out = -1, int min_count = 3) const;

 private:
  std::map<int, std::pair<double, int>> all_;                  // model -> sum, count
  std::map<std::pair<int, int>, std::pair<double, int>> own_;  // (scan model, model) -> ...
};

// Lowers each verified entry's score (finite fit) by weight x its prior (leave_out as in Mean;
// entries without a prior keep theirs) and re-sorts the verified entries (stable: ties keep
// their order); the rest stay behind them in bag order. Throws Error(kInvalidInput) for a
// negative or non-finite weight.
void HubCorrect(std::span<VerifiedMatch> ranking,
                const FitPriors& priors,
                int leave_out,
                double weight);

}  // namespace capgrasp::align
