#include "capgrasp/features/affinity_propagation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <string>

#include "capgrasp/util/error.h"
#include "capgrasp/util/parallel.h"
#include "capgrasp/util/progress.h"

namespace capgrasp {
namespace {

constexpr std::size_t kRowChunk = 512;
// Responsibility of a point without neighbours: it can only choose itself.
constexpr float kForcedExemplar = 1e30f;

std::uint64_t SplitMix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// Row kernels, written as plain loops the compiler vectorises; each is compiled twice (AVX2
// clone chosen at run time, baseline otherwise). -ffp-contract=off (ISO C++ mode) keeps both
// clones bit-identical.
[[gnu::always_inline]] inline void AvailabilityRow(const std::uint32_t* col,
                                                   const float* r,
                                                   float* a,
                                                   const float* base,
                                                   std::size_t len,
                                                   float lam,
                                                   float mix) {
  for (std::size_t e = 0; e < len; ++e) {
    const float rp = r[e] > 0.f ? r[e] : 0.f;
    const float t = base[col[e]] - rp;
    a[e] = lam * a[e] + mix * (t < 0.f ? t : 0.f);
  }
}

[[gnu::always_inline]] inline float MaxOf(const float* v, std::size_t n) {
  constexpr int kLanes = 8;
  float m[kLanes];
  for (int l = 0; l < kLanes; ++l) m[l] = -std::numeric_limits<float>::infinity();
  std::size_t e = 0;
  for (; e + kLanes <= n; e += kLanes)
    for (int l = 0; l < kLanes; ++l) m[l] = v[e + l] > m[l] ? v[e + l] : m[l];
  float out = -std::numeric_limits<float>::infinity();
  for (int l = 0; l < kLanes; ++l) out = m[l] > out ? m[l] : out;
  for (; e < n; ++e) out = v[e] > out ? v[e] : out;
  return out;
}

// v = a + s; returns the largest v, the first edge holding it, and the largest other v.
struct Top2 {
  float max1;
  std::size_t arg;
  float max2;
};
[[gnu::always_inline]] inline Top2 Top2Row(const float* a,
                                           const float* s,
                                           float* v,
                                           std::size_t len) {
  for (std::size_t e = 0; e < len; ++e) v[e] = a[e] + s[e];
  Top2 t{MaxOf(v, len), 0, 0};
  while (v[t.arg] != t.max1) ++t.arg;
  const float left = MaxOf(v, t.arg);
  const float right = MaxOf(v + t.arg + 1, len - t.arg - 1);
  t.max2 = left > right ? left : right;
  return t;
}

[[gnu::always_inline]] inline void ResponsibilityRow(
    const float* s, float* r, std::size_t len, float lam, float mix, float max1) {
  for (std::size_t e = 0; e < len; ++e) r[e] = lam * r[e] + mix * (s[e] - max1);
}

void AvailabilityRowBase(const std::uint32_t* col,
                         const float* r,
                         float* a,
                         const float* base,
                         std::size_t len,
                         float lam,
                         float mix) {
  AvailabilityRow(col, r, a, base, len, lam, mix);
}
Top2 Top2RowBase(const float* a, const float* s, float* v, std::size_t len) {
  return Top2Row(a, s, v, len);
}
void ResponsibilityRowBase(
    const float* s, float* r, std::size_t len, float lam, float mix, float max1) {
  ResponsibilityRow(s, r, len, lam, mix, max1);
}
#if defined(__x86_64__) || defined(__i386__)
#define CAPGRASP_AP_AVX2 1
__attribute__((target("avx2,fma"))) void AvailabilityRowAvx2(const std::uint32_t* col,
                                                             const float* r,
                                                             float* a,
                                                             const float* base,
                                                             std::size_t len,
                                                             float lam,
                                                             float mix) {
  AvailabilityRow(col, r, a, base, len, lam, mix);
}
__attribute__((target("avx2,fma"))) Top2 Top2RowAvx2(const float* a,
                                                     const float* s,
                                                     float* v,
                                                     std::size_t len) {
  return Top2Row(a, s, v, len);
}
__attribute__((target("avx2,fma"))) void ResponsibilityRowAvx2(
    const float* s, float* r, std::size_t len, float lam, float mix, float max1) {
  ResponsibilityRow(s, r, len, lam, mix, max1);
}
#endif

struct RowKernels {
  void (*availability)(
      const std::uint32_t*, const float*, float*, const float*, std::size_t, float, float);
  Top2 (*top2)(const float*, const float*, float*, std::size_t);
  void (*responsibility)(const float*, float*, std::size_t, float, float, float);
};

RowKernels ChooseKernels() {
#ifdef CAPGRASP_AP_AVX2
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
    return {AvailabilityRowAvx2, Top2RowAvx2, ResponsibilityRowAvx2};
#endif
  return {AvailabilityRowBase, Top2RowBase, ResponsibilityRowBase};
}

}  // namespace

SparseSimilarity SparseSimilarity::FromKnn(KnnLists&& knn) {
  SparseSimilarity g;
  g.n = knn.n;
  g.row_begin.resize(g.n + 1);
  for (std::size_t i = 0; i <= g.n; ++i) g.row_begin[i] = i * static_cast<std::uint64_t>(knn.k);
  g.col = std::move(knn.index);
  g.sim = std::move(knn.dist2);
  for (float& s : g.sim) s = -s;
  knn = KnnLists{};
  return g;
}

void SparseSimilarity::Validate() const {
  if (row_begin.size() != n + 1 || row_begin.front() != 0 || row_begin.back() != col.size() ||
      sim.size() != col.size())
    ThrowInvalid("SparseSimilarity: offsets do not match the edge arrays");
  for (std::size_t i = 0; i < n; ++i) {
    if (row_begin[i + 1] < row_begin[i])
      ThrowInvalid("SparseSimilarity: row " + std::to_string(i) + " has decreasing offsets");
    for (std::uint64_t e = row_begin[i]; e < row_begin[i + 1]; ++e) {
      if (col[e] >= n || col[e] == i)
        ThrowInvalid("SparseSimilarity: row " + std::to_string(i) + " has edge to " +
                     std::to_string(col[e]) + " (self or out of range)");
      if (!std::isfinite(sim[e]))
        ThrowInvalid("SparseSimilarity: row " + std::to_string(i) + " has a non-finite value");
    }
  }
}

void AffinityPropagationOptions::Validate() const {
  auto bad = [](const std::string& field, double v, const char* want) {
    std::ostringstream os;
    os << "AffinityPropagationOptions." << field << " = " << v << ": must be " << want;
    ThrowInvalid(os.str());
  };
  if (!(damping >= 0.5 && damping < 1.0)) bad("damping", damping, "in [0.5, 1)");
  if (max_iterations < 1) bad("max_iterations", max_iterations, ">= 1");
  if (convergence_iterations < 1) bad("convergence_iterations", convergence_iterations, ">= 1");
  if (!(tie_noise >= 0 && tie_noise <= 1e-3)) bad("tie_noise", tie_noise, "in [0, 1e-3]");
}

void PreferenceSearchOptions::Validate() const {
  auto bad = [](const std::string& field, double v, const char* want) {
    std::ostringstream os;
    os << "PreferenceSearchOptions." << field << " = " << v << ": must be " << want;
    ThrowInvalid(os.str());
  };
  if (target_clusters < 1) bad("target_clusters", target_clusters, ">= 1");
  if (!(tolerance >= 0 && tolerance < 1)) bad("tolerance", tolerance, "in [0, 1)");
  if (max_runs < 1) bad("max_runs", max_runs, ">= 1");
  if (probe_window < 0) bad("probe_window", probe_window, ">= 0");
  if (!(subsample >= 0 && subsample < 1)) bad("subsample", subsample, "in [0, 1)");
  if (subsample_points_per_cluster < 1)
    bad("subsample_points_per_cluster", subsample_points_per_cluster, ">= 1");
}

SparseSimilarity InducedSubgraph(const SparseSimilarity& graph,
                                 double fraction,
                                 std::uint64_t seed,
                                 std::vector<std::uint32_t>* kept) {
  const std::size_t n = graph.n;
  constexpr std::uint32_t kDropped = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> map(n, kDropped);
  std::vector<std::uint32_t> keep;
  const double threshold = std::clamp(fraction, 0.0, 1.0) * 0x1.0p64;
  for (std::size_t i = 0; i < n; ++i) {
    if (static_cast<double>(SplitMix(seed ^ SplitMix(i))) < threshold) {
      map[i] = static_cast<std::uint32_t>(keep.size());
      keep.push_back(static_cast<std::uint32_t>(i));
    }
  }
  SparseSimilarity sub;
  sub.n = keep.size();
  sub.row_begin.reserve(sub.n + 1);
  sub.row_begin.push_back(0);
  for (std::uint32_t i : keep) {
    for (std::uint64_t e = graph.row_begin[i]; e < graph.row_begin[i + 1]; ++e) {
      if (map[graph.col[e]] == kDropped) continue;
      sub.col.push_back(map[graph.col[e]]);
      sub.sim.push_back(graph.sim[e]);
    }
    sub.row_begin.push_back(sub.col.size());
  }
  if (kept) *kept = std::move(keep);
  return sub;
}

AffinityPropagation::AffinityPropagation(SparseSimilarity graph,
                                         const AffinityPropagationOptions& options)
    : g_(std::move(graph)), opt_(options) {
  opt_.Validate();
  g_.Validate();
  if (opt_.pool) {
    pool_ = opt_.pool;
  } else {
    own_pool_ = std::make_unique<ThreadPool>(opt_.jobs);
    pool_ = own_pool_.get();
  }
  jobs_ = pool_->size();
  stats_.resize(static_cast<std::size_t>(jobs_));
  scratch_.resize(static_cast<std::size_t>(jobs_));
  const std::size_t n = g_.n;
  // Tie-breaking noise, a pure function of (seed, row, column).
  double sum_abs = 0;
  for (float s : g_.sim) sum_abs += std::abs(s);
  const double mean_abs = g_.nnz() ? sum_abs / static_cast<double>(g_.nnz()) : 0.0;
  if (opt_.tie_noise > 0) {
    pool_->ParallelFor((n + kRowChunk - 1) / kRowChunk, [&](std::size_t c) {
      const std::size_t i1 = std::min(n, (c + 1) * kRowChunk);
      for (std::size_t i = c * kRowChunk; i < i1; ++i) {
        for (std::uint64_t e = g_.row_begin[i]; e < g_.row_begin[i + 1]; ++e) {
          const std::uint64_t h =
              SplitMix(opt_.seed ^ SplitMix((static_cast<std::uint64_t>(i) << 32) | g_.col[e]));
          const double u = static_cast<double>(h >> 11) * 0x1.0p-53;
          g_.sim[e] =
              static_cast<float>(g_.sim[e] + opt_.tie_noise * (std::abs(g_.sim[e]) + mean_abs) * u);
        }
      }
    });
  }
  std::vector<std::size_t> in_degree(n, 0);
  for (std::uint32_t c : g_.col) ++in_degree[c];
  for (std::size_t d : in_degree) max_in_degree_ = std::max(max_in_degree_, d);
  for (float s : g_.sim) max_abs_sim_ = std::max(max_abs_sim_, static_cast<double>(std::abs(s)));
  r_.assign(g_.nnz(), 0.f);
  a_.assign(g_.nnz(), 0.f);
  rdiag_.assign(n, 0.f);
  adiag_.assign(n, 0.f);
  colsum_.assign(n, 0.f);
  base_.assign(n, 0.f);
  exemplar_.assign(n, 0);
  acc_.assign(static_cast<std::size_t>(jobs_) * n, 0);
}

void AffinityPropagation::Reset() {
  std::fill(r_.begin(), r_.end(), 0.f);
  std::fill(a_.begin(), a_.end(), 0.f);
  std::fill(rdiag_.begin(), rdiag_.end(), 0.f);
  std::fill(adiag_.begin(), adiag_.end(), 0.f);
  std::fill(colsum_.begin(), colsum_.end(), 0.f);
  std::fill(base_.begin(), base_.end(), 0.f);
  std::fill(exemplar_.begin(), exemplar_.end(), 0);
  have_r_ = false;
  a_current_ = true;
}

double AffinityPropagation::MedianSimilarity() const {
  if (g_.sim.empty()) return 0.0;
  // A deterministic sample of at most ~1M edges.
  const std::size_t stride = std::max<std::size_t>(1, g_.sim.size() / (1u << 20));
  std::vector<float> sample;
  for (std::size_t e = 0; e < g_.sim.size(); e += stride) sample.push_back(g_.sim[e]);
  std::nth_element(sample.begin(), sample.begin() + sample.size() / 2, sample.end());
  return sample[sample.size() / 2];
}

double AffinityPropagation::MinSimilarity() const {
  if (g_.sim.empty()) return 0.0;
  return *std::min_element(g_.sim.begin(), g_.sim.end());
}

// One sweep over all rows. update_a: availabilities from the current responsibilities (their
// column sums in colsum_ / base_), then the exemplar decision; update_r: responsibilities from
// the availabilities, scattered into the column sums of the next sweep.
AffinityPropagation::PassStats AffinityPropagation::Pass(double preference,
                                                         bool update_a,
                                                         bool update_r,
                                                         double scale) {
  const std::size_t n = g_.n;
  const float lam = static_cast<float>(opt_.damping);
  const float mix = 1.f - lam;
  const float p = static_cast<float>(preference);
  const double cap = 4.0 * (max_abs_sim_ + std::abs(preference)) + 1.0;
  const float fscale = static_cast<float>(scale);
  std::vector<PassStats>& stats = stats_;
  std::fill(stats.begin(), stats.end(), PassStats{});
  const std::size_t chunks = (n + kRowChunk - 1) / kRowChunk;
  static const RowKernels kernels = ChooseKernels();
  const float fcap = static_cast<float>(cap);
  std::vector<std::vector<float>>& scratch = scratch_;
  pool_->ParallelForWorker(chunks, [&](std::size_t c, int w) {
    std::int64_t* acc = acc_.data() + static_cast<std::size_t>(w) * n;
    PassStats& st = stats[static_cast<std::size_t>(w)];
    std::vector<float>& v = scratch[static_cast<std::size_t>(w)];
    const std::size_t i1 = std::min(n, (c + 1) * kRowChunk);
    for (std::size_t i = c * kRowChunk; i < i1; ++i) {
      const std::uint64_t b = g_.row_begin[i];
      const std::size_t len = static_cast<std::size_t>(g_.row_begin[i + 1] - b);
      const std::uint32_t* col = g_.col.data() + b;
      const float* s = g_.sim.data() + b;
      float* r = r_.data() + b;
      float* a = a_.data() + b;
      if (update_a) {
        kernels.availability(col, r, a, base_.data(), len, lam, mix);
        adiag_[i] = lam * adiag_[i] + mix * colsum_[i];
        const std::uint8_t is_ex = rdiag_[i] + adiag_[i] > 0.f ? 1 : 0;
        st.changed += is_ex != exemplar_[i];
        st.exemplars += is_ex;
        exemplar_[i] = is_ex;
      }
      if (!update_r) continue;
      if (len == 0) {
        rdiag_[i] = kForcedExemplar;
        continue;
      }
      if (v.size() < len) v.resize(len);
      Top2 t = kernels.top2(a, s, v.data(), len);
      // The diagonal (a(i,i) + p) competes too; len stands for it.
      const float diag = adiag_[i] + p;
      if (diag > t.max1) {
        t = {diag, len, t.max1};
      } else if (diag > t.max2) {
        t.max2 = diag;
      }
      const float r_arg = t.arg < len ? r[t.arg] : 0.f;
      kernels.responsibility(s, r, len, lam, mix, t.max1);
      if (t.arg < len) r[t.arg] = lam * r_arg + mix * (s[t.arg] - t.max2);
      // Few responsibilities are positive: skip blocks of 16 without one (a vectorised test);
      // within a block, branch-free (adding 0 is cheaper than a mispredicted sign).
      for (std::size_t e0 = 0; e0 < len; e0 += 16) {
        const std::size_t e1 = std::min(len, e0 + 16);
        if (e1 - e0 == 16) {
          int positive = 0;
          for (int t = 0; t < 16; ++t) positive |= r[e0 + t] > 0.f;
          if (!positive) continue;
        }
        for (std::size_t e = e0; e < e1; ++e)
          acc[col[e]] += static_cast<std::int64_t>(std::clamp(r[e], 0.f, fcap) * fscale);
      }
      rdiag_[i] = lam * rdiag_[i] + mix * (p - (t.arg == len ? t.max2 : t.max1));
    }
  });
  if (update_r) {
    // Column sums for the next sweep (fixed point: exact and order-independent).
    pool_->ParallelFor(chunks, [&](std::size_t c) {
      const std::size_t k1 = std::min(n, (c + 1) * kRowChunk);
      for (std::size_t k = c * kRowChunk; k < k1; ++k) {
        std::int64_t sum = 0;
        for (int w = 0; w < jobs_; ++w) {
          std::int64_t& v = acc_[static_cast<std::size_t>(w) * n + k];
          sum += v;
          v = 0;
        }
        colsum_[k] = static_cast<float>(static_cast<double>(sum) / scale);
        base_[k] = rdiag_[k] + colsum_[k];
      }
    });
  }
  PassStats total;
  for (const auto& s : stats) {
    total.exemplars += s.exemplars;
    total.changed += s.changed;
  }
  return total;
}

AffinityPropagationResult AffinityPropagation::Run(double preference,
                                                   Progress* progress,
                                                   int probe_band,
                                                   int probe_window) {
  if (!std::isfinite(preference))
    ThrowInvalid("AffinityPropagation::Run: preference must be finite");
  const auto start = std::chrono::steady_clock::now();
  const std::size_t n = g_.n;
  AffinityPropagationResult out;
  out.preference = preference;
  // Fixed-point scale: a power of two such that max_in_degree * cap * scale < 2^62.
  const double cap = 4.0 * (max_abs_sim_ + std::abs(preference)) + 1.0;
  const double limit =
      std::ldexp(1.0, 62) / (cap * static_cast<double>(std::max<std::size_t>(1, max_in_degree_)));
  const double scale = std::ldexp(1.0, static_cast<int>(std::floor(std::log2(limit))));

  int stable = 0;
  for (int t = 1;; ++t) {
    const bool do_a = t > 1 || (have_r_ && !a_current_);
    const bool do_r = t <= opt_.max_iterations;
    const PassStats st = Pass(preference, do_a, do_r, scale);
    if (do_r) {
      have_r_ = true;
      a_current_ = false;
    }
    if (do_a && !do_r) a_current_ = true;
    if (t == 1) continue;  // the first decision follows the first full iteration
    if (progress) progress->Advance();
    stable = st.changed == 0 ? stable + 1 : 1;
    const int done = t - 1;  // completed (r, a) iterations
    out.exemplar_counts.push_back(static_cast<int>(st.exemplars));
    if (stable >= opt_.convergence_iterations && st.exemplars > 0) {
      out.iterations = done;
      out.converged = true;
      break;
    }
    const int window = probe_window > 0 ? probe_window : opt_.convergence_iterations;
    if (probe_band >= 0 && done >= window && st.exemplars > 0 && do_r) {
      const auto last = out.exemplar_counts.end();
      const auto [lo, hi] = std::minmax_element(last - window, last);
      if (*hi - *lo <= probe_band) {
        out.iterations = done;
        out.stopped_as_probe = true;
        break;
      }
    }
    if (!do_r) {
      out.iterations = done;
      break;
    }
  }
  // Exemplars and labels.
  for (std::size_t i = 0; i < n; ++i)
    if (exemplar_[i]) out.exemplars.push_back(static_cast<std::uint32_t>(i));
  if (out.exemplars.empty() && n > 0) {
    // Degenerate (oscillation): the single most self-responsible point.
    std::size_t best = 0;
    for (std::size_t i = 1; i < n; ++i)
      if (rdiag_[i] + adiag_[i] > rdiag_[best] + adiag_[best]) best = i;
    out.exemplars.push_back(static_cast<std::uint32_t>(best));
    out.converged = false;
  }
  std::vector<int> cluster_of(n, -1);
  for (std::size_t c = 0; c < out.exemplars.size(); ++c)
    cluster_of[out.exemplars[c]] = static_cast<int>(c);
  out.labels.assign(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    if (cluster_of[i] >= 0) {
      out.labels[i] = cluster_of[i];
      continue;
    }
    float best = -std::numeric_limits<float>::infinity();
    for (std::uint64_t e = g_.row_begin[i]; e < g_.row_begin[i + 1]; ++e) {
      const int c = cluster_of[g_.col[e]];
      if (c >= 0 && (g_.sim[e] > best || (g_.sim[e] == best && c < out.labels[i]))) {
        best = g_.sim[e];
        out.labels[i] = c;
      }
    }
    if (out.labels[i] < 0) ++out.unlabelled;
  }
  out.seconds = Seconds(start);
  return out;
}

namespace {

// The search on one message state from x = log(-p) = x0; slope0 (< 0) is the expected
// d log(clusters) / dx for the first extrapolation.
void SearchOn(AffinityPropagation& ap,
              const PreferenceSearchOptions& search,
              double x0,
              double slope0,
              Progress* progress,
              PreferenceSearchResult* out) {
  const int target = search.target_clusters;
  const int tol = static_cast<int>(std::floor(target * search.tolerance));
  const double log_target = std::log(static_cast<double>(target));
  double x = x0;
  struct Point {
    double x;
    double logc;
  };
  std::optional<Point> many, few;  // closest known points above / below the target
  std::optional<Point> last;
  std::size_t best_dev = std::numeric_limits<std::size_t>::max();
  for (int run = 0; run < search.max_runs; ++run) {
    if (!search.warm_start) ap.Reset();
    const int band = search.probe_runs ? std::max(1, tol / 2) : -1;
    AffinityPropagationResult res = ap.Run(-std::exp(x), progress, band, search.probe_window);
    out->runs.push_back({res.preference,
                         static_cast<int>(res.exemplars.size()),
                         res.iterations,
                         res.converged,
                         res.stopped_as_probe,
                         res.seconds});
    if (res.stopped_as_probe && std::abs(static_cast<int>(res.exemplars.size()) - target) <= tol) {
      // Close enough: continue this run (same preference, its messages) to convergence.
      res = ap.Run(res.preference, progress);
      out->runs.push_back({res.preference,
                           static_cast<int>(res.exemplars.size()),
                           res.iterations,
                           res.converged,
                           false,
                           res.seconds});
    }
    const int clusters = static_cast<int>(res.exemplars.size());
    const std::size_t dev = static_cast<std::size_t>(std::abs(clusters - target));
    if (dev < best_dev) {
      best_dev = dev;
      out->best = std::move(res);
    }
    if (static_cast<int>(dev) <= tol) break;
    const Point pt{x, std::log(std::max(0.5, static_cast<double>(clusters)))};
    if (clusters > target && (!many || pt.x > many->x)) many = pt;
    if (clusters < target && (!few || pt.x < few->x)) few = pt;
    double next;
    if (many && few) {
      const double lo = many->x, hi = few->x;
      if (hi - lo < 1e-9) break;
      double t = 0.5;
      if (few->logc < many->logc) t = (many->logc - log_target) / (many->logc - few->logc);
      next = lo + std::clamp(t, 0.1, 0.9) * (hi - lo);
    } else {
      // Extrapolate with the slope of the last two runs (clusters ~ (-p)^slope), else slope0.
      double slope = slope0;
      // A count that no longer moves with the preference is a floor (every point's nearest
      // exemplar must be one of its k neighbours) or a ceiling: the target is out of reach.
      if (last && std::abs(pt.x - last->x) >= 0.5 &&
          std::abs(std::exp(pt.logc) - std::exp(last->logc)) <= std::max(1, tol))
        break;
      if (last && std::abs(pt.x - last->x) > 1e-9) {
        const double s = (pt.logc - last->logc) / (pt.x - last->x);
        if (s < -0.05) slope = std::max(s, -20.0);
      }
      const double step = std::clamp((log_target - pt.logc) / slope, -4.0, 4.0);
      next = x + (std::abs(step) < 0.01 ? std::copysign(0.01, step) : step);
    }
    last = pt;
    x = next;
  }
  out->reached = best_dev <= static_cast<std::size_t>(tol);
}

// d log(clusters) / d log(-p) from the two runs nearest the target on either side (or the
// last two), clamped to [-20, -0.05]; fallback when there is no usable pair.
double SlopeOf(const std::vector<PreferenceRun>& runs, int target, double fallback) {
  const PreferenceRun* above = nullptr;
  const PreferenceRun* below = nullptr;
  for (const PreferenceRun& r : runs) {
    if (r.clusters <= 0 || r.preference >= 0) continue;
    if (r.clusters >= target && (!above || r.clusters < above->clusters)) above = &r;
    if (r.clusters < target && (!below || r.clusters > below->clusters)) below = &r;
  }
  if (!above || !below) return fallback;
  const double dx = std::log(-below->preference) - std::log(-above->preference);
  if (std::abs(dx) < 1e-9) return fallback;
  const double s = (std::log(below->clusters) - std::log(above->clusters)) / dx;
  return s < -0.05 ? std::max(s, -20.0) : fallback;
}

}  // namespace

PreferenceSearchResult SearchPreference(SparseSimilarity graph,
                                        const PreferenceSearchOptions& search,
                                        const AffinityPropagationOptions& options,
                                        Progress* progress) {
  search.Validate();
  PreferenceSearchResult out;
  const int target = search.target_clusters;
  // Subsample: at least subsample_points_per_cluster points per cluster, at most half.
  std::optional<double> start_x;
  double slope0 = -1.0;
  if (search.subsample > 0 && graph.n > 0) {
    const double need = static_cast<double>(search.subsample_points_per_cluster) * target /
                        static_cast<double>(graph.n);
    const double f = std::max(search.subsample, need);
    if (f <= 0.5) {
      SparseSimilarity sub = InducedSubgraph(graph, f, search.subsample_seed);
      // Exact fraction kept: the preference scales with it.
      const double kept = static_cast<double>(sub.n) / static_cast<double>(graph.n);
      PreferenceSearchOptions inner = search;
      inner.subsample = 0;
      PreferenceSearchResult placed = SearchPreference(std::move(sub), inner, options, progress);
      out.subsample_fraction = kept;
      out.subsample_points = placed.best.labels.size();
      out.subsample_runs = placed.runs;
      if (placed.best.preference < 0) {
        start_x = std::log(-placed.best.preference / kept);
        slope0 = SlopeOf(placed.runs, target, slope0);
      }
    }
  }
  AffinityPropagation ap(std::move(graph), options);
  if (!start_x) {
    // x = log(-p): larger x, more negative preference, fewer clusters.
    const double median = ap.MedianSimilarity();
    start_x = std::log(std::max({-median, -ap.MinSimilarity() * 1e-3, 1e-12}));
  }
  SearchOn(ap, search, *start_x, slope0, progress, &out);
  return out;
}

}  // namespace capgrasp
