#include "capgrasp/release/neighbours.h"

#include <algorithm>
#include <cmath>

#include "capgrasp/store/features_store.h"
#include "capgrasp/util/error.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp::release {

std::string NeighbourDistanceName(NeighbourDistance d) {
  return d == NeighbourDistance::kIdf ? "idf" : "paper";
}

NeighbourDistance ParseNeighbourDistance(const std::string& text) {
  if (text == "paper") return NeighbourDistance::kPaper;
  if (text == "idf") return NeighbourDistance::kIdf;
  ThrowInvalid("neighbours.distance: '" + text + "' is not paper or idf");
}

void NeighbourOptions::Validate() const {
  if (count < 1)
    ThrowInvalid("NeighbourOptions.count = " + std::to_string(count) + ": must be >= 1");
  if (!(omega_sr >= 0 && omega_sr <= 4 * 3.14159265358979323846 + 1e-9))
    ThrowInvalid("NeighbourOptions.omega_sr = " + std::to_string(omega_sr) +
                 ": must be in [0, 4 pi]");
}

NeighbourIndex::NeighbourIndex(std::vector<std::int64_t> ids,
                               const std::vector<std::vector<Bag>>& view_bags,
                               const NeighbourOptions& options)
    : ids_(std::move(ids)), options_(options) {
  options_.Validate();
  if (view_bags.size() != ids_.size())
    ThrowInvalid("NeighbourIndex: " + std::to_string(ids_.size()) + " ids and " +
                 std::to_string(view_bags.size()) + " bag lists");
  if (!std::is_sorted(ids_.begin(), ids_.end()) ||
      std::adjacent_find(ids_.begin(), ids_.end()) != ids_.end())
    ThrowInvalid("NeighbourIndex: model ids must be ascending and distinct");
  for (std::size_t k = 0; k < ids_.size(); ++k) {
    if (view_bags[k].size() != static_cast<std::size_t>(kNumViews))
      ThrowInvalid("NeighbourIndex: model " + std::to_string(ids_[k]) + " has " +
                   std::to_string(view_bags[k].size()) + " view bags, not 60");
    sets_.push_back(MakeCapSet(view_bags[k], options_.omega_sr));
  }
  if (sets_.empty()) return;
  if (options_.distance == NeighbourDistance::kPaper) {
    jaccard_ = std::make_unique<CapIndex>(sets_.front().caps.front().num_bits());
    for (std::size_t k = 0; k < sets_.size(); ++k) {
      if (sets_[k].caps.front().num_bits() != jaccard_->num_bits())
        ThrowInvalid("NeighbourIndex: model " + std::to_string(ids_[k]) +
                     " has bags of another codebook width");
      jaccard_->Add(sets_[k]);
    }
  } else {
    std::vector<Bag> caps;  // idf over every database cap, as the evaluation weighs them
    for (const auto& s : sets_) caps.insert(caps.end(), s.caps.begin(), s.caps.end());
    CapDistanceOptions o;
    o.weights = IdfWeights(caps);
    weighted_ = std::make_unique<WeightedCapIndex>(std::move(o));
    for (const auto& s : sets_) weighted_->Add(s);
  }
}

std::vector<NeighbourMatch> NeighbourIndex::Nearest(std::int64_t model_id) const {
  const auto it = std::lower_bound(ids_.begin(), ids_.end(), model_id);
  if (it == ids_.end() || *it != model_id)
    ThrowInvalid("neighbours: model " + std::to_string(model_id) + " has no view bags");
  const std::size_t self = static_cast<std::size_t>(it - ids_.begin());
  std::vector<double> d;
  if (jaccard_) {
    for (const CapMatch& m : jaccard_->MatchAll(sets_[self])) d.push_back(m.distance);
  } else {
    d = weighted_->DistancesTo(sets_[self]);
  }
  std::vector<NeighbourMatch> all;
  for (std::size_t k = 0; k < ids_.size(); ++k)
    if (k != self) all.push_back({ids_[k], d[k]});
  // Ids ascend with k, so a stable sort by distance breaks ties by model id.
  std::stable_sort(all.begin(), all.end(), [](const NeighbourMatch& a, const NeighbourMatch& b) {
    return a.distance < b.distance;
  });
  if (all.size() > static_cast<std::size_t>(options_.count)) all.resize(options_.count);
  return all;
}

align::AlignSource NeighbourSource(const align::AlignModel& neighbour, double omega_sr) {
  return align::WholeModelSource(neighbour, 0, omega_sr);
}

NeighbourAlignment AlignNeighbour(const align::AlignModel& model,
                                  const align::AlignSource& neighbour) {
  const align::AlignResult r = align::Align(neighbour, model);
  NeighbourAlignment out;
  out.transform = r.transform;
  if (!std::isfinite(r.icp.rms_m) || !(r.icp.inlier_fraction >= 0) ||
      !r.transform.matrix().allFinite())
    ThrowInvalid("whole-model alignment found no fit (no corresponding surface points)");
  out.residual_m = r.icp.rms_m;
  out.inlier_fraction = std::min(r.icp.inlier_fraction, 1.0);
  return out;
}

CandidateBags LoadCandidateBags(store::Database& db) {
  CandidateBags c;
  for (auto& [id, bags] : store::LoadAllViewBags(db)) {
    if (bags.size() != static_cast<std::size_t>(kNumViews)) continue;
    c.ids.push_back(id);
    std::vector<Bag> by_view(kNumViews);
    for (auto& b : bags) by_view.at(b.view_index) = std::move(b.bag);
    c.bags.push_back(std::move(by_view));
  }
  return c;
}

}  // namespace capgrasp::release
