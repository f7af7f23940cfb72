// The grasp experiment's figures (capgrasp-eval grasping and grasping-report): the share of
// models grasped within the first n candidates per view set, its mean over the view sets and
// the standard deviation between them, as records, table rows, JSON and a plot like the seed
// paper's Figure 3. Pure functions; thread-safe.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace capgrasp::eval_cli {

struct GraspingRecord {
  std::string variant;         // "cross-test", "random", ...
  std::string analysis;        // "static", "dynamic", "static-direct"
  std::vector<double> mean;    // [n - 1]: share of models grasped within the first n
  std::vector<double> stddev;  // sample standard deviation between view sets (0 for one set)
  int view_sets = 0;
  int queries = 0;  // over all view sets
};

// first[v][m]: for view set v and model m, the 1-based position of the first successful
// candidate, 0 for none. count: how many positions (n = 1..count).
GraspingRecord SummariseFirstSuccess(const std::string& variant,
                                     const std::string& analysis,
                                     const std::vector<std::vector<int>>& first,
                                     int count);

std::string FormatRecordRow(const GraspingRecord& r);  // fixed-width, mean +- std per n
nlohmann::json RecordJson(const GraspingRecord& r);
// Throws Error(kInvalidInput) naming the missing field.
GraspingRecord RecordFromJson(const nlohmann::json& j);

// The paper's Figure 3 points (section IV): 77% static and 83% dynamic within the first 2
// candidates, 90% within the first 4 for both; NaN where the paper gives no figure.
double PaperFigure3(const std::string& analysis, int n);

// Static and dynamic curves of `variant` (the run's main one; "cross-test" in runs from before
// the fit ranking) with error bars, and the paper's published points.
void WriteFigure3Png(const std::filesystem::path& path,
                     const std::vector<GraspingRecord>& records,
                     const std::string& release_label,
                     std::size_t models,
                     int view_sets,
                     const std::string& variant = "cross-test");

double Median(std::vector<double> v);  // NaN for none
double Mean(const std::vector<double>& v);

}  // namespace capgrasp::eval_cli
