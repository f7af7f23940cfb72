#include "capgrasp/align/fit_priors.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp::align {

void FitPriors::Add(int scan_model, std::span<const VerifiedMatch> ranking) {
  for (const VerifiedMatch& v : ranking) {
    if (!std::isfinite(v.fit) || !std::isfinite(v.score)) continue;
    for (Sums* s : {&all_[v.match.model], &own_[{scan_model, v.match.model}]}) {
      s->sum += v.score;
      s->sum2 += v.score * v.score;
      ++s->count;
    }
  }
}

void FitPriors::AddSums(int scan_model, int model, const Sums& sums) {
  if (sums.count < 1 || !std::isfinite(sums.sum) || !std::isfinite(sums.sum2))
    ThrowInvalid("fit priors: model " + std::to_string(model) + " from scan model " +
                 std::to_string(scan_model) + ": " + std::to_string(sums.count) +
                 " scores, sums not finite or no score");
  for (Sums* s : {&all_[model], &own_[{scan_model, model}]}) {
    s->sum += sums.sum;
    s->sum2 += sums.sum2;
    s->count += sums.count;
  }
}

FitPriors::Sums FitPriors::Remaining(int model, int leave_out) const {
  const auto it = all_.find(model);
  if (it == all_.end()) return {};
  Sums s = it->second;
  if (leave_out >= 0)
    if (const auto o = own_.find({leave_out, model}); o != own_.end())
      s.sum -= o->second.sum, s.sum2 -= o->second.sum2, s.count -= o->second.count;
  return s;
}

double FitPriors::Mean(int model, int leave_out, int min_count) const {
  const Sums s = Remaining(model, leave_out);
  if (s.count < std::max(1, min_count)) return std::numeric_limits<double>::quiet_NaN();
  return s.sum / s.count;
}

double FitPriors::StdDev(int model, int leave_out, int min_count) const {
  const Sums s = Remaining(model, leave_out);
  if (s.count < std::max(1, min_count)) return std::numeric_limits<double>::quiet_NaN();
  const double mean = s.sum / s.count;
  return std::sqrt(std::max(0.0, s.sum2 / s.count - mean * mean));
}

void HubCorrect(std::span<VerifiedMatch> ranking,
                const FitPriors& priors,
                int leave_out,
                double weight,
                HubForm form) {
  if (!(weight >= 0) || !std::isfinite(weight))
    ThrowInvalid("hub correction: weight " + std::to_string(weight) + ", expected finite and >= 0");
  // Rerank puts the verified entries first.
  std::size_t k = 0;
  while (k < ranking.size() && std::isfinite(ranking[k].fit)) ++k;
  for (std::size_t i = 0; i < k; ++i) {
    const int model = ranking[i].match.model;
    const double prior = priors.Mean(model, leave_out);
    if (!std::isfinite(prior)) continue;
    if (form == HubForm::kMean) {
      ranking[i].score -= weight * prior;
    } else if (const double sd = priors.StdDev(model, leave_out); sd > 1e-9) {
      ranking[i].score += weight * (ranking[i].score - prior) / sd;
    }
  }
  std::stable_sort(
      ranking.begin(),
      ranking.begin() + static_cast<std::ptrdiff_t>(k),
      [](const VerifiedMatch& a, const VerifiedMatch& b) { return a.score < b.score; });
}

}  // namespace capgrasp::align
