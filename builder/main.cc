// capgrasp-build: builds (or resumes) a capgrasp release file from meshes. Flags mapped onto
// BuildOptions with the shared parser (util/cli_args.h); the work is capgrasp::release::RunBuild.
#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "capgrasp/geometry/scales.h"
#include "capgrasp/release/builder.h"
#include "capgrasp/release/inspect.h"
#include "capgrasp/util/cli_args.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/strings.h"

namespace {

constexpr const char* kUsage =
    R"(usage: capgrasp-build --input PATH [--input PATH]... --out FILE [options]
       capgrasp-build status FILE
       capgrasp-build verify FILE

Builds a capgrasp release (one SQLite file) from 3D models, or resumes one: a rerun with the
same --out skips every model already done and continues where the last run stopped.

  --input PATH      a directory of meshes (searched recursively; OFF, OBJ, PLY, STL, DAE,
                    glTF/GLB), a manifest .csv (columns name,mesh,units[,class][,mass_kg]
                    [,size_m]; mesh paths relative to the CSV) or a PSB .cla file naming the
                    classes of the meshes in its directory. Repeatable.
  --out FILE        the release file to create or resume
  --classes FILE    a PSB .cla file giving classes to the meshes of directory inputs
  --units U         units of meshes in directories and .cla inputs: m, cm, mm, in or
                    unitless (default unitless: rescaled to a toy size, bounding-sphere
                    radius 0.085 m, a coffee mug's)
  --stages LIST     comma-separated stages to run, or all (default):
                    ingest,render,features,codebook,bags,grasps,neighbours,crosstests
  --jobs N          worker threads (default: all cores)
  --scales LIST     planning scales (default 0.75,1,1.25,1.5)
  --view-size N     depth view width and height in pixels (default 256)
  --framing F       how views become feature images: sphere (default: the model's bounding
                    sphere, the seed paper's) or silhouette (reproducible from a scan)
  --rotate-views SEED    turn each model's 60 views by a random rotation (seeded per model),
                    as if each model had a random pose
  --codebook-method M   affinity_propagation (default, the seed paper's) or kmeans
  --codebook-words N    words wanted (default 1500)
  --codebook-knn N      affinity propagation: neighbours per feature (default 500)
  --sift-contrast X     SIFT contrast threshold (default 0.04)
  --hand NAME       grasps stage: the hand, hands/NAME.json (default barrett)
  --grasps-per-instance N   force-closure grasps planned per model instance (default 15)
  --mu X            friction coefficient of the grasps (default 0.5)
  --grasp-seed N    grasp planner seed (default 1)
  --grasp-trials N  approach trials per instance (default 800)
  --neighbours N    neighbours stage: nearest models stored per model (default 20)
  --neighbour-distance D   paper (eq. 3 Jaccard, default) or idf: the CapSet distance
                    (eq. 2 at Omega = 4 pi) the neighbours are ranked by
  --crosstest-neighbours N crosstests stage: each grasp tested on the N nearest (default 10)
  --transfer-backoff-m X   crosstests: approach-to-contact back-off along the palm's approach
                    axis before moving in (default 0.03)
  --dump-views DIR  write each model's 60 views as PNG and a contact sheet of them
  --quiet           no progress output
  --help, --version

status FILE: per stage, models done / rejected / left, and whether the release is complete
(exit 0 complete, 1 not). verify FILE: integrity and foreign-key checks, the schema version,
each model's stage marks against its rows and every blob against its count columns; exit 1
naming each problem.

Exit status: 0 when the release is complete (rejected inputs are listed, not fatal); 1 when
nothing usable came out or the run failed; 2 for a usage error.
)";

// capgrasp-build status|verify FILE.
int Inspect(const std::string& command, int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "capgrasp-build: usage: capgrasp-build %s FILE\n", command.c_str());
    return 2;
  }
  try {
    if (command == "status") {
      const auto status = capgrasp::release::ReadStatus(argv[2]);
      std::fputs(status.Text().c_str(), stdout);
      return status.complete ? 0 : 1;
    }
    const auto problems = capgrasp::release::VerifyRelease(argv[2]);
    for (const auto& p : problems) std::printf("problem: %s\n", p.c_str());
    std::printf("%s: %s\n", argv[2], problems.empty() ? "verified, no problems" : "NOT valid");
    return problems.empty() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "capgrasp-build: %s\n", e.what());
    return 1;
  }
}

// Runs `apply` on the value of `flag` when given; an error in it is reported naming the flag.
template <typename F>
void MapFlag(const capgrasp::CliArgs& args, const std::string& flag, F apply) {
  const auto value = args.Get(flag);
  if (!value) return;
  try {
    apply(*value);
  } catch (const capgrasp::Error& e) {
    throw capgrasp::UsageError{std::string(e.what()) + " (flag " + flag + ")"};
  }
}

long long NonNegative(const std::string& text, const std::string& flag) {
  const long long v = capgrasp::ParseInt(text, flag);
  if (v < 0) throw capgrasp::UsageError{flag + ": " + text + " must be >= 0"};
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
    {"BuildOptions.crosstest_neighbours", "--crosstest-neighbours"},
    {"BuildOptions.transfer.backoff_m", "--transfer-backoff-m"},
    {"BuildOptions.hand", "--hand"},
    {"TransferOptions.backoff_m", "--transfer-backoff-m"},
    {"SiftOptions.contrast_threshold", "--sift-contrast"},
    {"CodebookOptions.target_words", "--codebook-words"},
    {"CodebookOptions.knn", "--codebook-knn"},
    {"NeighbourOptions.count", "--neighbours"},
};

// options.Validate(), its message completed with the flag that sets the field at fault.
void ValidateNamingFlags(const capgrasp::release::BuildOptions& options) {
  try {
    options.Validate();
  } catch (const capgrasp::Error& e) {
    const std::string message = e.what();
    for (const auto& [field, flag] : kFlagOfField)
      if (message.rfind(std::string(field) + " ", 0) == 0)
        throw capgrasp::UsageError{message + " (flag " + flag + ")"};
    throw capgrasp::UsageError{message};
  }
}

}  // namespace

int main(int argc, char** argv) {
  using capgrasp::release::BuildOptions;
  BuildOptions options;
  if (argc >= 2 && (std::string(argv[1]) == "status" || std::string(argv[1]) == "verify"))
    return Inspect(argv[1], argc, argv);
  try {
    const capgrasp::CliArgs args =
        capgrasp::ParseCliArgs(std::vector<std::string>(argv + 1, argv + argc),
                               {"--input",
                                "--out",
                                "--classes",
                                "--units",
                                "--stages",
                                "--jobs",
                                "--scales",
                                "--view-size",
                                "--framing",
                                "--rotate-views",
                                "--codebook-method",
                                "--codebook-words",
                                "--codebook-knn",
                                "--sift-contrast",
                                "--hand",
                                "--grasps-per-instance",
                                "--mu",
                                "--grasp-seed",
                                "--grasp-trials",
                                "--neighbours",
                                "--neighbour-distance",
                                "--crosstest-neighbours",
                                "--transfer-backoff-m",
                                "--dump-views"},
                               {"--help", "-h", "--version", "--quiet"},
                               {},
                               {"--input"});
    if (args.Has("--help") || args.Has("-h")) {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (args.Has("--version")) {
      std::printf("capgrasp-build %s\n", CAPGRASP_VERSION);
      return 0;
    }
    using capgrasp::ParseDouble;
    using capgrasp::ParseInt;
    for (const std::string& input : args.All("--input")) options.inputs.emplace_back(input);
    MapFlag(args, "--out", [&](const std::string& v) { options.out = v; });
    MapFlag(args, "--classes", [&](const std::string& v) { options.classes = v; });
    MapFlag(args, "--units", [&](const std::string& v) {
      options.directory_units = capgrasp::ParseLengthUnit(v);
    });
    MapFlag(args, "--stages", [&](const std::string& v) {
      options.stages = capgrasp::release::ParseStages(v);
    });
    MapFlag(args, "--jobs", [&](const std::string& v) {
      options.jobs = capgrasp::IntArg(v, "--jobs", 1, 1 << 16);  // 0 (all cores) only by default
    });
    MapFlag(
        args, "--scales", [&](const std::string& v) { options.scales = capgrasp::ParseScales(v); });
    MapFlag(args, "--view-size", [&](const std::string& v) {
      options.view_resolution = static_cast<int>(ParseInt(v, "--view-size"));
    });
    MapFlag(args, "--framing", [&](const std::string& v) {
      options.framing = capgrasp::ParseFraming(v);
    });
    MapFlag(args, "--rotate-views", [&](const std::string& v) {
      options.view_rotation_seed = static_cast<std::uint64_t>(NonNegative(v, "--rotate-views"));
    });
    MapFlag(args, "--codebook-method", [&](const std::string& v) {
      options.codebook.method = capgrasp::ParseCodebookMethod(v);
    });
    MapFlag(args, "--codebook-words", [&](const std::string& v) {
      options.codebook.target_words = static_cast<int>(ParseInt(v, "--codebook-words"));
    });
    MapFlag(args, "--codebook-knn", [&](const std::string& v) {
      options.codebook.knn = static_cast<int>(ParseInt(v, "--codebook-knn"));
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
    MapFlag(args, "--neighbours", [&](const std::string& v) {
      options.neighbours.count = static_cast<int>(ParseInt(v, "--neighbours"));
    });
    MapFlag(args, "--neighbour-distance", [&](const std::string& v) {
      options.neighbours.distance = capgrasp::release::ParseNeighbourDistance(v);
    });
    MapFlag(args, "--crosstest-neighbours", [&](const std::string& v) {
      options.crosstest_neighbours = static_cast<int>(ParseInt(v, "--crosstest-neighbours"));
    });
    MapFlag(args, "--transfer-backoff-m", [&](const std::string& v) {
      options.transfer.backoff_m = ParseDouble(v, "--transfer-backoff-m");
    });
    MapFlag(args, "--dump-views", [&](const std::string& v) { options.dump_views = v; });
    options.quiet = args.Has("--quiet");
    ValidateNamingFlags(options);
  } catch (const capgrasp::UsageError& e) {
    std::fprintf(stderr, "capgrasp-build: %s (see --help)\n", e.message.c_str());
    return 2;
  } catch (const capgrasp::Error& e) {
    std::fprintf(stderr, "capgrasp-build: %s (see --help)\n", e.what());
    return 2;
  }

  try {
    const auto report = capgrasp::release::RunBuild(options);
    std::fputs(report.Text().c_str(), stdout);
    if (report.models_in_release == 0) {
      std::fprintf(stderr, "capgrasp-build: no usable model in %s\n", options.out.c_str());
      return 1;
    }
    return report.complete ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "capgrasp-build: %s\n", e.what());
    return 1;
  }
}
