// A scan query's first steps, the query cap and the alignment's scan source, two ways: per call
// (each builds its own depth images, object masks and points, the cap keeps its canonical views
// and points: the query path before frames were prepared once) and prepared (PrepareScanFrames
// once, shared by both, no debug payloads). Four noisy 640 x 480
// sensor frames of a box (the ring at pi), sphere framing, 64 random words.
//
// BM_SearchAndVerify: the search (eq. 1, own model left out) plus the geometric verification of
// its top K (align/verify.h) and the hub correction (weight 0.1) by the release's fit priors when
// it stores them (align/fit_priors.h) against a real release, as the server runs them
// (GraspRelease, ModelCache prewarmed), on one core: scans of 20 of its models (the ring of 5 at
// pi, noise on, the eval's sensor), CPU time per query, median and 90th percentile as counters. The
// release is $CAPGRASP_BENCH_RELEASE (e.g. a psb-subset release); without it the benchmark says so
// and skips.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <random>
#include <vector>

#include "capgrasp/align/aligner.h"
#include "capgrasp/align/fit_priors.h"
#include "capgrasp/align/verify.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/geometry/mesh.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/plan/grasp_release.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/query/scan_cap.h"
#include "capgrasp/util/error.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/sensor.h"

namespace {

struct Scan {
  std::vector<capgrasp::DepthFrame> frames;
  capgrasp::Quantiser quantiser;
};

Scan MakeScan(const capgrasp::EmbreeDevice& device) {
  const capgrasp::Mesh box = capgrasp::MakeBox({0.2, 0.12, 0.08});
  const capgrasp::EmbreeScene scene(device, box);
  const capgrasp::PinholeIntrinsics k;
  std::vector<capgrasp::DepthFrame> frames;
  int seed = 1;
  for (const Eigen::Vector3d& dir : capgrasp::RingCameraDirections(
           Eigen::Vector3d(0.5, 0.3, 0.8).normalized(), capgrasp::SolidAngle::kPi)) {
    const Eigen::Isometry3d pose = capgrasp::LookAt(0.7 * dir, Eigen::Vector3d::Zero());
    capgrasp::SensorNoise noise;
    noise.enabled = true;
    noise.seed = static_cast<std::uint64_t>(seed++);
    frames.push_back({capgrasp::RenderSensorView(scene, k, pose, noise, 1), k, pose});
  }
  capgrasp::Codebook cb;
  cb.words = capgrasp::FloatRows(64, 128);
  std::mt19937 rng(3);
  for (float& x : cb.words.data) x = static_cast<float>(rng() % 60);
  return {std::move(frames), capgrasp::Quantiser(cb)};
}

// Arg 0: per call; 1: prepared once.
void BM_ScanQueryAndSource(benchmark::State& state) {
  const capgrasp::EmbreeDevice device("threads=1");
  const Scan scan = MakeScan(device);
  capgrasp::QueryCapOptions options;
  options.framing = capgrasp::Framing::kSphere;
  const bool prepared = state.range(0) == 1;
  options.keep_debug = !prepared;
  for (auto _ : state) {
    if (prepared) {
      const capgrasp::ScanFrames frames = capgrasp::PrepareScanFrames(scan.frames);
      const capgrasp::QueryCap q = capgrasp::BuildQueryCap(frames, scan.quantiser, options);
      const capgrasp::align::AlignSource s = capgrasp::align::ScanSource(frames, q);
      benchmark::DoNotOptimize(s.points.size());
    } else {
      const capgrasp::QueryCap q = capgrasp::BuildQueryCap(scan.frames, scan.quantiser, options);
      const capgrasp::align::AlignSource s = capgrasp::align::ScanSource(scan.frames, q);
      benchmark::DoNotOptimize(s.points.size());
    }
  }
}
BENCHMARK(BM_ScanQueryAndSource)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

double ThreadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

struct ReleaseQueries {
  std::unique_ptr<capgrasp::plan::GraspRelease> release;
  std::unique_ptr<capgrasp::plan::ModelCache> cache;
  struct Query {
    int own = -1;  // index into release->models()
    capgrasp::QueryCap cap;
    capgrasp::align::AlignSource source;
  };
  std::vector<Query> queries;
};

// The release's models, prepared, and 20 scans of models spread over it (every n/20-th).
const ReleaseQueries* LoadReleaseQueries() {
  static const std::unique_ptr<ReleaseQueries> loaded = []() -> std::unique_ptr<ReleaseQueries> {
    const char* path = std::getenv("CAPGRASP_BENCH_RELEASE");
    if (!path || !*path) return nullptr;
    auto r = std::make_unique<ReleaseQueries>();
    r->release =
        std::make_unique<capgrasp::plan::GraspRelease>(capgrasp::plan::OpenReleaseFile(path));
    r->cache = std::make_unique<capgrasp::plan::ModelCache>(*r->release, std::size_t{16} << 30);
    r->cache->Prewarm();
    const auto& models = r->release->models();
    const std::size_t step = std::max<std::size_t>(1, models.size() / 20);
    const capgrasp::PinholeIntrinsics k;
    for (std::size_t m = 0; m < models.size() && r->queries.size() < 20; m += step) {
      const capgrasp::Mesh mesh = r->release->reader().LoadMesh(models[m].model_id);
      const capgrasp::MeshStats stats = capgrasp::ComputeMeshStats(mesh);
      const capgrasp::EmbreeScene scene(r->cache->device(), mesh);
      std::vector<capgrasp::DepthFrame> frames;
      std::uint64_t seed = 1 + m;
      for (const Eigen::Vector3d& dir :
           capgrasp::RingCameraDirections(stats.obb.axes.col(0), capgrasp::SolidAngle::kPi)) {
        const double distance = std::max(0.7, stats.sphere_radius_m + 0.2);
        const Eigen::Isometry3d pose = capgrasp::LookAt(
            stats.sphere_center + distance * dir.normalized(), stats.sphere_center);
        capgrasp::SensorNoise noise;
        noise.enabled = true;
        noise.seed = seed++;
        frames.push_back({capgrasp::RenderSensorView(scene, k, pose, noise, 1), k, pose});
      }
      try {
        const capgrasp::ScanFrames scan = capgrasp::PrepareScanFrames(frames);
        ReleaseQueries::Query q;
        q.own = static_cast<int>(m);
        q.cap = capgrasp::BuildQueryCap(scan, r->release->quantiser(), r->release->query_options());
        q.source = capgrasp::align::ScanSource(scan, q.cap);
        r->queries.push_back(std::move(q));
      } catch (const capgrasp::Error&) {
        // A model seen edge-on with no object pixels: not a query.
      }
    }
    return r;
  }();
  return loaded.get();
}

// Arg: K (0: the search alone).
void BM_SearchAndVerify(benchmark::State& state) {
  const ReleaseQueries* r = LoadReleaseQueries();
  if (!r) {
    state.SkipWithError("set CAPGRASP_BENCH_RELEASE to a release file (e.g. psb-subset's)");
    return;
  }
  capgrasp::align::VerifyOptions options;
  const int k = static_cast<int>(state.range(0));
  options.top_k = std::max(1, k);
  std::vector<double> ms;
  for (auto _ : state) {
    for (const auto& q : r->queries) {
      const double t0 = ThreadCpuMs();
      const std::vector<capgrasp::CapMatch> matches =
          r->release->Index(q.cap.omega).Search(q.cap.cap, options.top_k, q.own);
      if (k > 0) {
        std::vector<std::shared_ptr<const capgrasp::plan::PreparedModel>> held;
        std::vector<const capgrasp::align::AlignModel*> aligners;
        for (const auto& m : matches) {
          held.push_back(r->cache->Get(r->release->models()[m.model].model_id));
          aligners.push_back(&held.back()->align);
        }
        auto verified = capgrasp::align::Rerank(
            capgrasp::align::MakeVerifySource(q.source, options), matches, aligners, options);
        // The hub correction by the release's fit priors, as the server applies it when asked
        // (hub_weight 0.1).
        if (const auto* priors = r->release->Priors(q.cap.omega))
          capgrasp::align::HubCorrect(
              verified, *priors, q.own, 0.1, capgrasp::align::HubForm::kZScore);
        benchmark::DoNotOptimize(verified.data());
      }
      benchmark::DoNotOptimize(matches.data());
      ms.push_back(ThreadCpuMs() - t0);
    }
  }
  std::sort(ms.begin(), ms.end());
  state.counters["queries"] = static_cast<double>(r->queries.size());
  state.counters["models"] = static_cast<double>(r->release->models().size());
  // What a release of 10,000 models would need resident for verification without misses.
  const capgrasp::plan::ModelCacheStats cache = r->cache->Stats();
  state.counters["resident_mb_per_model"] =
      cache.resident_bytes / 1e6 / std::max<double>(1, cache.resident_models);
  state.counters["median_ms"] = ms[ms.size() / 2];
  state.counters["p90_ms"] = ms[ms.size() * 9 / 10];
}
BENCHMARK(BM_SearchAndVerify)
    ->Arg(0)
    ->Arg(10)
    ->Arg(20)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
