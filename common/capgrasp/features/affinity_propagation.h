// Sparse affinity propagation (Frey & Dueck, Science 2007) on a k-nearest-neighbour graph,
// and the preference search that reaches a target number of clusters (seed paper II-C: 1496
// clusters from 234,081 features with 500 neighbours each).
//
// Similarity s(i, j) = -||x_i - x_j||^2 on the graph's edges only (missing edges are -inf);
// the preference p = s(i, i) is the same for every point. Messages are updated in place on
// the CSR edge arrays (float): per row, availabilities from the previous responsibilities,
// then responsibilities; the column sums availabilities need (sum_i' max(0, r(i', k))) are
// scattered per row into per-thread fixed-point (int64) accumulators, so no transposed index
// is needed and the result is the same for any number of jobs. Memory: 16 bytes per edge
// (column, s, r, a) + O(n * jobs). Time: O(edges) per iteration.
// A tiny deterministic noise (Frey & Dueck's remedy for degeneracies such as duplicate
// points) is added to the similarities. Rows without edges are their own exemplars.
// Not converged (oscillation, max_iterations reached): reported, and the final exemplars used.
// The preference search (SearchPreference) first places the preference on a subsample's
// subgraph (about 1/16 of the edges per iteration), then refines it on the full graph with
// short warm-started probes; only the accepted run is taken to convergence.
// Not thread-safe per object (one run at a time); distinct objects are independent.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "capgrasp/features/nearest.h"
#include "capgrasp/util/thread_pool.h"

namespace capgrasp {

class Progress;

// A sparse similarity graph in CSR form (no diagonal entries).
struct SparseSimilarity {
  std::size_t n = 0;
  std::vector<std::uint64_t> row_begin;  // n + 1 offsets into col / sim
  std::vector<std::uint32_t> col;        // neighbour of each edge (never the row itself)
  std::vector<float> sim;                // similarity of each edge (<= 0 for -distance^2)

  std::size_t nnz() const { return col.size(); }
  // s = -dist2 for every kNN edge; consumes the lists (no copy of the big arrays).
  static SparseSimilarity FromKnn(KnnLists&& knn);
  // Throws Error(kInvalidInput) for inconsistent offsets, self edges or non-finite values.
  void Validate() const;
};

struct AffinityPropagationOptions {
  // Message damping lambda in [0.5, 1): new = lambda * old + (1 - lambda) * update.
  double damping = 0.9;
  // Iteration cap per run, >= 1.
  int max_iterations = 1000;
  // Converged when the exemplar set has not changed for this many iterations, >= 1.
  int convergence_iterations = 100;
  // Relative magnitude of the tie-breaking noise added to similarities, in [0, 1e-3]:
  // s += tie_noise * (|s| + mean |s|) * u, u in [0, 1) hashed from (seed, edge).
  double tie_noise = 1e-7;
  // Seed of the tie-breaking noise.
  std::uint64_t seed = 1;
  // Threads; <= 0 uses every hardware thread. Results do not depend on it.
  int jobs = 0;
  // The caller's pool: every loop runs on it (jobs is then its size). Without one, the object
  // makes its own pool of `jobs` threads once, for its lifetime (never per iteration).
  ThreadPool* pool = nullptr;

  // Throws Error(kInvalidInput) naming the bad field and value.
  void Validate() const;
};

struct AffinityPropagationResult {
  double preference = 0;
  std::vector<std::uint32_t> exemplars;  // point indices, ascending
  // Cluster of each point (index into exemplars), or -1 when none of its neighbours is an
  // exemplar (the caller assigns those by distance, see AssignByDistance in codebook.h).
  std::vector<int> labels;
  int iterations = 0;
  bool converged = false;
  std::size_t unlabelled = 0;        // points with label -1
  bool stopped_as_probe = false;     // ended by the probe rule of Run(), not converged
  std::vector<int> exemplar_counts;  // exemplars after each iteration (diagnostics)
  double seconds = 0;
};

// Message state over one graph; Run() continues from the current messages (warm start:
// zero at first, or after Reset()).
class AffinityPropagation {
 public:
  AffinityPropagation(SparseSimilarity graph, const AffinityPropagationOptions& options);
  // probe_band >= 0: also stop (stopped_as_probe) once the exemplar count has stayed within a
  // band of that width for convergence_iterations iterations: enough to place a preference
  // in the search, not a converged result.
  // probe_window: iterations the band must hold (<= 0: convergence_iterations).
  AffinityPropagationResult Run(double preference,
                                Progress* progress = nullptr,
                                int probe_band = -1,
                                int probe_window = 0);
  void Reset();
  const SparseSimilarity& graph() const { return g_; }
  // Median and minimum edge similarity (after the noise), for choosing preferences.
  double MedianSimilarity() const;
  double MinSimilarity() const;

 private:
  struct PassStats {
    std::size_t exemplars = 0;
    std::size_t changed = 0;
  };
  PassStats Pass(double preference, bool update_a, bool update_r, double scale);

  SparseSimilarity g_;
  AffinityPropagationOptions opt_;
  std::vector<float> r_, a_;
  std::vector<float> rdiag_, adiag_, colsum_, base_;
  std::vector<std::uint8_t> exemplar_;
  std::vector<std::int64_t> acc_;  // jobs x n fixed-point column sums
  std::unique_ptr<ThreadPool> own_pool_;
  ThreadPool* pool_ = nullptr;               // opt_.pool or own_pool_
  int jobs_ = 1;                             // pool_->size()
  std::vector<PassStats> stats_;             // per participant, reused by every pass
  std::vector<std::vector<float>> scratch_;  // per participant, reused by every pass
  std::size_t max_in_degree_ = 0;
  double max_abs_sim_ = 0;
  bool have_r_ = false;    // responsibilities exist
  bool a_current_ = true;  // availabilities already reflect the current responsibilities
};

struct PreferenceSearchOptions {
  // Number of clusters wanted, >= 1.
  int target_clusters = 1500;
  // Accepted relative deviation from the target, in [0, 1): stop when
  // |clusters - target| <= floor(target * tolerance) (1500: +-30).
  double tolerance = 0.02;
  // Maximum AP runs (each up to max_iterations), >= 1.
  int max_runs = 10;
  // Start each run from the previous run's messages (much faster; a different, equally valid
  // initialisation). Off: every run starts from zero messages.
  bool warm_start = true;
  // Search runs stop once the cluster count is steady (Run's probe rule, band = half the
  // tolerance, at least 1); a probe within the tolerance is then continued to convergence
  // (or max_iterations more). Off: every run goes to convergence or max_iterations.
  bool probe_runs = true;
  // Iterations a probe's count must stay within its band, >= 0 (0: convergence_iterations).
  // Shorter probes are cheaper; the run finally accepted is always taken to convergence.
  int probe_window = 50;
  // Place the first preference with a search on a subsample (the graph induced on this
  // fraction of the points, drawn by a seeded hash), in [0, 1); 0 = off. For the same number
  // of clusters in the same region of feature space the preference scales with the number of
  // points each exemplar serves, so the full graph starts from p_sub / fraction, with the
  // subsample's slope of log clusters against log(-p). Skipped (fraction raised, up to 0.5)
  // unless the subsample keeps >= subsample_points_per_cluster points per wanted cluster.
  double subsample = 0.25;
  int subsample_points_per_cluster = 25;
  std::uint64_t subsample_seed = 1;

  void Validate() const;
};

struct PreferenceRun {
  double preference = 0;
  int clusters = 0;
  int iterations = 0;
  bool converged = false;
  bool probe = false;  // stopped by the probe rule
  double seconds = 0;
};

struct PreferenceSearchResult {
  AffinityPropagationResult best;  // the run closest to the target (first on ties)
  std::vector<PreferenceRun> runs;
  bool reached = false;  // best is within the tolerance
  // The subsample search that placed the first preference (empty when not used).
  double subsample_fraction = 0;
  std::size_t subsample_points = 0;
  std::vector<PreferenceRun> subsample_runs;
};

// The graph induced on the points kept by a seeded hash (about `fraction` of them): their
// edges among themselves, renumbered in ascending order of the original index (`kept`).
SparseSimilarity InducedSubgraph(const SparseSimilarity& graph,
                                 double fraction,
                                 std::uint64_t seed,
                                 std::vector<std::uint32_t>* kept = nullptr);

// Bisection (safeguarded interpolation of log clusters against log -p) over the preference.
// progress (optional) advances once per AP iteration.
PreferenceSearchResult SearchPreference(SparseSimilarity graph,
                                        const PreferenceSearchOptions& search,
                                        const AffinityPropagationOptions& options,
                                        Progress* progress = nullptr);

}  // namespace capgrasp
