// capgrasp-eval alignment: the alignment benchmark of issue 5 (alignment_eval.cc).
#pragma once

#include <string>
#include <vector>

namespace capgrasp::eval_cli {

extern const char* const kAlignmentUsage;
// Runs the benchmark; throws capgrasp::UsageError for bad flags, capgrasp::Error otherwise.
int RunAlignment(const std::vector<std::string>& argv);

}  // namespace capgrasp::eval_cli
