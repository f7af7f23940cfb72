#include "capgrasp/release/cluster.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "capgrasp/release/inputs.h"
#include "capgrasp/release/shard_files.h"
#include "capgrasp/release/sources.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/sha256.h"

namespace capgrasp::release {
namespace fs = std::filesystem;
namespace {

std::optional<long long> WholeNumber(std::string_view text) {
  long long v = 0;
  const auto* end = text.data() + text.size();
  const auto [p, ec] = std::from_chars(text.data(), end, v);
  if (ec != std::errc() || p != end) return std::nullopt;
  return v;
}

SourceOptions SourceOptionsOf(const BuildOptions& options) {
  SourceOptions so;
  so.directory_units = options.directory_units;
  so.classes = options.classes;
  return so;
}

std::vector<std::string> SourcePaths(const BuildOptions& options) {
  std::vector<std::string> paths;
  for (const auto& item : DiscoverSources(options.inputs, SourceOptionsOf(options)).items)
    paths.push_back(item.path.string());
  return paths;
}

std::string PlanId(const WorkPlan& p) {
  Sha256 h;
  h.Update(std::to_string(p.shards) + "\n" + p.parameters_json + "\n" + p.sources_json + "\n" +
           p.inputs_json + "\n");
  for (const auto& m : p.models) h.Update(m + "\n");
  return h.HexDigest();
}

nlohmann::json PlanJson(const WorkPlan& p) {
  return {{"format", 1},
          {"plan_id", p.plan_id},
          {"shards", p.shards},
          {"build_args", p.build_args},
          {"parameters_json", p.parameters_json},
          {"sources_json", p.sources_json},
          {"inputs_json", p.inputs_json},
          {"models", p.models}};
}

std::string ShardTag(const ShardSpec& s) {
  return std::to_string(s.index) + "-of-" + std::to_string(s.count);
}

// DIR/shards/STEP.k-of-K.db
fs::path ShardFile(const WorkOptions& work, std::string_view step, const ShardSpec& shard) {
  return work.work_dir / "shards" / (std::string(step) + "." + ShardTag(shard) + ".db");
}

std::vector<fs::path> AllShardFiles(const WorkOptions& work, std::string_view step, int count) {
  std::vector<fs::path> files;
  for (int k = 0; k < count; ++k) files.push_back(ShardFile(work, step, ShardSpec{k, count}));
  return files;
}

fs::path CodebookFile(const WorkOptions& work) { return work.work_dir / "codebook.db"; }

// The local working file of a step: named by the plan, so a rerun on this machine resumes it
// and another work directory's never does.
fs::path LocalFile(const WorkOptions& work, const WorkPlan& plan, const std::string& name) {
  return work.local_dir / ("capgrasp-" + plan.plan_id.substr(0, 12) + "-" + name + ".db");
}

void RequireFiles(const std::vector<fs::path>& files, std::string_view step) {
  for (const auto& f : files)
    if (!fs::exists(f))
      ThrowInvalid("work step " + std::string(step) + ": " + f.string() +
                   " is missing; run the step that writes it first (docs/cluster.md)");
}

BuildReport AlreadyDone(const fs::path& file) {
  BuildReport r;
  r.complete = true;
  r.incomplete_reasons = {};
  r.timings.push_back({"done before: " + file.filename().string(), 0, 0});
  return r;
}

BuildOptions StepOptions(const BuildOptions& options,
                         const WorkPlan& plan,
                         const fs::path& out,
                         std::optional<ShardSpec> shard,
                         std::vector<std::string> stages) {
  BuildOptions o = options;
  o.out = out;
  o.shard = shard;
  o.stages = std::move(stages);
  o.inputs_json = plan.inputs_json;
  return o;
}

// A step's build is done when nothing it owns is left undone (a shard whose models were all
// rejected at ingest has nothing left either).
bool StepComplete(const BuildReport& r) { return r.incomplete_reasons.empty(); }

BuildReport ModelsStep(const BuildOptions& options, const WorkPlan& plan, const WorkOptions& work) {
  const fs::path dest = ShardFile(work, "models", work.shard);
  if (fs::exists(dest)) return AlreadyDone(dest);
  const auto found = SourcePaths(options);
  if (found != plan.models) {
    std::size_t i = 0;
    while (i < found.size() && i < plan.models.size() && found[i] == plan.models[i]) ++i;
    ThrowInvalid(work.work_dir.string() + "/plan.json: the inputs changed since the plan (" +
                 std::to_string(plan.models.size()) + " models then, " +
                 std::to_string(found.size()) + " now; first difference at plan id " +
                 std::to_string(i + 1) + "); make a new plan in a new work directory");
  }
  const fs::path local = LocalFile(work, plan, "models." + ShardTag(work.shard));
  auto report = RunBuild(
      StepOptions(options, plan, local, work.shard, {"ingest", "render", "features", "grasps"}));
  report.complete = StepComplete(report);
  if (report.complete) PublishShardFile(local, dest);
  return report;
}

BuildReport CodebookStep(const BuildOptions& options,
                         const WorkPlan& plan,
                         const WorkOptions& work) {
  const fs::path dest = CodebookFile(work);
  if (fs::exists(dest)) return AlreadyDone(dest);
  const auto models = AllShardFiles(work, "models", plan.shards);
  RequireFiles(models, "codebook");
  const fs::path local = LocalFile(work, plan, "codebook");
  GatherForCodebook(models, local, plan.parameters_json, plan.sources_json);
  auto report = RunBuild(StepOptions(options, plan, local, std::nullopt, {"codebook"}));
  report.complete = StepComplete(report);
  if (report.complete) PublishShardFile(local, dest);
  return report;
}

BuildReport BagsStep(const BuildOptions& options, const WorkPlan& plan, const WorkOptions& work) {
  const fs::path dest = ShardFile(work, "bags", work.shard);
  if (fs::exists(dest)) return AlreadyDone(dest);
  const fs::path models = ShardFile(work, "models", work.shard), codebook = CodebookFile(work);
  RequireFiles({models, codebook}, "bags");
  const fs::path local = LocalFile(work, plan, "bags." + ShardTag(work.shard));
  if (!fs::exists(local)) CopyWithCodebook(models, codebook, local);
  auto report = RunBuild(StepOptions(options, plan, local, work.shard, {"bags"}));
  report.complete = StepComplete(report);
  if (report.complete) PublishShardFile(local, dest);
  return report;
}

BuildReport PairsStep(const BuildOptions& options, const WorkPlan& plan, const WorkOptions& work) {
  const fs::path dest = ShardFile(work, "pairs", work.shard);
  if (fs::exists(dest)) return AlreadyDone(dest);
  const auto bags = AllShardFiles(work, "bags", plan.shards);
  RequireFiles(bags, "pairs");
  const fs::path local = LocalFile(work, plan, "pairs." + ShardTag(work.shard));
  if (!fs::exists(local))
    GatherForPairs(bags,
                   work.shard,
                   options.neighbours,
                   /*with_priors=*/true,
                   local,
                   plan.parameters_json,
                   plan.sources_json);
  auto report = RunBuild(
      StepOptions(options, plan, local, work.shard, {"priors", "neighbours", "crosstests"}));
  report.complete = StepComplete(report);
  if (!report.complete) return report;
  const fs::path rows = LocalFile(work, plan, "pairs-rows." + ShardTag(work.shard));
  ExtractPairRows(local, rows);
  PublishShardFile(rows, dest);
  RemoveDatabaseFiles(local);
  return report;
}

BuildReport MergeStep(const BuildOptions& options, const WorkPlan& plan, const WorkOptions& work) {
  if (!work.out) ThrowInvalid("work step merge: no release file given (WorkOptions.out)");
  const auto bags = AllShardFiles(work, "bags", plan.shards);
  const auto pairs = AllShardFiles(work, "pairs", plan.shards);
  RequireFiles(bags, "merge");
  RequireFiles(pairs, "merge");
  RequireFiles({CodebookFile(work)}, "merge");
  const fs::path local = LocalFile(work, plan, "merge");
  const int jobs = options.jobs > 0 ? options.jobs : 1;
  BuildReport report = MergeShardFiles(bags,
                                       CodebookFile(work),
                                       pairs,
                                       plan.parameters_json,
                                       plan.sources_json,
                                       plan.inputs_json,
                                       jobs,
                                       local);
  PublishShardFile(local, *work.out);
  report.complete = true;
  return report;
}

fs::path FailedMarker(const WorkOptions& work, WorkStep step, const ShardSpec& shard) {
  return work.work_dir / "shards" /
         (std::string(WorkStepName(step)) + "." + ShardTag(shard) + ".failed");
}

}  // namespace

ShardSpec ParseShardSpec(std::string_view text) {
  const auto slash = text.find('/');
  const auto k = WholeNumber(text.substr(0, slash));
  const auto n =
      slash == std::string_view::npos ? std::nullopt : WholeNumber(text.substr(slash + 1));
  if (!k || !n || *n < 1 || *k < 0 || *k >= *n || *n > (1 << 20))
    ThrowInvalid("shard '" + std::string(text) + "': must be k/K with 0 <= k < K (e.g. 0/4)");
  return ShardSpec{static_cast<int>(*k), static_cast<int>(*n)};
}

std::optional<LauncherShard> ShardFromEnvironment(const EnvLookup& env, int count) {
  auto get = [&](const char* name) -> std::optional<std::string> {
    const char* v = env(name);
    if (!v || !*v) return std::nullopt;
    return std::string(v);
  };
  auto number = [&](const char* name, const std::string& v) {
    const auto n = WholeNumber(v);
    if (!n || *n < 0)
      ThrowInvalid("environment " + std::string(name) + " = '" + v + "': not a whole number");
    return *n;
  };
  std::optional<long long> index, size;
  std::string source;
  if (const auto rank = get("OMPI_COMM_WORLD_RANK")) {
    source = "OMPI_COMM_WORLD_RANK";
    index = number("OMPI_COMM_WORLD_RANK", *rank);
    if (const auto s = get("OMPI_COMM_WORLD_SIZE")) size = number("OMPI_COMM_WORLD_SIZE", *s);
  } else if (const auto task = get("SLURM_ARRAY_TASK_ID")) {
    source = "SLURM_ARRAY_TASK_ID";
    index = number("SLURM_ARRAY_TASK_ID", *task);
    if (const auto min = get("SLURM_ARRAY_TASK_MIN"))
      *index -= number("SLURM_ARRAY_TASK_MIN", *min);
    if (const auto s = get("SLURM_ARRAY_TASK_COUNT")) size = number("SLURM_ARRAY_TASK_COUNT", *s);
  } else if (const auto job = get("JOB_COMPLETION_INDEX")) {
    source = "JOB_COMPLETION_INDEX";
    index = number("JOB_COMPLETION_INDEX", *job);
  } else if (const auto aws = get("AWS_BATCH_JOB_ARRAY_INDEX")) {
    source = "AWS_BATCH_JOB_ARRAY_INDEX";
    index = number("AWS_BATCH_JOB_ARRAY_INDEX", *aws);
  } else {
    return std::nullopt;
  }
  if (size && *size != count)
    ThrowInvalid(source + ": the launcher runs " + std::to_string(*size) +
                 " tasks but the plan has " + std::to_string(count) +
                 " shards; launch one task per shard");
  if (*index < 0 || *index >= count)
    ThrowInvalid(source + ": shard index " + std::to_string(*index) + " is outside the plan's " +
                 std::to_string(count) + " shards (0 to " + std::to_string(count - 1) + ")");
  return LauncherShard{ShardSpec{static_cast<int>(*index), count}, source};
}

WorkPlan WritePlan(const BuildOptions& options,
                   int shards,
                   const std::vector<std::string>& build_args,
                   const fs::path& work_dir) {
  options.Validate();
  if (shards < 1 || shards > (1 << 20))
    ThrowInvalid("shards = " + std::to_string(shards) + ": must be in [1, 1048576]");
  WorkPlan p;
  p.shards = shards;
  p.build_args = build_args;
  p.parameters_json = ParametersJson(options);
  nlohmann::json sources = nlohmann::json::array();
  for (const auto& i : options.inputs) sources.push_back(fs::weakly_canonical(i).string());
  p.sources_json = sources.dump();
  p.inputs_json = DescribeInputsJson(options.inputs, SourceOptionsOf(options));
  p.models = SourcePaths(options);
  p.plan_id = PlanId(p);
  const fs::path file = work_dir / "plan.json";
  if (fs::exists(file)) {
    const WorkPlan old = ReadPlan(work_dir);
    if (old.plan_id != p.plan_id)
      ThrowInvalid(file.string() + ": this work directory holds another plan (" +
                   std::to_string(old.models.size()) + " models, " + std::to_string(old.shards) +
                   " shards, plan " + old.plan_id.substr(0, 12) + "); give a new work directory");
    return old;
  }
  fs::create_directories(work_dir / "shards");
  const fs::path part = work_dir / ".plan.json.part";
  {
    std::ofstream f(part);
    f << PlanJson(p).dump(1) << "\n";
    if (!f) ThrowIo(part.string() + ": cannot write");
  }
  fs::rename(part, file);
  return p;
}

WorkPlan ReadPlan(const fs::path& work_dir) {
  const fs::path file = work_dir / "plan.json";
  std::ifstream f(file);
  if (!f) ThrowIo(file.string() + ": no plan (run capgrasp-build plan first)");
  std::stringstream text;
  text << f.rdbuf();
  const auto j = nlohmann::json::parse(text.str(), nullptr, false);
  auto field = [&](const char* key) -> const nlohmann::json& {
    if (!j.is_object() || !j.contains(key))
      ThrowInvalid(file.string() + ": not a capgrasp plan (no \"" + std::string(key) + "\")");
    return j.at(key);
  };
  WorkPlan p;
  try {
    if (field("format").get<int>() != 1)
      ThrowInvalid(file.string() + ": plan format " + field("format").dump() + " is not 1");
    p.shards = field("shards").get<int>();
    p.build_args = field("build_args").get<std::vector<std::string>>();
    p.parameters_json = field("parameters_json").get<std::string>();
    p.sources_json = field("sources_json").get<std::string>();
    p.inputs_json = field("inputs_json").get<std::string>();
    p.models = field("models").get<std::vector<std::string>>();
    p.plan_id = field("plan_id").get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    ThrowInvalid(file.string() + ": malformed plan: " + e.what());
  }
  if (p.shards < 1) ThrowInvalid(file.string() + ": shards = " + std::to_string(p.shards));
  if (PlanId(p) != p.plan_id)
    ThrowInvalid(file.string() + ": plan_id does not match the plan's content (edited?)");
  return p;
}

WorkStep ParseWorkStep(std::string_view name) {
  for (auto s : {WorkStep::kModels,
                 WorkStep::kCodebook,
                 WorkStep::kBags,
                 WorkStep::kPairs,
                 WorkStep::kMerge})
    if (WorkStepName(s) == name) return s;
  ThrowInvalid("work step '" + std::string(name) +
               "': must be models, codebook, bags, pairs or merge");
}

std::string_view WorkStepName(WorkStep step) {
  switch (step) {
    case WorkStep::kModels:
      return "models";
    case WorkStep::kCodebook:
      return "codebook";
    case WorkStep::kBags:
      return "bags";
    case WorkStep::kPairs:
      return "pairs";
    case WorkStep::kMerge:
      return "merge";
  }
  return "?";
}

BuildReport RunWorkStep(WorkStep step,
                        const BuildOptions& options,
                        const WorkPlan& plan,
                        const WorkOptions& work) {
  if (ParametersJson(options) != plan.parameters_json)
    ThrowInvalid(work.work_dir.string() +
                 "/plan.json: the step's options give other parameters than the plan's");
  if (work.shard.count != plan.shards)
    ThrowInvalid("shard " + std::to_string(work.shard.index) + "/" +
                 std::to_string(work.shard.count) + ": the plan has " +
                 std::to_string(plan.shards) + " shards");
  fs::create_directories(work.local_dir);
  fs::create_directories(work.work_dir / "shards");
  switch (step) {
    case WorkStep::kModels:
      return ModelsStep(options, plan, work);
    case WorkStep::kCodebook:
      return CodebookStep(options, plan, work);
    case WorkStep::kBags:
      return BagsStep(options, plan, work);
    case WorkStep::kPairs:
      return PairsStep(options, plan, work);
    case WorkStep::kMerge:
      return MergeStep(options, plan, work);
  }
  ThrowInternal(__FILE__, __LINE__, "unknown work step");
}

BuildReport RunWorkAll(const BuildOptions& options, const WorkPlan& plan, const WorkOptions& work) {
  BuildReport all;
  auto run = [&](WorkStep step) {
    const fs::path marker = FailedMarker(work, step, work.shard);
    fs::remove(marker);
    try {
      BuildReport r = RunWorkStep(step, options, plan, work);
      if (!r.complete) {
        std::string why;
        for (const auto& w : r.incomplete_reasons) why += (why.empty() ? "" : "; ") + w;
        ThrowInvalid("work step " + std::string(WorkStepName(step)) + " incomplete: " + why);
      }
      for (auto& t : r.timings) all.timings.push_back(std::move(t));
      all.rejects = r.rejects;
      all.models_in_release = r.models_in_release;
    } catch (const std::exception& e) {
      std::ofstream(marker) << e.what() << "\n";
      throw;
    }
  };
  // Waits until every file exists; fails when a shard left its failure marker for `step`.
  auto wait = [&](WorkStep step, const std::vector<fs::path>& files) {
    const auto start = std::chrono::steady_clock::now();
    auto last_note = start;
    for (;;) {
      std::size_t missing = 0;
      for (const auto& f : files) missing += !fs::exists(f);
      if (missing == 0) return;
      const int shards = step == WorkStep::kCodebook ? 1 : plan.shards;
      for (int k = 0; k < shards; ++k) {
        const fs::path m = FailedMarker(work, step, ShardSpec{k, plan.shards});
        if (!fs::exists(m)) continue;
        std::ifstream f(m);
        std::string why;
        std::getline(f, why);
        ThrowInvalid("shard " + std::to_string(k) + "/" + std::to_string(plan.shards) +
                     " failed its " + std::string(WorkStepName(step)) + " step (" + m.string() +
                     "): " + why);
      }
      const auto now = std::chrono::steady_clock::now();
      if (!options.quiet && now - last_note > std::chrono::seconds(30)) {
        std::fprintf(stderr,
                     "shard %d/%d: waiting for %zu %s files\n",
                     work.shard.index,
                     plan.shards,
                     missing,
                     std::string(WorkStepName(step)).c_str());
        last_note = now;
      }
      std::this_thread::sleep_for(std::chrono::duration<double>(work.poll_seconds));
    }
  };
  const bool first = work.shard.index == 0;
  run(WorkStep::kModels);
  wait(WorkStep::kModels, AllShardFiles(work, "models", plan.shards));
  if (first) run(WorkStep::kCodebook);
  wait(WorkStep::kCodebook, {CodebookFile(work)});
  run(WorkStep::kBags);
  wait(WorkStep::kBags, AllShardFiles(work, "bags", plan.shards));
  run(WorkStep::kPairs);
  if (first) {
    wait(WorkStep::kPairs, AllShardFiles(work, "pairs", plan.shards));
    run(WorkStep::kMerge);
  }
  all.complete = true;
  return all;
}

}  // namespace capgrasp::release
