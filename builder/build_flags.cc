#include "build_flags.h"

#include <utility>

#include "capgrasp/geometry/scales.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/strings.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp::build_cli {
namespace {

// Runs `apply` on the value of `flag` when given; an error in it is reported naming the flag.
template <typename F>
void MapFlag(const CliArgs& args, const std::string& flag, F apply) {
  const auto value = args.Get(flag);
  if (!value) return;
  try {
    apply(*value);
  } catch (const Error& e) {
    throw UsageError{std::string(e.what()) + " (flag " + flag + ")"};
  }
}

long long NonNegative(const std::string& text, const std::string& flag) {
  const long long v = ParseInt(text, flag);
  if (v < 0) throw UsageError{flag + ": " + text + " must be >= 0"};
  return v;
}

// The flag of each options field Validate() may name (its message starts "Struct.field =").
constexpr std::pair<const char*, const char*> kFlagOfField[] = {
    {"BuildOptions.out", "--out"},
    {"BuildOptions.inputs", "--input"},
    {"BuildOptions.stages", "--stages"},
    {"BuildOptions.view_resolution", "--view-size"},
    {"BuildOptions.scales", "--scales"},
    {"BuildOptions.grasps_per_instance", "--grasps-per-instance"},
    {"BuildOptions.mu", "--mu"},
    {"BuildOptions.grasp_trials", "--grasp-trials"},
    {"BuildOptions.grasp_enough_candidates", "--grasp-candidates"},
    {"BuildOptions.crosstest_neighbours", "--crosstest-neighbours"},
    {"BuildOptions.transfer.backoff_m", "--transfer-backoff-m"},
    {"BuildOptions.hand", "--hand"},
    {"TransferOptions.backoff_m", "--transfer-backoff-m"},
    {"SiftOptions.contrast_threshold", "--sift-contrast"},
    {"CodebookOptions.target_words", "--codebook-words"},
    {"CodebookOptions.knn", "--codebook-knn"},
    {"NeighbourOptions.count", "--neighbours"},
    {"PriorOptions.omegas", "--prior-omegas"},
    {"PriorOptions.centres", "--prior-centres"},
};

}  // namespace

void ValidateNamingFlags(const release::BuildOptions& options) {
  try {
    options.Validate();
  } catch (const Error& e) {
    const std::string message = e.what();
    for (const auto& [field, flag] : kFlagOfField)
      if (message.rfind(std::string(field) + " ", 0) == 0)
        throw UsageError{message + " (flag " + flag + ")"};
    throw UsageError{message};
  }
}

const std::vector<std::string>& BuildValuedFlags() {
  static const std::vector<std::string> kFlags = {"--input",
                                                  "--out",
                                                  "--classes",
                                                  "--units",
                                                  "--stages",
                                                  "--jobs",
                                                  "--scales",
                                                  "--view-size",
                                                  "--framing",
                                                  "--rotate-views",
                                                  "--db-views",
                                                  "--codebook-method",
                                                  "--codebook-words",
                                                  "--codebook-knn",
                                                  "--codebook-max-training",
                                                  "--sift-contrast",
                                                  "--prior-omegas",
                                                  "--prior-centres",
                                                  "--hand",
                                                  "--grasps-per-instance",
                                                  "--mu",
                                                  "--grasp-seed",
                                                  "--grasp-trials",
                                                  "--grasp-candidates",
                                                  "--neighbours",
                                                  "--neighbour-distance",
                                                  "--crosstest-neighbours",
                                                  "--transfer-backoff-m",
                                                  "--crosstest-analysis",
                                                  "--dump-views"};
  return kFlags;
}

void MapBuildFlags(const CliArgs& args, release::BuildOptions& options) {
  for (const std::string& input : args.All("--input")) options.inputs.emplace_back(input);
  MapFlag(args, "--out", [&](const std::string& v) { options.out = v; });
  MapFlag(args, "--classes", [&](const std::string& v) { options.classes = v; });
  MapFlag(
      args, "--units", [&](const std::string& v) { options.directory_units = ParseLengthUnit(v); });
  MapFlag(
      args, "--stages", [&](const std::string& v) { options.stages = release::ParseStages(v); });
  MapFlag(args, "--jobs", [&](const std::string& v) {
    options.jobs = IntArg(v, "--jobs", 1, 1 << 16);  // 0 (all cores) only by default
  });
  MapFlag(args, "--scales", [&](const std::string& v) { options.scales = ParseScales(v); });
  MapFlag(args, "--view-size", [&](const std::string& v) {
    options.view_resolution = static_cast<int>(ParseInt(v, "--view-size"));
  });
  MapFlag(args, "--framing", [&](const std::string& v) { options.framing = ParseFraming(v); });
  MapFlag(args, "--rotate-views", [&](const std::string& v) {
    options.view_rotation_seed = static_cast<std::uint64_t>(NonNegative(v, "--rotate-views"));
  });
  MapFlag(args, "--db-views", [&](const std::string& v) {
    options.db_views = release::ParseDbViews(v, "--db-views");
  });
  MapFlag(args, "--codebook-method", [&](const std::string& v) {
    options.codebook.method = ParseCodebookMethod(v);
  });
  MapFlag(args, "--codebook-words", [&](const std::string& v) {
    options.codebook.target_words = static_cast<int>(ParseInt(v, "--codebook-words"));
  });
  MapFlag(args, "--codebook-knn", [&](const std::string& v) {
    options.codebook.knn = static_cast<int>(ParseInt(v, "--codebook-knn"));
  });
  MapFlag(args, "--codebook-max-training", [&](const std::string& v) {
    options.codebook.max_training_features =
        static_cast<std::size_t>(NonNegative(v, "--codebook-max-training"));
  });
  MapFlag(args, "--sift-contrast", [&](const std::string& v) {
    options.sift.contrast_threshold = ParseDouble(v, "--sift-contrast");
  });
  MapFlag(args, "--hand", [&](const std::string& v) { options.hand = v; });
  MapFlag(args, "--grasps-per-instance", [&](const std::string& v) {
    options.grasps_per_instance = static_cast<int>(ParseInt(v, "--grasps-per-instance"));
  });
  MapFlag(args, "--mu", [&](const std::string& v) { options.mu = ParseDouble(v, "--mu"); });
  MapFlag(args, "--grasp-seed", [&](const std::string& v) {
    options.grasp_seed = static_cast<std::uint64_t>(NonNegative(v, "--grasp-seed"));
  });
  MapFlag(args, "--grasp-trials", [&](const std::string& v) {
    options.grasp_trials = static_cast<int>(ParseInt(v, "--grasp-trials"));
  });
  MapFlag(args, "--grasp-candidates", [&](const std::string& v) {
    options.grasp_enough_candidates = static_cast<int>(ParseInt(v, "--grasp-candidates"));
  });
  MapFlag(args, "--neighbours", [&](const std::string& v) {
    options.neighbours.count = static_cast<int>(ParseInt(v, "--neighbours"));
  });
  MapFlag(args, "--neighbour-distance", [&](const std::string& v) {
    options.neighbours.distance = release::ParseNeighbourDistance(v);
  });
  MapFlag(args, "--crosstest-neighbours", [&](const std::string& v) {
    options.crosstest_neighbours = static_cast<int>(ParseInt(v, "--crosstest-neighbours"));
  });
  MapFlag(args, "--transfer-backoff-m", [&](const std::string& v) {
    options.transfer.backoff_m = ParseDouble(v, "--transfer-backoff-m");
  });
  MapFlag(args, "--crosstest-analysis", [&](const std::string& v) {
    options.crosstest_analysis = ParseGraspAnalysis(v, "--crosstest-analysis");
  });
  MapFlag(args, "--prior-omegas", [&](const std::string& v) {
    options.priors.omegas.clear();
    for (const std::string& name : SplitString(v, ',')) try {
        options.priors.omegas.push_back(ParseSolidAngle(name));
      } catch (const Error& e) {
        throw UsageError{std::string("--prior-omegas: ") + e.what()};
      }
  });
  MapFlag(args, "--prior-centres", [&](const std::string& v) {
    options.priors.centres = static_cast<int>(ParseInt(v, "--prior-centres"));
  });
  MapFlag(args, "--dump-views", [&](const std::string& v) { options.dump_views = v; });
}

}  // namespace capgrasp::build_cli
