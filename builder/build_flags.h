// capgrasp-build's build flags: the list of those taking a value and their mapping onto
// BuildOptions, shared by the plain build and the work-directory plan (work_commands.h), whose
// later steps parse the plan's stored flags with the same code.
#pragma once

#include <string>
#include <vector>

#include "capgrasp/release/builder.h"
#include "capgrasp/util/cli_args.h"

namespace capgrasp::build_cli {

// Every build flag that takes a value (--input is repeatable).
const std::vector<std::string>& BuildValuedFlags();

// Maps the build flags of `args` onto `options`; an error names the flag (UsageError).
void MapBuildFlags(const CliArgs& args, release::BuildOptions& options);

// options.Validate(), its message completed with the flag that sets the field at fault
// (UsageError).
void ValidateNamingFlags(const release::BuildOptions& options);

}  // namespace capgrasp::build_cli
