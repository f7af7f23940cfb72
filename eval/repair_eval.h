// capgrasp-eval repair: what ingest's mesh repair does to a collection and what it costs
// (repair_eval.cc).
#pragma once

#include <string>
#include <vector>

namespace capgrasp::eval_cli {

extern const char* const kRepairUsage;
// Runs the measurement; throws capgrasp::UsageError for bad flags, capgrasp::Error otherwise.
int RunRepair(const std::vector<std::string>& argv);

}  // namespace capgrasp::eval_cli
