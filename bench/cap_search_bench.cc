// One query cap against many models' CapSets (seed paper eq. 1 + eq. 4): 1,500-bit bags, 60
// caps per model, ~200 codewords per cap (a Cap_pi of 12 views x ~24 features, overlapping).
// The index is one contiguous bit array; a query is one AND + popcount pass over every cap.
// Target: 100,000 caps (1,667 models) in at most 5 ms per query (single thread).
// caps_per_second counts caps compared. Also eq. 2 (a query CapSet of 60 caps) against the
// psb-subset size (200 models). BM_WeightedCapSearch: the same query with idf word weights
// (features/weighted_distance.h, an option beyond the paper), to set beside BM_CapSearch.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "capgrasp/features/bag.h"
#include "capgrasp/features/weighted_distance.h"

namespace {

constexpr int kBits = 1500;

capgrasp::Bag RandomCap(std::mt19937_64& rng, int set_bits) {
  capgrasp::Bag b(kBits);
  for (int t = 0; t < set_bits; ++t) b.Set(static_cast<int>(rng() % kBits));
  return b;
}

capgrasp::CapIndex MakeIndex(int models, std::mt19937_64& rng) {
  capgrasp::CapIndex index(kBits);
  for (int m = 0; m < models; ++m) {
    capgrasp::CapSet set;
    set.omega_sr = 3.14159265358979;
    for (int c = 0; c < capgrasp::kNumViews; ++c) set.caps.push_back(RandomCap(rng, 200));
    index.Add(set);
  }
  return index;
}

void BM_CapSearch(benchmark::State& state) {
  const int models = static_cast<int>(state.range(0));
  std::mt19937_64 rng(1);
  const capgrasp::CapIndex index = MakeIndex(models, rng);
  std::vector<capgrasp::Bag> queries;
  for (int q = 0; q < 16; ++q) queries.push_back(RandomCap(rng, 200));
  std::size_t q = 0;
  for (auto _ : state) {
    auto res = index.Search(queries[q++ % queries.size()], 10);
    benchmark::DoNotOptimize(res.data());
  }
  const double caps = static_cast<double>(models) * capgrasp::kNumViews;
  state.counters["caps"] = caps;
  state.counters["caps_per_second"] =
      benchmark::Counter(caps * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_CapSearch)->Arg(200)->Arg(1667)->Arg(5000)->Unit(benchmark::kMillisecond);

void BM_WeightedCapSearch(benchmark::State& state) {
  const int models = static_cast<int>(state.range(0));
  std::mt19937_64 rng(1);
  std::vector<capgrasp::CapSet> sets;
  for (int m = 0; m < models; ++m) {
    capgrasp::CapSet set;
    set.omega_sr = 3.14159265358979;
    for (int c = 0; c < capgrasp::kNumViews; ++c) set.caps.push_back(RandomCap(rng, 200));
    sets.push_back(std::move(set));
  }
  std::vector<capgrasp::Bag> all;
  for (const auto& s : sets) all.insert(all.end(), s.caps.begin(), s.caps.end());
  capgrasp::CapDistanceOptions options;
  options.weights = capgrasp::IdfWeights(all);
  capgrasp::WeightedCapIndex index(options);
  for (const auto& s : sets) index.Add(s);
  std::vector<capgrasp::Bag> queries;
  for (int q = 0; q < 16; ++q) queries.push_back(RandomCap(rng, 200));
  std::size_t q = 0;
  for (auto _ : state) {
    auto res = index.DistancesTo(queries[q++ % queries.size()]);
    benchmark::DoNotOptimize(res.data());
  }
  const double caps = static_cast<double>(models) * capgrasp::kNumViews;
  state.counters["caps"] = caps;
  state.counters["caps_per_second"] =
      benchmark::Counter(caps * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_WeightedCapSearch)->Arg(1667)->Unit(benchmark::kMillisecond);

void BM_CapSetSearch(benchmark::State& state) {
  const int models = static_cast<int>(state.range(0));
  std::mt19937_64 rng(2);
  const capgrasp::CapIndex index = MakeIndex(models, rng);
  capgrasp::CapSet query;
  for (int c = 0; c < capgrasp::kNumViews; ++c) query.caps.push_back(RandomCap(rng, 200));
  for (auto _ : state) {
    auto res = index.MatchAll(query);
    benchmark::DoNotOptimize(res.data());
  }
}
BENCHMARK(BM_CapSetSearch)->Arg(200)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
