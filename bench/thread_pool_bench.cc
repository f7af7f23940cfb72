// Parallel loops on the caller's ThreadPool against threads started per loop (ParallelFor of
// util/parallel.h, what affinity propagation did twice per iteration), affinity propagation
// itself, and one scan query. BM_AffinityPropagation and BM_QueryCap use only APIs that the tree
// before the pool had too, so the same file measures before and after (build it in both trees
// and run them one after the other); BM_Loop* compares the two loop kinds in one run.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "capgrasp/features/affinity_propagation.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/features/nearest.h"
#include "capgrasp/geometry/mesh.h"
#include "capgrasp/query/scan_cap.h"
#include "capgrasp/util/parallel.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/sensor.h"
#if __has_include("capgrasp/util/thread_pool.h")
#include "capgrasp/util/thread_pool.h"
#define CAPGRASP_HAVE_POOL 1
#endif

namespace {

// A loop of 64 small chunks, the shape of one AP half-sweep on a small graph.
void Chunks(std::vector<double>& out, std::size_t c) {
  double s = 0;
  for (int k = 0; k < 2000; ++k) s += static_cast<double>((c * 2654435761u + k) % 1000);
  out[c] = s;
}

void BM_LoopSpawn(benchmark::State& state) {
  std::vector<double> out(64);
  for (auto _ : state) {
    capgrasp::ParallelFor(out.size(), 2, [&](std::size_t c) { Chunks(out, c); });
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_LoopSpawn)->Unit(benchmark::kMicrosecond);

#ifdef CAPGRASP_HAVE_POOL
void BM_LoopPool(benchmark::State& state) {
  std::vector<double> out(64);
  capgrasp::ThreadPool pool(2);
  for (auto _ : state) {
    pool.ParallelFor(out.size(), [&](std::size_t c) { Chunks(out, c); });
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_LoopPool)->Unit(benchmark::kMicrosecond);
#endif

// Affinity propagation on a 10-neighbour graph of clustered points, 300 iterations, 2 jobs.
capgrasp::SparseSimilarity Graph(std::size_t n) {
  std::mt19937_64 rng(5);
  std::normal_distribution<float> g(0.f, 1.f);
  capgrasp::FloatRows points(n, 8);
  std::vector<std::vector<float>> centres(n / 40, std::vector<float>(8));
  for (auto& c : centres)
    for (float& v : c) v = 10.f * g(rng);
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < 8; ++d) points.row(i)[d] = centres[i % centres.size()][d] + g(rng);
  return capgrasp::SparseSimilarity::FromKnn(capgrasp::KNearest(points, 10, 2));
}

void BM_AffinityPropagation(benchmark::State& state) {
  const capgrasp::SparseSimilarity graph = Graph(static_cast<std::size_t>(state.range(0)));
  int iterations = 0;
  for (auto _ : state) {
    capgrasp::AffinityPropagation ap(
        graph, {.max_iterations = 300, .convergence_iterations = 300, .jobs = 2});
    const auto r = ap.Run(ap.MedianSimilarity());
    iterations = r.iterations;
    benchmark::DoNotOptimize(r.exemplars.data());
  }
  state.counters["iterations"] = iterations;
}
BENCHMARK(BM_AffinityPropagation)->Arg(4000)->Arg(40000)->Unit(benchmark::kMillisecond);

// One scan query: two noisy 640 x 480 sensor frames of a box, quantised on 64 words.
void BM_QueryCap(benchmark::State& state) {
  const capgrasp::Mesh box = capgrasp::MakeBox({0.2, 0.12, 0.08});
  const capgrasp::EmbreeDevice device("threads=1");
  const capgrasp::EmbreeScene scene(device, box);
  const capgrasp::PinholeIntrinsics k;
  std::vector<capgrasp::DepthFrame> frames;
  for (const Eigen::Vector3d& eye :
       {Eigen::Vector3d(0.5, 0.3, 0.4), Eigen::Vector3d(-0.3, 0.5, 0.45)}) {
    const Eigen::Isometry3d pose = capgrasp::LookAt(eye, Eigen::Vector3d::Zero());
    capgrasp::SensorNoise noise;
    noise.enabled = true;
    frames.push_back({capgrasp::RenderSensorView(scene, k, pose, noise, 1), k, pose});
  }
  capgrasp::Codebook cb;
  cb.words = capgrasp::FloatRows(64, 128);
  std::mt19937 rng(3);
  for (float& x : cb.words.data) x = static_cast<float>(rng() % 60);
  const capgrasp::Quantiser quantiser(cb);
  capgrasp::QueryCapOptions options;
  options.framing = capgrasp::Framing::kSphere;
  for (auto _ : state) {
    const capgrasp::QueryCap q = capgrasp::BuildQueryCap(frames, quantiser, options);
    benchmark::DoNotOptimize(q.features);
  }
}
BENCHMARK(BM_QueryCap)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
