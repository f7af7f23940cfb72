// A scan query's first steps, the query cap and the alignment's scan source, two ways: per call
// (each builds its own depth images, object masks and points, the cap keeps its canonical views
// and points: the query path before frames were prepared once) and prepared (PrepareScanFrames
// once, shared by both, the caller's Embree device, no debug payloads). Four noisy 640 x 480
// sensor frames of a box (the ring at pi), sphere framing, 64 random words.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "capgrasp/align/aligner.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/geometry/mesh.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/query/scan_cap.h"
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
      const capgrasp::QueryCap q =
          capgrasp::BuildQueryCap(frames, scan.quantiser, options, &device);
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

}  // namespace

BENCHMARK_MAIN();
