// capgrasp-eval grasping: the seed paper's grasp experiment (its section IV and Figure 3) with
// ablations (grasping_eval.cc), and capgrasp-eval grasping-report, the Markdown page of one or
// more of its runs (grasping_report.cc).
#pragma once

#include <string>
#include <vector>

namespace capgrasp::eval_cli {

extern const char* const kGraspingUsage;
extern const char* const kGraspingReportUsage;
// Run the experiment / write the report; throw capgrasp::UsageError for bad flags,
// capgrasp::Error otherwise.
int RunGrasping(const std::vector<std::string>& argv);
int RunGraspingReport(const std::vector<std::string>& argv);

}  // namespace capgrasp::eval_cli
