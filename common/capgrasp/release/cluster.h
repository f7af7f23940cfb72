// Releases beyond one machine: capgrasp-build's work-directory mode. A plan fixes the model
// list (the sorted sources; plan id = position + 1), the parameters and the shard count K. Each
// per-model step then runs for shard k of K (models by plan id, ShardSpec::Owns) into a shard
// file of its own, written in a local directory and moved into the work directory when finished
// (SQLite's WAL needs a local filesystem; finished shard files are read with immutable=1). The
// codebook is trained once over every shard's training features (each model's training views,
// a rule of the model alone), neighbours read every shard's bags, and the merge writes the one
// release, numbering models and instances as a single-machine build does. The release's rows
// are those of a plain build of the same inputs and parameters, for any K and any finishing
// order of the shards.
//
// Steps and their files (DIR the work directory):
//   plan             DIR/plan.json
//   models   (per k) ingest, render, features, grasps   -> DIR/shards/models.k-of-K.db
//   codebook (once)  over every models file              -> DIR/codebook.db
//   bags     (per k) the shard's bags                    -> DIR/shards/bags.k-of-K.db
//   pairs    (per k) neighbours over every shard's bags, cross-tests -> DIR/shards/pairs.k-of-K.db
//   merge    (once)  every bags and pairs file and the codebook      -> the release file
// A step whose file exists is done (rerunning it does nothing); a step killed midway resumes
// from its local file when rerun on the same machine (as a local build resumes), else starts
// over. RunWorkAll chains the steps with file barriers in the work directory (mpirun,
// Kubernetes indexed Jobs); schedulers with dependencies (Slurm's afterok) run them one by one.
//
// Functions of the files they name; two processes must not run the same step of the same shard
// at once (one launcher task per shard).
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "capgrasp/release/builder.h"

namespace capgrasp::release {

// "k/K" (0 <= k < K); throws Error(kInvalidInput) naming the text.
ShardSpec ParseShardSpec(std::string_view text);

// The shard a launcher gave this process, from its environment, in this order: Open MPI
// (OMPI_COMM_WORLD_RANK / _SIZE), Slurm job arrays (SLURM_ARRAY_TASK_ID minus
// SLURM_ARRAY_TASK_MIN / SLURM_ARRAY_TASK_COUNT), Kubernetes indexed Jobs (JOB_COMPLETION_INDEX),
// AWS Batch array jobs (AWS_BATCH_JOB_ARRAY_INDEX). A launcher that gives no count (the last
// two) takes `count` (the plan's K); one that gives another count than `count` is refused,
// naming both. Empty when no launcher variable is set. `source` names the variable used.
struct LauncherShard {
  ShardSpec shard;
  std::string source;
};
using EnvLookup = std::function<const char*(const char*)>;
std::optional<LauncherShard> ShardFromEnvironment(const EnvLookup& env, int count);

struct WorkPlan {
  int shards = 1;
  // The build flags the plan was made with (--input and --classes made absolute): every later
  // step parses them into its BuildOptions, so no step can be given other parameters.
  std::vector<std::string> build_args;
  std::string parameters_json;      // ParametersJson(options)
  std::string sources_json;         // the inputs' canonical paths (release.sources_json)
  std::string inputs_json;          // DescribeInputsJson (release.inputs_json), hashed once here
  std::vector<std::string> models;  // source paths in plan-id order (id = index + 1)
  std::string plan_id;              // SHA-256 of all of the above
};

// Discovers the sources, describes the inputs and writes DIR/plan.json (atomically). An
// existing plan with the same content is kept; one with other content is refused
// (Error(kInvalidInput) naming the file): a work directory holds one release.
WorkPlan WritePlan(const BuildOptions& options,
                   int shards,
                   const std::vector<std::string>& build_args,
                   const std::filesystem::path& work_dir);
// Throws Error(kIo) naming a missing plan, Error(kInvalidInput) a malformed one.
WorkPlan ReadPlan(const std::filesystem::path& work_dir);

enum class WorkStep { kModels, kCodebook, kBags, kPairs, kMerge };
// "models", "codebook", "bags", "pairs", "merge"; throws Error(kInvalidInput) naming others.
WorkStep ParseWorkStep(std::string_view name);
std::string_view WorkStepName(WorkStep step);

struct WorkOptions {
  std::filesystem::path work_dir;
  // Where shard files are built before they are moved into the work directory: a local disk.
  std::filesystem::path local_dir;
  // This process's shard (count = the plan's K for every step, the once-only ones too);
  // RunWorkAll: shard 0 also runs the codebook and the merge.
  ShardSpec shard;
  std::optional<std::filesystem::path> out;  // the merge's release file
  double poll_seconds = 0.2;                 // RunWorkAll's barrier polling
};

// Runs one step. `options` are the plan's (parsed from plan.build_args; jobs and quiet the
// caller's) and must give the plan's parameters (else Error(kInvalidInput)). A step whose inputs
// (earlier steps' files) are missing throws Error(kInvalidInput) naming the first missing file.
// The report's `complete` says whether the step's file was written.
BuildReport RunWorkStep(WorkStep step,
                        const BuildOptions& options,
                        const WorkPlan& plan,
                        const WorkOptions& work);

// Every step for work.shard, waiting for the other shards' files between steps (shard 0 also
// runs the codebook and the merge). A shard that fails leaves DIR/shards/STEP.k-of-K.failed
// with the error (removed when it is rerun); waiting shards then fail naming it.
BuildReport RunWorkAll(const BuildOptions& options, const WorkPlan& plan, const WorkOptions& work);

}  // namespace capgrasp::release
