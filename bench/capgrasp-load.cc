// capgrasp-load: the query server's load benchmark client, a separate process on loopback.
// Renders sensor scans of the release's own models (load_scans.h: each in a seeded random pose,
// a ring of 5 frames of 640 x 480 at Omega = pi, or one frame for --single-view), posts them to a
// running capgrasp-serve and reports latency percentiles, throughput, errors and the answers' mean
// per-stage times as JSON on stdout.
//   capgrasp-load --db RELEASE [--server URL] [--clients N] [--duration-s S | --requests N]
//                 [--scans N] [--crosstest stored|live] [--single-view] [--token-file F]
#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "capgrasp/store/release_store.h"
#include "capgrasp/util/cli_args.h"
#include "capgrasp/util/error.h"
#include "load_scans.h"

// clang-format off
#include <httplib.h>  // last: its <resolv.h> defines _res, which breaks Eigen after it
// clang-format on

namespace {

using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

}  // namespace

constexpr const char* kUsage =
    R"(usage: capgrasp-load --db RELEASE [--server URL] [--clients N] [--duration-s S]
                     [--requests N] [--scans N] [--crosstest stored|live] [--k N]
                     [--single-view] [--token-file FILE]

Posts sensor scans of the release's own models (seeded random poses; a ring of 5 frames of
640 x 480 at Omega = pi, or one frame with --single-view) to a running capgrasp-serve from
N client threads, for S seconds or N requests in all, and prints latency percentiles,
throughput, errors and the answers' mean per-stage times as JSON.
  --server URL   default http://127.0.0.1:8080      --scans N   distinct scans (default 20)
  --clients N    concurrent clients (default 1)      --requests N   (default 50)
  --duration-s S run for S seconds instead           --k N   nearest models (server default)
  --crosstest M  stored (default) or live            --token-file F   bearer token
Exit status: 0 when every request got a 200, 1 otherwise, 2 for a usage error.
)";

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--help") {
      std::cout << kUsage;
      return 0;
    }
  try {
    const capgrasp::CliArgs args =
        capgrasp::ParseCliArgs(std::vector<std::string>(argv + 1, argv + argc),
                               {"--db",
                                "--server",
                                "--clients",
                                "--duration-s",
                                "--requests",
                                "--scans",
                                "--crosstest",
                                "--token-file",
                                "--k"},
                               {"--single-view"});
    const std::string server = args.Get("--server").value_or("http://127.0.0.1:8080");
    const int clients =
        args.Has("--clients") ? capgrasp::IntArg(*args.Get("--clients"), "--clients", 1, 256) : 1;
    const int duration = args.Has("--duration-s")
                             ? capgrasp::IntArg(*args.Get("--duration-s"), "--duration-s", 1, 3600)
                             : 0;
    const int requests = args.Has("--requests")
                             ? capgrasp::IntArg(*args.Get("--requests"), "--requests", 1, 1000000)
                             : 50;
    const int num_scans =
        args.Has("--scans") ? capgrasp::IntArg(*args.Get("--scans"), "--scans", 1, 10000) : 20;
    const std::string crosstest = args.Get("--crosstest").value_or("stored");
    std::string token;
    if (auto t = args.Get("--token-file")) {
      std::ifstream f(*t);
      std::getline(f, token);
    }

    // Scans of seeded models of the release, rendered before any request is timed.
    auto release = capgrasp::store::ReleaseStore::OpenReadOnly(args.Required("--db"));
    std::vector<capgrasp::bench::LoadScan> scans =
        capgrasp::bench::RenderLoadScans(release, num_scans, args.Has("--single-view"));
    for (capgrasp::bench::LoadScan& scan : scans) {
      scan.request["crosstest"] = crosstest;
      if (auto k = args.Get("--k")) scan.request["k"] = std::stoi(*k);
    }

    std::mutex mutex;
    std::vector<double> latencies;
    std::map<int, int> statuses;
    std::map<std::string, double> stage_sums;
    int answers = 0, errors = 0;
    std::atomic<int> next{0};
    const auto start = Clock::now();
    const auto end = start + std::chrono::seconds(duration);
    auto worker = [&](int c) {
      httplib::Client client(server);
      client.set_read_timeout(300, 0);
      httplib::Headers headers;
      if (!token.empty()) headers.emplace("Authorization", "Bearer " + token);
      for (;;) {
        const int i = next++;
        if (duration ? Clock::now() >= end : i >= requests) break;
        const capgrasp::bench::LoadScan& scan =
            scans[static_cast<std::size_t>(i + c) % scans.size()];
        httplib::MultipartFormDataItems items = {
            {"request", scan.request.dump(), "", "application/json"}};
        for (std::size_t p = 0; p < scan.pngs.size(); ++p)
          items.push_back({"depth" + std::to_string(p), scan.pngs[p], "d.png", "image/png"});
        const auto t0 = Clock::now();
        auto res = client.Post("/v1/grasp-plans", headers, items);
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        std::lock_guard lock(mutex);
        if (!res) {
          ++errors;
          ++statuses[-1];
          continue;
        }
        ++statuses[res->status];
        if (res->status != 200) {
          ++errors;
          continue;
        }
        latencies.push_back(ms);
        const Json a = Json::parse(res->body, nullptr, false);
        if (a.is_object() && a.contains("times_ms")) {
          ++answers;
          for (const auto& [stage, v] : a["times_ms"].items()) stage_sums[stage] += v.get<double>();
        }
      }
    };
    std::vector<std::thread> threads;
    for (int c = 0; c < clients; ++c) threads.emplace_back(worker, c);
    for (auto& t : threads) t.join();
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();

    Json out = {{"clients", clients},
                {"seconds", seconds},
                {"requests", latencies.size() + errors},
                {"errors", errors},
                {"throughput_per_s", latencies.size() / seconds},
                {"p50_ms", capgrasp::bench::LatencyPercentile(latencies, 0.50)},
                {"p90_ms", capgrasp::bench::LatencyPercentile(latencies, 0.90)},
                {"p99_ms", capgrasp::bench::LatencyPercentile(latencies, 0.99)},
                {"max_ms", capgrasp::bench::LatencyPercentile(latencies, 1.0)},
                {"crosstest", crosstest},
                {"frames", args.Has("--single-view") ? 1 : 5}};
    Json stages = Json::object();
    for (const auto& [stage, sum] : stage_sums) stages[stage] = answers ? sum / answers : 0.0;
    out["mean_stage_ms"] = stages;
    Json by_status = Json::object();
    for (const auto& [s, n] : statuses) by_status[std::to_string(s)] = n;
    out["statuses"] = by_status;
    httplib::Client client(server);
    httplib::Headers headers;
    if (!token.empty()) headers.emplace("Authorization", "Bearer " + token);
    if (auto r = client.Get("/v1/release", headers); r && r->status == 200)
      out["server_cache"] = Json::parse(r->body)["cache"];
    std::cout << out.dump(2) << std::endl;
    return errors == 0 ? 0 : 1;
  } catch (const capgrasp::UsageError& e) {
    std::cerr << "capgrasp-load: " << e.message << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "capgrasp-load: " << e.what() << "\n";
    return 1;
  }
}
