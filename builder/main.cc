// capgrasp-build: builds (or resumes) a capgrasp release file from meshes. Flag parsing only;
// the work is capgrasp::release::RunBuild.
#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>

#include "capgrasp/geometry/scales.h"
#include "capgrasp/release/builder.h"
#include "capgrasp/release/inspect.h"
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

}  // namespace

int main(int argc, char** argv) {
  using capgrasp::release::BuildOptions;
  BuildOptions options;
  if (argc >= 2 && (std::string(argv[1]) == "status" || std::string(argv[1]) == "verify"))
    return Inspect(argv[1], argc, argv);
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) capgrasp::ThrowInvalid(arg + " needs a value");
        return argv[++i];
      };
      if (arg == "--help" || arg == "-h") {
        std::fputs(kUsage, stdout);
        return 0;
      } else if (arg == "--version") {
        std::printf("capgrasp-build %s\n", CAPGRASP_VERSION);
        return 0;
      } else if (arg == "--input") {
        options.inputs.emplace_back(value());
      } else if (arg == "--out") {
        options.out = value();
      } else if (arg == "--classes") {
        options.classes = value();
      } else if (arg == "--units") {
        options.directory_units = capgrasp::ParseLengthUnit(value());
      } else if (arg == "--stages") {
        options.stages = capgrasp::release::ParseStages(value());
      } else if (arg == "--jobs") {
        options.jobs = static_cast<int>(capgrasp::ParseInt(value(), "--jobs"));
        if (options.jobs < 1) capgrasp::ThrowInvalid("--jobs must be at least 1");
      } else if (arg == "--scales") {
        options.scales = capgrasp::ParseScales(value());
      } else if (arg == "--view-size") {
        options.view_resolution = static_cast<int>(capgrasp::ParseInt(value(), "--view-size"));
      } else if (arg == "--framing") {
        options.framing = capgrasp::ParseFraming(value());
      } else if (arg == "--rotate-views") {
        const long long seed = capgrasp::ParseInt(value(), "--rotate-views");
        if (seed < 0) capgrasp::ThrowInvalid("--rotate-views: the seed must be >= 0");
        options.view_rotation_seed = static_cast<std::uint64_t>(seed);
      } else if (arg == "--codebook-method") {
        options.codebook.method = capgrasp::ParseCodebookMethod(value());
      } else if (arg == "--codebook-words") {
        options.codebook.target_words =
            static_cast<int>(capgrasp::ParseInt(value(), "--codebook-words"));
      } else if (arg == "--codebook-knn") {
        options.codebook.knn = static_cast<int>(capgrasp::ParseInt(value(), "--codebook-knn"));
      } else if (arg == "--sift-contrast") {
        options.sift.contrast_threshold = capgrasp::ParseDouble(value(), "--sift-contrast");
      } else if (arg == "--hand") {
        options.hand = value();
      } else if (arg == "--grasps-per-instance") {
        options.grasps_per_instance =
            static_cast<int>(capgrasp::ParseInt(value(), "--grasps-per-instance"));
        if (options.grasps_per_instance < 1)
          capgrasp::ThrowInvalid("--grasps-per-instance must be at least 1");
      } else if (arg == "--mu") {
        options.mu = capgrasp::ParseDouble(value(), "--mu");
        if (!(options.mu >= 0)) capgrasp::ThrowInvalid("--mu must be >= 0");
      } else if (arg == "--grasp-seed") {
        const long long seed = capgrasp::ParseInt(value(), "--grasp-seed");
        if (seed < 0) capgrasp::ThrowInvalid("--grasp-seed must be >= 0");
        options.grasp_seed = static_cast<std::uint64_t>(seed);
      } else if (arg == "--grasp-trials") {
        options.grasp_trials = static_cast<int>(capgrasp::ParseInt(value(), "--grasp-trials"));
        if (options.grasp_trials < 1) capgrasp::ThrowInvalid("--grasp-trials must be at least 1");
      } else if (arg == "--neighbours") {
        options.neighbours.count = static_cast<int>(capgrasp::ParseInt(value(), "--neighbours"));
        if (options.neighbours.count < 1) capgrasp::ThrowInvalid("--neighbours must be at least 1");
      } else if (arg == "--neighbour-distance") {
        options.neighbours.distance = capgrasp::release::ParseNeighbourDistance(value());
      } else if (arg == "--crosstest-neighbours") {
        options.crosstest_neighbours =
            static_cast<int>(capgrasp::ParseInt(value(), "--crosstest-neighbours"));
        if (options.crosstest_neighbours < 1)
          capgrasp::ThrowInvalid("--crosstest-neighbours must be at least 1");
      } else if (arg == "--transfer-backoff-m") {
        options.transfer.backoff_m = capgrasp::ParseDouble(value(), "--transfer-backoff-m");
        if (!(options.transfer.backoff_m >= 0) || options.transfer.backoff_m > 1)
          capgrasp::ThrowInvalid("--transfer-backoff-m must be in [0, 1]");
      } else if (arg == "--dump-views") {
        options.dump_views = value();
      } else if (arg == "--quiet") {
        options.quiet = true;
      } else {
        capgrasp::ThrowInvalid("unknown option '" + arg + "' (see --help)");
      }
    }
    if (options.out.empty()) capgrasp::ThrowInvalid("--out FILE is required (see --help)");
    if (options.inputs.empty() && options.stages.front() == "ingest")
      capgrasp::ThrowInvalid("no --input given (see --help)");
    if (options.view_resolution < 16 || options.view_resolution > 4096)
      capgrasp::ThrowInvalid("--view-size " + std::to_string(options.view_resolution) +
                             " is outside [16, 4096]");
    options.sift.Validate();
    options.codebook.Validate();
  } catch (const capgrasp::Error& e) {
    std::fprintf(stderr, "capgrasp-build: %s\n", e.what());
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
