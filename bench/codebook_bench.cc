// Codebook construction (seed paper II-C: 234,081 features, 500 neighbours each, affinity
// propagation to ~1500 words), on synthetic features drawn to look like SIFT: clustered
// (3,000 prototypes of sparse non-negative gradient histograms, Zipf-sized clusters), noisy,
// then normalised as SIFT is (unit length, clipped at 0.2, renormalised, x 512, saturated to
// uint8). Reported: wall time (one iteration), the exact kNN's share, clusters reached against
// the target, preference runs and iterations, whether the chosen run converged, and the
// process's peak resident memory (getrusage ru_maxrss; a running maximum, so run one size per
// process for a clean figure: --benchmark_filter=BM_Codebook/234000).
// Sizes: 5,000 .. 234,000 features (CI: --benchmark_filter='BM_Codebook/5000|BM_Knn/20000').
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "capgrasp/features/codebook.h"
#include "capgrasp/features/nearest.h"

namespace {

std::vector<std::uint8_t> SiftLikeFeatures(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  constexpr int kPrototypes = 3000;
  std::vector<std::vector<float>> proto(kPrototypes, std::vector<float>(128));
  std::gamma_distribution<float> gamma(0.6f, 1.0f);
  for (auto& p : proto)
    for (float& v : p) v = (rng() % 3 == 0) ? gamma(rng) : 0.f;
  // Zipf-like cluster sizes: prototype t with weight 1 / (t + 10).
  std::vector<double> cdf(kPrototypes);
  double total = 0;
  for (int t = 0; t < kPrototypes; ++t) cdf[t] = (total += 1.0 / (t + 10));
  std::uniform_real_distribution<double> u(0.0, total);
  std::normal_distribution<float> noise(0.f, 0.35f);
  std::vector<std::uint8_t> out(n * 128);
  std::vector<float> f(128);
  for (std::size_t i = 0; i < n; ++i) {
    const int t = static_cast<int>(std::lower_bound(cdf.begin(), cdf.end(), u(rng)) - cdf.begin());
    double norm = 0;
    for (int d = 0; d < 128; ++d) {
      f[d] = std::max(0.f, proto[std::min(t, kPrototypes - 1)][d] + noise(rng) * 0.5f);
      norm += double(f[d]) * f[d];
    }
    norm = std::sqrt(std::max(norm, 1e-12));
    double norm2 = 0;
    for (int d = 0; d < 128; ++d) {
      f[d] = std::min(0.2f, static_cast<float>(f[d] / norm));
      norm2 += double(f[d]) * f[d];
    }
    norm2 = std::sqrt(std::max(norm2, 1e-12));
    for (int d = 0; d < 128; ++d)
      out[i * 128 + d] = static_cast<std::uint8_t>(std::clamp(std::lround(f[d] / norm2 * 512), 0l, 255l));
  }
  return out;
}

double PeakRssMiB() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;  // Linux: KiB
}

void BM_Codebook(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const int knn = static_cast<int>(state.range(1));
  const int target = static_cast<int>(state.range(2));
  const auto features = SiftLikeFeatures(n, 1);
  capgrasp::Codebook cb;
  for (auto _ : state) {
    cb = capgrasp::BuildCodebook(features, {.target_words = target, .knn = knn, .jobs = 2});
  }
  state.counters["features"] = static_cast<double>(n);
  state.counters["target"] = target;
  state.counters["clusters"] = cb.size();
  state.counters["runs"] = cb.stats.preference_runs;
  state.counters["iterations"] = cb.stats.iterations;
  state.counters["converged"] = cb.stats.converged;
  state.counters["knn_s"] = cb.stats.knn_seconds;
  state.counters["total_s"] = cb.stats.seconds;
  state.counters["unlabelled"] = static_cast<double>(cb.stats.unlabelled);
  state.counters["peak_rss_MiB"] = PeakRssMiB();
}
BENCHMARK(BM_Codebook)
    ->Args({5000, 50, 100})
    ->Args({20000, 100, 300})
    ->Args({60000, 500, 500})
    ->Args({234000, 500, 1500})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

// The exact kNN alone (brute force, blocked AVX2 kernel): pairs per second.
void BM_Knn(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const int knn = static_cast<int>(state.range(1));
  const int jobs = static_cast<int>(state.range(2));
  const auto points = capgrasp::FloatRows::FromBytes(SiftLikeFeatures(n, 2), 128);
  for (auto _ : state) benchmark::DoNotOptimize(capgrasp::KNearest(points, knn, jobs));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n * n));
  state.counters["peak_rss_MiB"] = PeakRssMiB();
}
BENCHMARK(BM_Knn)
    ->Args({20000, 500, 1})
    ->Args({20000, 500, 2})
    ->Args({60000, 500, 2})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

// k-means for comparison (the option, not the default).
void BM_KMeansCodebook(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const int target = static_cast<int>(state.range(1));
  const auto features = SiftLikeFeatures(n, 1);
  capgrasp::Codebook cb;
  for (auto _ : state)
    cb = capgrasp::BuildCodebook(features, {.method = capgrasp::CodebookMethod::kKMeans,
                                            .target_words = target,
                                            .max_iterations = 30,
                                            .jobs = 2});
  state.counters["iterations"] = cb.stats.iterations;
  state.counters["peak_rss_MiB"] = PeakRssMiB();
}
BENCHMARK(BM_KMeansCodebook)->Args({20000, 300})->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
