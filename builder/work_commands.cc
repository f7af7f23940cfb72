#include "work_commands.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "build_flags.h"
#include "capgrasp/release/cluster.h"
#include "capgrasp/util/cli_args.h"
#include "capgrasp/util/error.h"

namespace capgrasp::build_cli {
namespace fs = std::filesystem;
namespace {

// The plan's copy of the build flags: as given, with --input and --classes absolute, so every
// machine and step reads the same sources whatever its working directory.
std::vector<std::string> StoredBuildArgs(const CliArgs& args) {
  std::vector<std::string> out;
  for (const auto& flag : BuildValuedFlags()) {
    if (flag == "--jobs") continue;  // a property of the machine, not of the release
    if (flag == "--input") {
      for (const auto& v : args.All(flag)) out.insert(out.end(), {flag, fs::absolute(v).string()});
      continue;
    }
    const auto v = args.Get(flag);
    if (!v) continue;
    out.insert(out.end(), {flag, flag == "--classes" ? fs::absolute(*v).string() : *v});
  }
  return out;
}

release::BuildOptions OptionsOfPlan(const release::WorkPlan& plan, const fs::path& work) {
  const CliArgs args = ParseCliArgs(plan.build_args, BuildValuedFlags(), {}, {}, {"--input"});
  release::BuildOptions options;
  MapBuildFlags(args, options);
  options.out = work / "release.db";  // each step sets its own file
  ValidateNamingFlags(options);
  return options;
}

fs::path LocalDir(const CliArgs& args) {
  if (const auto v = args.Get("--local-dir")) return *v;
  for (const char* name : {"CAPGRASP_LOCAL_DIR", "TMPDIR"})
    if (const char* v = std::getenv(name); v && *v) return v;
  return "/tmp";
}

int Plan(const std::vector<std::string>& argv) {
  std::vector<std::string> valued = BuildValuedFlags();
  valued.insert(valued.end(), {"--work", "--shards"});
  const CliArgs args = ParseCliArgs(argv, valued, {"--quiet"}, {}, {"--input"});
  for (const char* flag : {"--out", "--stages"})
    if (args.Has(flag))
      throw UsageError{std::string("plan: ") + flag +
                       " is not a plan option (every stage runs; merge takes --out)"};
  const fs::path work = args.Required("--work");
  const int shards = IntArg(args.Required("--shards"), "--shards", 1, 1 << 20);
  release::BuildOptions options;
  MapBuildFlags(args, options);
  options.out = work / "release.db";
  ValidateNamingFlags(options);
  const auto plan = release::WritePlan(options, shards, StoredBuildArgs(args), work);
  std::printf("plan %s: %zu models in %d shards, %s\n",
              plan.plan_id.substr(0, 12).c_str(),
              plan.models.size(),
              plan.shards,
              (work / "plan.json").c_str());
  return 0;
}

int Step(const std::string& command, const std::vector<std::string>& argv) {
  const CliArgs args = ParseCliArgs(
      argv, {"--work", "--step", "--shard", "--local-dir", "--jobs", "--out"}, {"--quiet"});
  release::WorkOptions work;
  work.work_dir = args.Required("--work");
  work.local_dir = LocalDir(args);
  const auto plan = release::ReadPlan(work.work_dir);
  release::BuildOptions options = OptionsOfPlan(plan, work.work_dir);
  if (const auto v = args.Get("--jobs")) options.jobs = IntArg(*v, "--jobs", 1, 1 << 16);
  options.quiet = args.Has("--quiet");
  const bool per_shard = command == "shard" || command == "run";
  work.shard = release::ShardSpec{0, plan.shards};
  if (per_shard) {
    if (const auto v = args.Get("--shard")) {
      work.shard = release::ParseShardSpec(*v);
    } else if (const auto env = release::ShardFromEnvironment(
                   [](const char* name) { return std::getenv(name); }, plan.shards)) {
      work.shard = env->shard;
    } else {
      throw UsageError{command +
                       ": no shard: give --shard k/K or run under a launcher that sets "
                       "OMPI_COMM_WORLD_RANK, SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX or "
                       "AWS_BATCH_JOB_ARRAY_INDEX"};
    }
  } else if (args.Has("--shard")) {
    throw UsageError{command + ": runs once for every shard; --shard is not an option"};
  }
  if (command == "merge" || command == "run")
    work.out = args.Required("--out");
  else if (args.Has("--out"))
    throw UsageError{command + ": --out is for merge and run (the release file)"};
  release::BuildReport report;
  if (command == "run") {
    report = release::RunWorkAll(options, plan, work);
  } else {
    const release::WorkStep step = command == "shard"
                                       ? release::ParseWorkStep(args.Required("--step"))
                                       : release::ParseWorkStep(command);
    if (command == "shard" &&
        (step == release::WorkStep::kCodebook || step == release::WorkStep::kMerge))
      throw UsageError{"shard --step: models, bags or pairs (codebook and merge run once)"};
    report = release::RunWorkStep(step, options, plan, work);
  }
  std::fputs(report.Text().c_str(), stdout);
  return report.complete ? 0 : 1;
}

}  // namespace

bool IsWorkCommand(const std::string& command) {
  return command == "plan" || command == "shard" || command == "codebook" || command == "merge" ||
         command == "run";
}

int RunWorkCommand(const std::string& command, const std::vector<std::string>& args) {
  try {
    return command == "plan" ? Plan(args) : Step(command, args);
  } catch (const UsageError& e) {
    std::fprintf(
        stderr, "capgrasp-build %s: %s (see --help)\n", command.c_str(), e.message.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "capgrasp-build %s: %s\n", command.c_str(), e.what());
    return 1;
  }
}

}  // namespace capgrasp::build_cli
