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
    auto& a = all_[v.match.model];
    a.first += v.score, ++a.second;
    auto& o = own_[{scan_model, v.match.model}];
    o.first += v.score, ++o.second;
  }
}

double FitPriors::Mean(int model, int leave_out, int min_count) const {
  const auto it = all_.find(model);
  if (it == all_.end()) return std::numeric_limits<double>::quiet_NaN();
  auto [sum, count] = it->second;
  if (leave_out >= 0)
    if (const auto o = own_.find({leave_out, model}); o != own_.end())
      sum -= o->second.first, count -= o->second.second;
  if (count < std::max(1, min_count)) return std::numeric_limits<double>::quiet_NaN();
  return sum / count;
}

void HubCorrect(std::span<VerifiedMatch> ranking,
                const FitPriors& priors,
                int leave_out,
                double weight) {
  if (!(weight >= 0) || !std::isfinite(weight))
    ThrowInvalid("hub correction: weight " + std::to_string(weight) + ", expected finite and >= 0");
  // Rerank puts the verified entries first.
  std::size_t k = 0;
  while (k < ranking.size() && std::isfinite(ranking[k].fit)) ++k;
  for (std::size_t i = 0; i < k; ++i)
    if (const double prior = priors.Mean(ranking[i].match.model, leave_out); std::isfinite(prior))
      ranking[i].score -= weight * prior;
  std::stable_sort(
      ranking.begin(),
      ranking.begin() + static_cast<std::ptrdiff_t>(k),
      [](const VerifiedMatch& a, const VerifiedMatch& b) { return a.score < b.score; });
}

}  // namespace capgrasp::align
