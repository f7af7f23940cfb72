// The load benchmark's scans: sensor scans of a release's own models, each in a seeded random
// pose (a ring of 5 frames of 640 x 480 at Omega = pi, as capgrasp-eval's scan mode renders
// them, or one frame), as a grasp-plan request JSON and one 16-bit PNG per frame. Scan s is of
// model (s * 7919) mod the model count with seed 1000 + s, so capgrasp-load (over HTTP) and
// capgrasp-plan-replay (in process) post the same scans. Pure functions: thread-safe.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/store/release_store.h"

namespace capgrasp::bench {

struct LoadScan {
  std::int64_t model_id = 0;  // the model scanned
  nlohmann::json request;     // images[] with camera_info, camera_to_world and part "depthI"
  std::vector<std::string> pngs;
};

LoadScan RenderLoadScan(const Mesh& mesh,
                        const MeshStats& stats,
                        std::uint64_t seed,
                        bool single_view);

// Scans 0 .. count-1 of the release.
std::vector<LoadScan> RenderLoadScans(store::ReleaseStore& release, int count, bool single_view);

// The p-quantile (nearest rank) of latencies; 0 for none.
double LatencyPercentile(std::vector<double> v, double p);

}  // namespace capgrasp::bench
