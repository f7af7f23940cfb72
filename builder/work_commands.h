// capgrasp-build's work-directory commands (plan, shard, codebook, merge, run): flags onto
// release::WorkOptions and the plan's stored build flags onto BuildOptions; the work is
// release/cluster.h's.
#pragma once

#include <string>
#include <vector>

namespace capgrasp::build_cli {

bool IsWorkCommand(const std::string& command);
// Runs `command` with the arguments after it; returns the exit status (0 done, 1 failed or
// incomplete, 2 usage error).
int RunWorkCommand(const std::string& command, const std::vector<std::string>& args);

}  // namespace capgrasp::build_cli
