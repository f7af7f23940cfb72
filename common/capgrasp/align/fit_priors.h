// Hub correction of verified rankings. Some models fit many partial scans fairly well (a
// roundish head fits vases and pots; a ship's long hull fits swords and jets): they win the
// verified first place for scans of other classes. A model's prior is its mean verified score
// (Rerank's score: fit plus the weighted bag distance) over scans of other models; subtracting
// a share of it from the model's score takes away the edge it has on every scan.
//
// FitPriors gathers the scores from verified rankings of scans of known models (the release's
// "priors" stage simulates them, release/priors_stage.cc; the evaluation can also use its own
// scans of the release's models) and answers the mean with one scan model's contributions left
// out, so a query of an object never sees statistics from its own scans. Add and AddSums are not
// thread-safe; Mean, StdDev and HubCorrect only read.
#pragma once

#include <map>
#include <span>
#include <utility>

#include "capgrasp/align/verify.h"

namespace capgrasp::align {

class FitPriors {
 public:
  struct Sums {
    double sum = 0, sum2 = 0;  // of the scores and of their squares
    int count = 0;
  };
  // The verified entries of one scan's ranking (those with a finite fit), the scan being of
  // model `scan_model` (any id; -1 when unknown).
  void Add(int scan_model, std::span<const VerifiedMatch> ranking);
  // Sums gathered elsewhere (a release's stored rows): `model`'s scores from `scan_model`'s
  // scans. Throws Error(kInvalidInput) for a count below 1 or non-finite sums.
  void AddSums(int scan_model, int model, const Sums& sums);
  bool empty() const { return all_.empty(); }

  // The mean score of `model` over the scans added, those of `leave_out` left out (-1: none);
  // NaN when fewer than `min_count` scores remain.
  double Mean(int model, int leave_out = -1, int min_count = 3) const;
  // Their standard deviation (population), NaN as Mean.
  double StdDev(int model, int leave_out = -1, int min_count = 3) const;

 private:
  // The sums of `model` with leave_out's taken away; count 0 when it has none.
  Sums Remaining(int model, int leave_out) const;
  std::map<int, Sums> all_;                  // model -> its scores' sums
  std::map<std::pair<int, int>, Sums> own_;  // (scan model, model) -> ...
};

// kMean: score - weight x the prior. kZScore: score + weight x (score - prior) / the scores'
// standard deviation (how unusual this fit is for that model; a model that fits every scan
// alike gains nothing from fitting this one).
enum class HubForm { kMean, kZScore };

// Corrects each verified entry's score (finite fit) by its prior (leave_out as in Mean; entries
// without one keep theirs) and re-sorts the verified entries (stable: ties keep their order);
// the rest stay behind them in bag order. Throws Error(kInvalidInput) for a negative or
// non-finite weight.
void HubCorrect(std::span<VerifiedMatch> ranking,
                const FitPriors& priors,
                int leave_out,
                double weight,
                HubForm form = HubForm::kMean);

}  // namespace capgrasp::align
