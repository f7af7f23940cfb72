// The visual codebook (seed paper II-C): K words of 128-D SIFT space, built once from the
// training features by affinity propagation on a kNN graph (default) or k-means (comparison),
// and the exact quantisation of features to their nearest word.
//
// Build time (BuildCodebook) and query time (Quantiser) are apart: a Quantiser packs the words
// once and is immutable, so concurrent Nearest() calls are safe; a Codebook is a plain value.
// Cost: BuildCodebook with affinity propagation = exact kNN O(n^2 d) + O(n k) per AP
// iteration (234,000 x 500: see bench/codebook_bench.cc); k-means O(n K d) per iteration.
// Quantisation is O(n K d), exact (ties to the lower word index). Deterministic for a seed.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "capgrasp/features/affinity_propagation.h"
#include "capgrasp/features/nearest.h"

namespace capgrasp {

class Progress;
class ThreadPool;

inline constexpr int kSiftDims = 128;

// Stored by name in the release ("affinity_propagation", "kmeans"): never rename.
enum class CodebookMethod { kAffinityPropagation, kKMeans };
std::string_view CodebookMethodName(CodebookMethod method);
CodebookMethod ParseCodebookMethod(std::string_view name);  // throws for an unknown name

// Which views' features train the codebook (the builder applies it; recorded in the JSON).
enum class TrainingSelection { kObbFaceViews, kAllViews };
std::string_view TrainingSelectionName(TrainingSelection selection);  // "obb_faces", "all"

struct CodebookOptions {
  // Clustering method; the paper's is affinity propagation.
  CodebookMethod method = CodebookMethod::kAffinityPropagation;
  // Number of words wanted (AP: reached by the preference search, within tolerance), >= 1.
  int target_words = 1500;
  // AP: neighbours per feature in the sparse similarity graph, >= 1.
  int knn = 500;
  // AP: message damping in [0.5, 1).
  double damping = 0.9;
  // AP: iteration cap per run; k-means: iteration cap. >= 1.
  int max_iterations = 1000;
  // AP: converged after this many iterations with unchanged exemplars, >= 1.
  int convergence_iterations = 100;
  // AP: accepted relative deviation from target_words, in [0, 1) (0.02: 1500 +- 30).
  double tolerance = 0.02;
  // AP: maximum runs of the preference search, >= 1.
  int max_preference_runs = 10;
  // AP: warm-start each preference run from the previous messages.
  bool warm_start = true;
  // Seed of AP's tie noise and of k-means++ seeding.
  std::uint64_t seed = 1;
  // Training features: the 6 views nearest the oriented-bounding-box face normals, or all.
  TrainingSelection training = TrainingSelection::kObbFaceViews;
  // At most this many training features, a seeded draw (seed) when there are more; 0 = all.
  // AP's exact kNN grows with the square of the count: psb-subset's 200 models give 234,000
  // (about 300 s), a 1,814-model database about 2.1 million (6-7 h) without the budget.
  std::size_t max_training_features = 250000;
  // Threads; <= 0 uses every hardware thread. Results do not depend on it.
  int jobs = 0;
  // The caller's pool for affinity propagation's loops (jobs is then its size there); not
  // recorded. Without one, each AP object makes its own pool once.
  ThreadPool* pool = nullptr;
  // AP: iterations a search probe's word count must hold steady (0: convergence_iterations);
  // the accepted run always goes to convergence.
  int probe_window = 50;
  // AP: fraction of the training features whose subgraph places the first preference
  // (PreferenceSearchOptions::subsample), in [0, 1); 0 = off.
  double preference_subsample = 0.25;

  // Throws Error(kInvalidInput) naming the bad field and value.
  void Validate() const;
  // Every field that changes the codebook, as a JSON object (stored with the codebook).
  std::string ToJson() const;
  // The inverse of ToJson (the fields of the recorded method; the others and jobs keep their
  // defaults). A missing, unknown or mistyped key throws Error(kInvalidInput) naming
  // `where`.key; the result is validated.
  static CodebookOptions FromJson(const std::string& json, const std::string& where = "codebook");
};

struct CodebookStats {
  std::size_t training_features = 0;
  int iterations = 0;  // AP: of the chosen run; k-means: Lloyd iterations
  bool converged = false;
  double preference = 0;       // AP only
  int preference_runs = 0;     // AP only
  std::size_t unlabelled = 0;  // AP: features assigned by distance (no exemplar neighbour)
  double knn_seconds = 0;
  double seconds = 0;  // total build time
};

// AP diagnostics of a build (not stored): every preference run, and the subsample search's.
struct CodebookSearchLog {
  std::vector<PreferenceRun> runs;
  std::vector<PreferenceRun> subsample_runs;
  std::size_t subsample_points = 0;
};

struct Codebook {
  CodebookMethod method = CodebookMethod::kAffinityPropagation;
  std::string parameters_json;  // CodebookOptions::ToJson() of the build
  FloatRows words;              // K x dims, row-major
  CodebookStats stats;
  CodebookSearchLog search_log;

  int size() const { return static_cast<int>(words.rows); }
  int dims() const { return words.cols; }
};

// The 6 view indices nearest to +-each column of `obb_axes` (order +x, -x, +y, -y, +z, -z,
// duplicates dropped). Throws Error(kInvalidInput) for a zero or non-finite axis.
std::vector<int> TrainingViews(const Eigen::Matrix3d& obb_axes);

// Builds the codebook from `descriptors` (n x 128 uint8, row-major). Needs n >= target_words.
// progress (optional) advances per kNN row and per AP / k-means iteration.
Codebook BuildCodebook(std::span<const std::uint8_t> descriptors,
                       const CodebookOptions& options,
                       Progress* progress = nullptr);

// Words of `words` clusters: the mean of each cluster's points. labels[i] in [0, clusters)
// or -1 (assigned here to the cluster of the nearest exemplar, `exemplars` being point indices).
FloatRows ClusterMeans(const FloatRows& points,
                       std::vector<int>* labels,
                       const std::vector<std::uint32_t>& exemplars,
                       int jobs);

struct KMeansOptions {
  // Lloyd iteration cap, >= 1; stops earlier when no assignment changes.
  int max_iterations = 100;
  // k-means++ seeding seed.
  std::uint64_t seed = 1;
  // Threads; <= 0 uses every hardware thread.
  int jobs = 0;
};
struct KMeansResult {
  FloatRows centres;
  std::vector<int> labels;
  int iterations = 0;
  bool converged = false;
  double inertia = 0;  // sum of squared distances to the assigned centres
};
// k-means++ seeding then Lloyd; an emptied cluster is re-seeded with the point farthest from
// its centre. Requires 1 <= k <= points.rows.
KMeansResult KMeans(const FloatRows& points, int k, const KMeansOptions& options);

// Exact nearest word of each feature.
class Quantiser {
 public:
  explicit Quantiser(const Codebook& codebook);
  int size() const { return static_cast<int>(packed_.centres().rows); }
  // descriptors: n x dims uint8. Returns n word indices.
  std::vector<int> Nearest(std::span<const std::uint8_t> descriptors, int jobs = 1) const;

 private:
  PackedCentres packed_;
};

// Convenience: Quantiser(codebook).Nearest(descriptors, jobs).
std::vector<int> Quantise(const Codebook& codebook,
                          std::span<const std::uint8_t> descriptors,
                          int jobs = 1);

}  // namespace capgrasp
