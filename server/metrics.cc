#include "metrics.h"

#include <cstdio>
#include <sstream>

namespace capgrasp::server {

Metrics::Metrics() : buckets_{0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30} {}

void Metrics::Observe(Histogram& h, double seconds) {
  if (h.counts.empty()) h.counts.assign(buckets_.size(), 0);
  for (std::size_t i = 0; i < buckets_.size(); ++i)
    if (seconds <= buckets_[i]) {
      ++h.counts[i];
      break;
    }
  h.sum += seconds;
  ++h.count;
}

void Metrics::CountRequest(const std::string& route, int status, double seconds) {
  std::lock_guard lock(mutex_);
  ++requests_[{route, status}];
  Observe(latency_[route], seconds);
}

void Metrics::ObserveStages(const plan::StageTimes& t) {
  std::lock_guard lock(mutex_);
  const std::pair<const char*, double> stages[] = {{"segmentation", t.segmentation_ms},
                                                   {"query_cap", t.query_cap_ms},
                                                   {"search", t.search_ms},
                                                   {"prepare", t.prepare_ms},
                                                   {"align", t.align_ms},
                                                   {"transfer", t.transfer_ms},
                                                   {"crosstest", t.crosstest_ms},
                                                   {"scan_check", t.scan_check_ms},
                                                   {"total", t.total_ms}};
  for (const auto& [name, ms] : stages) Observe(stages_[name], ms / 1000.0);
}

std::string Metrics::Text(const plan::ModelCacheStats& cache) const {
  std::lock_guard lock(mutex_);
  std::ostringstream o;
  auto histogram = [&](const std::string& name,
                       const std::string& label,
                       const std::string& value,
                       const Histogram& h) {
    std::uint64_t cumulative = 0;
    for (std::size_t i = 0; i < buckets_.size(); ++i) {
      cumulative += h.counts.empty() ? 0 : h.counts[i];
      char le[32];
      std::snprintf(le, sizeof le, "%g", buckets_[i]);
      o << name << "_bucket{" << label << "=\"" << value << "\",le=\"" << le << "\"} " << cumulative
        << "\n";
    }
    o << name << "_bucket{" << label << "=\"" << value << "\",le=\"+Inf\"} " << h.count << "\n";
    o << name << "_sum{" << label << "=\"" << value << "\"} " << h.sum << "\n";
    o << name << "_count{" << label << "=\"" << value << "\"} " << h.count << "\n";
  };
  o << "# HELP capgrasp_http_requests_total HTTP requests by route and status.\n"
    << "# TYPE capgrasp_http_requests_total counter\n";
  for (const auto& [key, n] : requests_)
    o << "capgrasp_http_requests_total{route=\"" << key.first << "\",status=\"" << key.second
      << "\"} " << n << "\n";
  o << "# HELP capgrasp_http_request_duration_seconds Request latency by route.\n"
    << "# TYPE capgrasp_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : latency_)
    histogram("capgrasp_http_request_duration_seconds", "route", route, h);
  o << "# HELP capgrasp_pipeline_stage_seconds Grasp-plan pipeline time per stage.\n"
    << "# TYPE capgrasp_pipeline_stage_seconds histogram\n";
  for (const auto& [stage, h] : stages_)
    histogram("capgrasp_pipeline_stage_seconds", "stage", stage, h);
  o << "# HELP capgrasp_model_cache_hits_total Prepared-model cache hits.\n"
    << "# TYPE capgrasp_model_cache_hits_total counter\n"
    << "capgrasp_model_cache_hits_total " << cache.hits << "\n"
    << "# HELP capgrasp_model_cache_misses_total Models prepared on demand.\n"
    << "# TYPE capgrasp_model_cache_misses_total counter\n"
    << "capgrasp_model_cache_misses_total " << cache.misses << "\n"
    << "# HELP capgrasp_model_cache_evictions_total Prepared models evicted (LRU).\n"
    << "# TYPE capgrasp_model_cache_evictions_total counter\n"
    << "capgrasp_model_cache_evictions_total " << cache.evictions << "\n"
    << "# HELP capgrasp_model_cache_resident_models Prepared models in memory.\n"
    << "# TYPE capgrasp_model_cache_resident_models gauge\n"
    << "capgrasp_model_cache_resident_models " << cache.resident_models << "\n"
    << "# HELP capgrasp_model_cache_resident_bytes Estimated memory of the prepared models.\n"
    << "# TYPE capgrasp_model_cache_resident_bytes gauge\n"
    << "capgrasp_model_cache_resident_bytes " << cache.resident_bytes << "\n"
    << "# HELP capgrasp_model_cache_budget_bytes The prepared models' memory budget.\n"
    << "# TYPE capgrasp_model_cache_budget_bytes gauge\n"
    << "capgrasp_model_cache_budget_bytes " << cache.budget_bytes << "\n"
    << "# HELP capgrasp_model_cache_cold_seconds_max Longest preparation of one model.\n"
    << "# TYPE capgrasp_model_cache_cold_seconds_max gauge\n"
    << "capgrasp_model_cache_cold_seconds_max " << cache.cold_seconds_max << "\n";
  return o.str();
}

}  // namespace capgrasp::server
