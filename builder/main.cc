// capgrasp-build: builds (or resumes) a capgrasp release file from meshes. Flags mapped onto
// BuildOptions with the shared parser (util/cli_args.h); the work is capgrasp::release::RunBuild.
#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "build_flags.h"
#include "capgrasp/geometry/scales.h"
#include "capgrasp/release/builder.h"
#include "capgrasp/release/digest.h"
#include "capgrasp/release/inspect.h"
#include "capgrasp/util/cli_args.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/strings.h"
#include "work_commands.h"

namespace {

constexpr const char* kUsage =
    R"(usage: capgrasp-build --input PATH [--input PATH]... --out FILE [options]
       capgrasp-build status FILE
       capgrasp-build verify FILE
       capgrasp-build digest FILE
       capgrasp-build plan --work DIR --shards K --input PATH... [build options]
       capgrasp-build shard --work DIR --step models|bags|pairs [--shard k/K]
       capgrasp-build codebook --work DIR
       capgrasp-build merge --work DIR --out FILE
       capgrasp-build run --work DIR --out FILE [--shard k/K]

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
                    ingest,render,features,codebook,bags,priors,grasps,neighbours,
                    crosstests
  --jobs N          worker threads (default: all cores)
  --scales LIST     planning scales (default 0.75,1,1.25,1.5)
  --view-size N     depth view width and height in pixels (default 256)
  --framing F       how views become feature images: sphere (default: the model's bounding
                    sphere, the seed paper's) or silhouette (reproducible from a scan)
  --rotate-views SEED    turn each model's 60 views by a random rotation (seeded per model),
                    as if each model had a random pose
  --db-views clean|sensor|both   the views' bags: their own features (clean, default), the
                    views seen by the simulated sensor (640 x 480, 0.5-1 m, the default sensor
                    model) through the query-cap function a scan takes (sensor), or both OR-ed
  --codebook-method M   affinity_propagation (default, the seed paper's) or kmeans
  --codebook-words N    words wanted (default 1500)
  --codebook-knn N      affinity propagation: neighbours per feature (default 500)
  --codebook-max-training N   at most N training features, a seeded draw when there are
                    more (default 250000; 0 = all: the exact kNN grows with N squared)
  --sift-contrast X     SIFT contrast threshold (default 0.04)
  --prior-omegas LIST   priors stage: the nominal solid angles of the simulated scans of each
                    model (default 0,pi: one camera, and a ring of 5)
  --prior-centres N priors stage: bounding-box face directions scanned per model at each
                    solid angle, 1-6 (default 6)
  --hand NAME       grasps stage: the hand, hands/NAME.json (default barrett)
  --grasps-per-instance N   force-closure grasps planned per model instance (default 15)
  --mu X            friction coefficient of the grasps (default 0.5)
  --grasp-seed N    grasp planner seed (default 1)
  --grasp-trials N  approach trials per instance (default 800)
  --grasp-candidates N  stop an instance's trials once N candidates passed the screening
                    (default 0: every trial, the paper's fixed budget)
  --neighbours N    neighbours stage: nearest models stored per model (default 20)
  --neighbour-distance D   paper (eq. 3 Jaccard, default) or idf: the CapSet distance
                    (eq. 2 at Omega = 4 pi) the neighbours are ranked by
  --crosstest-neighbours N crosstests stage: each grasp tested on the N nearest (default 10)
  --transfer-backoff-m X   crosstests: approach-to-contact back-off along the palm's approach
                    axis before moving in (default 0.03)
  --crosstest-analysis A   crosstests: static (default) or dynamic, the test after
                    approach-to-contact (dynamic: the ODE test, about 0.1 s each; recorded)
  --dump-views DIR  write each model's 60 views as PNG and a contact sheet of them
  --quiet           no progress output
  --help, --version

status FILE: per stage, models done / rejected / left, and whether the release is complete
(exit 0 complete, 1 not). verify FILE: integrity and foreign-key checks, the schema version,
each model's stage marks against its rows and every blob against its count columns; exit 1
naming each problem.

digest FILE: per table, its rows and the SHA-256 of their content (clocks, timings and machine
columns left out), and one SHA-256 over the release: equal for two builds of the same inputs
and parameters.

Work-directory mode (docs/cluster.md), for a release built by many machines:
  plan              fixes the model list, ids and parameters for K shards: DIR/plan.json. Takes
                    the build options above (not --out or --stages); later steps read them there.
  shard --step S    runs step S for one shard: models (ingest, render, features, grasps), bags,
                    pairs (neighbours over every shard's bags, cross-tests)
  codebook          once, after every shard's models step: the codebook over all of them
  merge             once, after every shard's pairs step: the one release, --out FILE
  run               every step for this shard, waiting for the others' files between steps;
                    shard 0 also runs codebook and merge (mpirun, Kubernetes indexed Jobs)
  --work DIR        the work directory (shared by every machine)
  --shards K        plan: the number of shards
  --step S          shard: models, bags or pairs
  --shard k/K       this shard (0-based); default from the launcher's environment:
                    OMPI_COMM_WORLD_RANK, SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX or
                    AWS_BATCH_JOB_ARRAY_INDEX (K from the plan)
  --local-dir D     where shard files are written before they are moved into DIR (a local
                    disk; default $CAPGRASP_LOCAL_DIR, else $TMPDIR, else /tmp)
  --jobs N, --quiet as above

Exit status: 0 when the release is complete (rejected inputs are listed, not fatal); 1 when
nothing usable came out or the run failed; 2 for a usage error.
)";

// capgrasp-build status|verify|digest FILE.
int Inspect(const std::string& command, int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "capgrasp-build: usage: capgrasp-build %s FILE\n", command.c_str());
    return 2;
  }
  try {
    if (command == "digest") {
      std::fputs(capgrasp::release::DigestRelease(argv[2]).Text().c_str(), stdout);
      return 0;
    }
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
  const std::string command = argc >= 2 ? argv[1] : "";
  if (command == "status" || command == "verify" || command == "digest")
    return Inspect(command, argc, argv);
  if (capgrasp::build_cli::IsWorkCommand(command))
    return capgrasp::build_cli::RunWorkCommand(command,
                                               std::vector<std::string>(argv + 2, argv + argc));
  try {
    std::vector<std::string> valued = capgrasp::build_cli::BuildValuedFlags();
    const capgrasp::CliArgs args =
        capgrasp::ParseCliArgs(std::vector<std::string>(argv + 1, argv + argc),
                               valued,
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
    capgrasp::build_cli::MapBuildFlags(args, options);
    options.quiet = args.Has("--quiet");
    capgrasp::build_cli::ValidateNamingFlags(options);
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
