// The query server's Prometheus metrics (text exposition format 0.0.4): requests counted by
// route and status, request latency per route and pipeline stage times as histograms in
// seconds, the model cache's counters. Thread-safe: every member takes one mutex.
#pragma once

#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "capgrasp/plan/grasp_release.h"
#include "capgrasp/plan/pipeline.h"

namespace capgrasp::server {

class Metrics {
 public:
  Metrics();
  void CountRequest(const std::string& route, int status, double seconds);
  void ObserveStages(const plan::StageTimes& times);
  // The text of GET /metrics, with the cache's current counters.
  std::string Text(const plan::ModelCacheStats& cache) const;

 private:
  struct Histogram {
    std::vector<std::uint64_t> counts;  // per bucket (cumulative when printed)
    double sum = 0;
    std::uint64_t count = 0;
  };
  void Observe(Histogram& h, double seconds);
  std::vector<double> buckets_;
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, int>, std::uint64_t> requests_;
  std::map<std::string, Histogram> latency_;  // by route
  std::map<std::string, Histogram> stages_;   // by stage
};

}  // namespace capgrasp::server
