// capgrasp-plan-replay: the load benchmark's scans (load_scans.h, the same as capgrasp-load
// posts) run through the server's request path in process, without HTTP: the multipart parts
// parsed (serve/request.h), plan::QueryGrasps on a plan pool with every model prepared, the
// answer made (serve/response.h). Prints the per-stage means and the latency percentiles as
// JSON; --answers writes each scan's answer without its times (one JSON line per scan), so two
// builds' answers on the same scans can be compared. For profiling (perf) and answer checks;
// the latency target is measured over HTTP (capgrasp-load).
//   capgrasp-plan-replay --db RELEASE [--scans N] [--repeat R] [--plan-threads T]
//                        [--crosstest stored|live] [--k N] [--single-view] [--answers FILE]
//                        [--reuse-alignment]
#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>

#include "capgrasp/plan/grasp_release.h"
#include "capgrasp/plan/pipeline.h"
#include "capgrasp/serve/request.h"
#include "capgrasp/serve/response.h"
#include "capgrasp/store/release_store.h"
#include "capgrasp/util/cli_args.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/thread_pool.h"
#include "load_scans.h"

namespace {

using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr const char* kUsage =
    R"(usage: capgrasp-plan-replay --db RELEASE [--scans N] [--repeat R] [--plan-threads T]
                            [--crosstest stored|live] [--k N] [--single-view] [--answers FILE]
                            [--reuse-alignment]

Runs the load benchmark's scans (those capgrasp-load posts) through the server's request path
in process (parse, plan::QueryGrasps on a pool of T threads, answer), every model prepared
first, R passes over N scans (defaults 20, 1, 2), and prints the per-stage mean times and
latency percentiles as JSON. --answers FILE: each scan's answer of the first pass without its
times, one JSON line per scan. --reuse-alignment: a neighbour's second bracketing instance
refined from the first's pose (PlanOptions::reuse_alignment).
Exit status: 0, 1 for an error, 2 for a usage error.
)";

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--help") {
      std::cout << kUsage;
      return 0;
    }
  try {
    const capgrasp::CliArgs args = capgrasp::ParseCliArgs(
        std::vector<std::string>(argv + 1, argv + argc),
        {"--db", "--scans", "--repeat", "--plan-threads", "--crosstest", "--k", "--answers"},
        {"--single-view", "--reuse-alignment"});
    const std::string db = args.Required("--db");
    const int num_scans =
        args.Has("--scans") ? capgrasp::IntArg(*args.Get("--scans"), "--scans", 1, 10000) : 20;
    const int repeat =
        args.Has("--repeat") ? capgrasp::IntArg(*args.Get("--repeat"), "--repeat", 1, 1000) : 1;
    const int threads = args.Has("--plan-threads")
                            ? capgrasp::IntArg(*args.Get("--plan-threads"), "--plan-threads", 1, 64)
                            : 2;
    const std::string crosstest = args.Get("--crosstest").value_or("stored");

    std::vector<capgrasp::bench::LoadScan> scans;
    {
      auto store = capgrasp::store::ReleaseStore::OpenReadOnly(db);
      scans = capgrasp::bench::RenderLoadScans(store, num_scans, args.Has("--single-view"));
    }
    const capgrasp::plan::GraspRelease release(capgrasp::plan::OpenReleaseFile(db));
    capgrasp::plan::ModelCache cache(release, std::size_t{16} << 30);
    cache.Prewarm();
    capgrasp::ThreadPool pool(threads);
    const capgrasp::serve::Limits limits;

    std::ofstream answers;
    if (auto path = args.Get("--answers")) {
      answers.open(*path);
      if (!answers)
        throw capgrasp::Error(capgrasp::ErrorKind::kIo, "--answers: cannot write " + *path);
    }
    std::vector<double> latencies;
    std::map<std::string, double> stage_sums;
    int runs = 0;
    for (int pass = 0; pass < repeat; ++pass) {
      for (capgrasp::bench::LoadScan& scan : scans) {
        scan.request["crosstest"] = crosstest;
        if (auto k = args.Get("--k")) scan.request["k"] = std::stoi(*k);
        const std::string request = scan.request.dump();
        const auto t0 = Clock::now();
        std::map<std::string, capgrasp::serve::Part> parts;
        parts["request"] = {"application/json", request};
        for (std::size_t p = 0; p < scan.pngs.size(); ++p)
          parts["depth" + std::to_string(p)] = {"image/png", scan.pngs[p]};
        capgrasp::serve::PlanRequest r = capgrasp::serve::ParseMultipartRequest(parts, limits);
        if (args.Has("--reuse-alignment")) r.options.reuse_alignment = true;
        const capgrasp::plan::PlanResult result = capgrasp::plan::QueryGrasps(
            release, cache, r.images, r.options, pool.size() > 1 ? &pool : nullptr);
        Json answer = capgrasp::serve::PlanResultJson(result, release, r.frame_id);
        const std::string body = answer.dump();
        latencies.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        ++runs;
        for (const auto& [stage, v] : answer["times_ms"].items())
          stage_sums[stage] += v.get<double>();
        if (pass == 0 && answers.is_open()) {
          answer.erase("times_ms");
          answer["scanned_model_id"] = scan.model_id;
          answers << answer.dump() << "\n";
        }
      }
    }
    Json out = {{"scans", scans.size()},
                {"runs", runs},
                {"plan_threads", threads},
                {"crosstest", crosstest},
                {"reuse_alignment", args.Has("--reuse-alignment")},
                {"p50_ms", capgrasp::bench::LatencyPercentile(latencies, 0.50)},
                {"p90_ms", capgrasp::bench::LatencyPercentile(latencies, 0.90)},
                {"p99_ms", capgrasp::bench::LatencyPercentile(latencies, 0.99)},
                {"max_ms", capgrasp::bench::LatencyPercentile(latencies, 1.0)}};
    Json stages = Json::object();
    for (const auto& [stage, sum] : stage_sums) stages[stage] = sum / std::max(1, runs);
    out["mean_stage_ms"] = stages;
    std::cout << out.dump(2) << std::endl;
    return 0;
  } catch (const capgrasp::UsageError& e) {
    std::cerr << "capgrasp-plan-replay: " << e.message << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "capgrasp-plan-replay: " << e.what() << "\n";
    return 1;
  }
}
