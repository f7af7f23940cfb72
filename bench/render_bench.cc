// Ray-casting throughput of the model views: the 60 views at 256 x 256 of the YCB mug
// (025_mug, ~16k triangles), each view framed on the mug's bounding sphere as the builder frames
// it. items_per_second counts rays cast (every pixel casts one, hit or miss); rays_per_core
// divides by the threads used. The baseline beside the packets is single rays (rtcIntersect1).
// With jobs > 1 the 60 views are spread over the threads (as RenderModelViews does).
// rays_per_cpu_s divides by the CPU time of all threads: the per-core rate even on a shared
// machine. A robust=0 row shows the cost of RTC_SCENE_FLAG_ROBUST.
//
// Needs ../shared/data (or $CAPGRASP_SHARED_DATA); skips with a message when it is absent.
#include <benchmark/benchmark.h>
#include <time.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "capgrasp/geometry/load.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/util/parallel.h"
#include "capgrasp/views/depth_render.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/model_views.h"
#include "capgrasp/views/viewpoints.h"

namespace {

constexpr int kResolution = 256;
constexpr const char* kMugPath = "ycb/025_mug/model.obj";

std::filesystem::path SharedData() {
  if (const char* env = std::getenv("CAPGRASP_SHARED_DATA"); env && *env) return env;
  return CAPGRASP_DEFAULT_SHARED_DATA;
}

struct MugViews {
  std::optional<capgrasp::EmbreeScene> scene;       // robust build (the library default)
  std::optional<capgrasp::EmbreeScene> scene_fast;  // without RTC_SCENE_FLAG_ROBUST
  capgrasp::MeshStats stats;
  std::vector<capgrasp::ViewFrame> frames;
  std::string skip;  // non-empty: why the benchmarks cannot run
};

// Loaded once on first use and only read afterwards.
const MugViews& Mug() {
  static const MugViews mug = [] {
    MugViews m;
    const std::filesystem::path path = SharedData() / kMugPath;
    if (!std::filesystem::exists(path)) {
      m.skip = "shared data not found: " + path.string() + " (set CAPGRASP_SHARED_DATA)";
      return m;
    }
    const capgrasp::Mesh mesh = capgrasp::LoadMesh(path);
    m.stats = capgrasp::ComputeMeshStats(mesh);
    m.scene.emplace(mesh);
    m.scene_fast.emplace(mesh, capgrasp::EmbreeSceneOptions{.robust = false});
    for (const auto& dir : capgrasp::ViewDirections()) {
      m.frames.push_back(capgrasp::FrameModelView(
          m.stats.center_of_mass, m.stats.max_vertex_distance_m, dir, {.resolution = kResolution}));
    }
    return m;
  }();
  return mug;
}

// CPU seconds used by all threads of the process: rays per CPU second is the per-core rate
// even when other processes share the cores.
double ProcessCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

// Args: packet width (0 = native widest, 1 = single rays), jobs, robust (1) or not (0).
void BM_SixtyViews(benchmark::State& state) {
  const MugViews& mug = Mug();
  if (!mug.skip.empty()) {
    state.SkipWithError(mug.skip.c_str());
    return;
  }
  const int packet_width = static_cast<int>(state.range(0));
  const int jobs = static_cast<int>(state.range(1));
  const capgrasp::EmbreeScene& scene = state.range(2) ? *mug.scene : *mug.scene_fast;
  std::vector<int> hits(capgrasp::kNumViews, 0);
  const double cpu_start = ProcessCpuSeconds();
  for (auto _ : state) {
    capgrasp::ParallelFor(capgrasp::kNumViews, jobs, [&](std::size_t i) {
      const capgrasp::DepthImage image =
          capgrasp::RenderDepth(scene,
                                mug.frames[i].intrinsics,
                                mug.frames[i].camera_to_world,
                                {.jobs = 1, .packet_width = packet_width});
      hits[i] = image.CountHits();
      benchmark::DoNotOptimize(image.depth.data());
    });
  }
  const double rays_per_iteration = double(capgrasp::kNumViews) * kResolution * kResolution;
  const double rays = rays_per_iteration * static_cast<double>(state.iterations());
  state.SetItemsProcessed(static_cast<int64_t>(rays));
  const double cpu = ProcessCpuSeconds() - cpu_start;
  state.counters["rays_per_core"] = benchmark::Counter(rays / jobs, benchmark::Counter::kIsRate);
  state.counters["rays_per_cpu_s"] = cpu > 0 ? rays / cpu : 0;
  long total_hits = 0;
  for (int h : hits) total_hits += h;
  state.counters["hit_share"] = total_hits / rays_per_iteration;
  const int width = packet_width == 0 ? scene.native_packet_width() : packet_width;
  state.SetLabel(
      (width == 1 ? std::string("rtcIntersect1") : "rtcIntersect" + std::to_string(width)) +
      (state.range(2) ? ", robust" : ", not robust") + ", " +
      std::to_string(scene.num_triangles()) + " triangles");
}

// The whole RenderModelViews call (rays + 8-bit images + masks), for the overhead around rays.
void BM_RenderModelViews(benchmark::State& state) {
  const MugViews& mug = Mug();
  if (!mug.skip.empty()) {
    state.SkipWithError(mug.skip.c_str());
    return;
  }
  const int jobs = static_cast<int>(state.range(0));
  const double cpu_start = ProcessCpuSeconds();
  for (auto _ : state) {
    auto views = capgrasp::RenderModelViews(*mug.scene,
                                            mug.stats.center_of_mass,
                                            mug.stats.max_vertex_distance_m,
                                            {.resolution = kResolution, .jobs = jobs});
    benchmark::DoNotOptimize(views.data());
  }
  const double rays = double(capgrasp::kNumViews) * kResolution * kResolution *
                      static_cast<double>(state.iterations());
  state.SetItemsProcessed(static_cast<int64_t>(rays));
  const double cpu = ProcessCpuSeconds() - cpu_start;
  state.counters["rays_per_core"] = benchmark::Counter(rays / jobs, benchmark::Counter::kIsRate);
  state.counters["rays_per_cpu_s"] = cpu > 0 ? rays / cpu : 0;
}

void SweepWidthsAndJobs(benchmark::internal::Benchmark* b) {
  b->ArgNames({"packet", "jobs", "robust"});
  const int all = capgrasp::HardwareJobs();
  for (int width : {1, 0, 4, 8, 16}) {
    b->Args({width, 1, 1});
    if (all > 1) b->Args({width, all, 1});
  }
  b->Args({1, 1, 0});
  b->Args({0, 1, 0});
}

void SweepJobs(benchmark::internal::Benchmark* b) {
  b->ArgName("jobs");
  b->Arg(1);
  if (capgrasp::HardwareJobs() > 1) b->Arg(capgrasp::HardwareJobs());
}

BENCHMARK(BM_SixtyViews)->Apply(SweepWidthsAndJobs)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderModelViews)->Apply(SweepJobs)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
