// The "neighbours" computation of the complete release: for each model, its nearest other models
// by the eq. 2 CapSet distance (min over cap pairs; at Omega = 4 pi each CapSet is one cap, the OR
// of the 60 view bags) with the release's distance option, nearest first, ties by model id; and
// the whole-model alignment of each neighbour onto the model (the aligner's model-to-model path:
// the neighbour as a source from its view 0, Align with the default options).
// NeighbourIndex is immutable after construction; Nearest and AlignNeighbour are safe to call
// from many threads at once. Units: SI.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "capgrasp/align/aligner.h"
#include "capgrasp/features/bag.h"
#include "capgrasp/features/weighted_distance.h"
#include "capgrasp/store/sqlite.h"

namespace capgrasp::release {

enum class NeighbourDistance { kPaper, kIdf };  // eq. 3 Jaccard; idf-weighted (weighted_distance.h)
// "paper" or "idf"; Parse throws Error(kInvalidInput) naming the text.
std::string NeighbourDistanceName(NeighbourDistance d);
NeighbourDistance ParseNeighbourDistance(const std::string& text);

struct NeighbourOptions {
  int count = 20;                                // neighbours stored per model, >= 1
  double omega_sr = 4 * 3.14159265358979323846;  // CapSet solid angle
  NeighbourDistance distance = NeighbourDistance::kPaper;
  void Validate() const;  // throws Error(kInvalidInput) naming the field
};

struct NeighbourMatch {
  std::int64_t model_id = 0;
  double distance = 1;
};

class NeighbourIndex {
 public:
  // `ids` ascending and distinct, `view_bags[k]`: the 60 bags of model ids[k] by view index.
  // Throws Error(kInvalidInput) for mismatched sizes or bags of different widths.
  NeighbourIndex(std::vector<std::int64_t> ids,
                 const std::vector<std::vector<Bag>>& view_bags,
                 const NeighbourOptions& options);
  // The options.count nearest other models of `model_id` (fewer when the release is smaller),
  // by (distance, model id). Throws Error(kInvalidInput) for a model not in the index.
  std::vector<NeighbourMatch> Nearest(std::int64_t model_id) const;
  std::size_t size() const { return ids_.size(); }

 private:
  std::vector<std::int64_t> ids_;
  std::vector<CapSet> sets_;
  NeighbourOptions options_;
  std::unique_ptr<CapIndex> jaccard_;
  std::unique_ptr<WeightedCapIndex> weighted_;
};

// Every model of a release with its 60 view bags (ids ascending, bags by view index): the
// neighbour candidates. Models with fewer bags (not bagged yet, or rejected) are left out.
struct CandidateBags {
  std::vector<std::int64_t> ids;
  std::vector<std::vector<Bag>> bags;
};
CandidateBags LoadCandidateBags(store::Database& db);

struct NeighbourAlignment {
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();  // neighbour -> model
  double residual_m = 0;                                        // ICP RMS
  double inlier_fraction = 0;
};

// The neighbour seen as a whole-model source (from its view 0, its cap at omega_sr).
align::AlignSource NeighbourSource(const align::AlignModel& neighbour, double omega_sr);
// Aligns the neighbour's source onto the prepared model.
NeighbourAlignment AlignNeighbour(const align::AlignModel& model,
                                  const align::AlignSource& neighbour);

}  // namespace capgrasp::release
