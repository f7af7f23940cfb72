#include "grasping_summary.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "capgrasp/eval/plot.h"
#include "capgrasp/util/error.h"

namespace capgrasp::eval_cli {

GraspingRecord SummariseFirstSuccess(const std::string& variant,
                                     const std::string& analysis,
                                     const std::vector<std::vector<int>>& first,
                                     int count) {
  GraspingRecord r;
  r.variant = variant;
  r.analysis = analysis;
  std::vector<std::vector<double>> shares(count);  // [n - 1][view set]
  for (const std::vector<int>& set : first) {
    if (set.empty()) continue;
    ++r.view_sets;
    r.queries += static_cast<int>(set.size());
    for (int n = 1; n <= count; ++n) {
      const auto hits =
          std::count_if(set.begin(), set.end(), [n](int f) { return f >= 1 && f <= n; });
      shares[n - 1].push_back(static_cast<double>(hits) / set.size());
    }
  }
  for (int n = 0; n < count; ++n) {
    const std::vector<double>& s = shares[n];
    const double mean = Mean(s);
    double var = 0;
    for (double x : s) var += (x - mean) * (x - mean);
    r.mean.push_back(s.empty() ? 0.0 : mean);
    r.stddev.push_back(s.size() > 1 ? std::sqrt(var / (s.size() - 1)) : 0.0);
  }
  return r;
}

std::string FormatRecordRow(const GraspingRecord& r) {
  char head[64];
  std::snprintf(head, sizeof head, "%-23s %-15s", r.variant.c_str(), r.analysis.c_str());
  std::string row = head;
  for (std::size_t n = 0; n < r.mean.size(); ++n) {
    char cell[32];
    std::snprintf(cell, sizeof cell, " %.3f +- %.3f ", r.mean[n], r.stddev[n]);
    row += cell;
  }
  return row;
}

nlohmann::json RecordJson(const GraspingRecord& r) {
  return {{"variant", r.variant},
          {"analysis", r.analysis},
          {"within_first", r.mean},
          {"stddev", r.stddev},
          {"view_sets", r.view_sets},
          {"queries", r.queries}};
}

GraspingRecord RecordFromJson(const nlohmann::json& j) {
  for (const char* field :
       {"variant", "analysis", "within_first", "stddev", "view_sets", "queries"})
    if (!j.contains(field)) ThrowInvalid(std::string("grasping record: no field '") + field + "'");
  GraspingRecord r;
  r.variant = j["variant"].get<std::string>();
  r.analysis = j["analysis"].get<std::string>();
  r.mean = j["within_first"].get<std::vector<double>>();
  r.stddev = j["stddev"].get<std::vector<double>>();
  r.view_sets = j["view_sets"].get<int>();
  r.queries = j["queries"].get<int>();
  if (r.mean.size() != r.stddev.size())
    ThrowInvalid("grasping record '" + r.variant + "': within_first and stddev differ in length");
  return r;
}

double PaperFigure3(const std::string& analysis, int n) {
  if (n == 2 && analysis == "static") return 0.77;
  if (n == 2 && analysis == "dynamic") return 0.83;
  if (n == 4 && (analysis == "static" || analysis == "dynamic")) return 0.90;
  return std::numeric_limits<double>::quiet_NaN();
}

void WriteFigure3Png(const std::filesystem::path& path,
                     const std::vector<GraspingRecord>& records,
                     const std::string& release_label,
                     std::size_t models,
                     int view_sets,
                     const std::string& variant) {
  std::vector<eval::PlotCurve> curves;
  int count = 5;
  for (const char* analysis : {"static", "dynamic"})
    for (const GraspingRecord& r : records)
      if (r.variant == variant && r.analysis == analysis) {
        eval::PlotCurve c;
        // The main variant's name spells out every default: too long for a legend.
        const bool main = variant.find("(default)") != std::string::npos;
        c.label =
            std::string(analysis) + " (" + (main ? std::string("the defaults") : variant) + ")";
        count = static_cast<int>(r.mean.size());
        for (std::size_t n = 0; n < r.mean.size(); ++n) {
          c.recall.push_back(static_cast<double>(n + 1));
          c.precision.push_back(r.mean[n]);
          c.error.push_back(r.stddev[n]);
        }
        curves.push_back(std::move(c));
      }
  for (const char* analysis : {"static", "dynamic"}) {
    eval::PlotCurve c;
    c.label = std::string("paper, ") + analysis;
    for (int n : {2, 4}) {
      c.recall.push_back(n);
      c.precision.push_back(PaperFigure3(analysis, n));
    }
    curves.push_back(std::move(c));
  }
  eval::PlotOptions o;
  o.title = "Grasped within the first n candidates: " + release_label + ", " +
            std::to_string(models) + " models x " + std::to_string(view_sets) + " view sets";
  o.x_label = "n (candidates, ranked)";
  o.y_label = "Share of models grasped";
  o.x_min = 1;
  o.x_max = std::max(2, count);
  o.x_ticks = std::max(1, count - 1);
  o.x_decimals = 0;
  eval::WritePrecisionRecallPng(path, curves, o);
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

double Mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
}

}  // namespace capgrasp::eval_cli
