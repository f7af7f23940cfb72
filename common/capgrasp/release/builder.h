// The offline builder's stage runner: sources -> ingest (load, validate, measure, scale) ->
// render (60 depth views per model) -> ... into one SQLite release file. The stages themselves
// are in stage.h (one file each); RunBuild runs the requested ones in order. Work on models runs
// on `jobs` threads; one writer (the calling thread) commits each model's results in input
// order, one transaction per model and stage, so a rerun of a killed build resumes where it
// stopped and produces the same rows as a clean build.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "capgrasp/dynamics/grasp_analysis.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/features/sift.h"
#include "capgrasp/geometry/units.h"
#include "capgrasp/grasp/transfer.h"
#include "capgrasp/release/neighbours.h"
#include "capgrasp/release/sensor_views.h"
#include "capgrasp/store/release_parameters.h"
#include "capgrasp/store/release_store.h"
#include "capgrasp/views/canonical.h"

namespace capgrasp::release {

// Stage names, in pipeline order (the registry of stage.h).
std::vector<std::string> AllStages();
// Parses "ingest,render" or "all"; throws Error(kInvalidInput) naming an unknown stage.
std::vector<std::string> ParseStages(const std::string& text);

// Shard `index` of `count` (0 <= index < count) of a work-directory build (cluster.h).
struct ShardSpec {
  int index = 0;
  int count = 1;
  // The rule that gives a model to a shard: by its plan id (1-based position in the sorted
  // sources), never by timing.
  bool Owns(std::int64_t model_id) const { return (model_id - 1) % count == index; }
  bool operator==(const ShardSpec&) const = default;
};

// The "priors" stage (needs bags for every model): each model scanned by the simulated sensor
// (the scan benchmark's ring of cameras) around each of its first `centres` bounding-box face
// directions at each of `omegas`, the scans searched against the release without the model and
// their top `top_k` verified (align/verify.h, its defaults); the scores are the hub
// correction's priors (align/fit_priors.h).
struct PriorOptions {
  std::vector<SolidAngle> omegas = {SolidAngle::k0, SolidAngle::kPi};
  int centres = 6;
  int top_k = 20;
  // Throws Error(kInvalidInput) "PriorOptions.<field> = <value>: must be ...".
  void Validate() const;
};

struct BuildOptions {
  // Directories of meshes, manifest .csv files or .cla files (see sources.h).
  std::vector<std::filesystem::path> inputs;
  // The release file; created if absent, resumed otherwise.
  std::filesystem::path out;
  // Classes for directory inputs (PSB .cla).
  std::optional<std::filesystem::path> classes;
  // Units of meshes in directories and .cla inputs.
  LengthUnit directory_units = LengthUnit::kUnitless;
  // Stages to run, in pipeline order.
  std::vector<std::string> stages = AllStages();
  // Worker threads; <= 0: all cores.
  int jobs = 0;
  // Planning scales (multiples of the reference size).
  std::vector<double> scales = {0.75, 1.0, 1.25, 1.5};
  // Depth view size in pixels (square).
  int view_resolution = 256;
  // How each rendered view becomes the 8-bit image features are computed on (canonical.h):
  // kSphere frames the model's bounding sphere (the seed paper); kSilhouette frames the
  // silhouette with depth tied to the image scale, which a scan can reproduce.
  Framing framing = Framing::kSphere;
  // When set, each model's view lattice is turned by a random rotation drawn from this seed
  // and the model's name, as if the model had been given a random pose (canonically posed
  // collections otherwise share the lattice between models and score unrealistically well).
  std::optional<std::uint64_t> view_rotation_seed;
  // The views' bags (the bags stage, sensor_views.h): the rendered views' own features, the
  // views seen by the simulated sensor through the query-cap function, or the two OR-ed.
  DbViews db_views = DbViews::kClean;
  // SIFT on each view.
  SiftOptions sift;
  // Codebook construction (jobs is taken from `jobs`).
  CodebookOptions codebook;
  // The "grasps" stage (needs only ingest): hands/NAME.json, force-closure grasps wanted per
  // model instance, the friction coefficient, the planner's seed and approach trials.
  std::string hand = "barrett";
  int grasps_per_instance = 15;
  double mu = 0.5;
  std::uint64_t grasp_seed = 1;
  int grasp_trials = 800;
  // Stop an instance's trials once this many candidates passed the planner's screening
  // (PlannerOptions::enough_candidates); 0, the default: every trial (the paper's fixed budget).
  int grasp_enough_candidates = 0;
  // The "neighbours" stage (needs bags for every model): how many, at which solid angle, by
  // which distance option (neighbours.h).
  NeighbourOptions neighbours;
  // The "crosstests" stage (needs grasps and neighbours): each grasp on this many of its
  // model's nearest neighbours, by approach-to-contact from this back-off (transfer.h).
  int crosstest_neighbours = 10;
  TransferOptions transfer;
  // The analysis there: the static test (the default) or the dynamic one (grasp_analysis.h).
  GraspAnalysis crosstest_analysis = GraspAnalysis::kStatic;
  // The "priors" stage.
  PriorOptions priors;
  // Where to write each model's view PNGs and contact sheet (none when empty).
  std::optional<std::filesystem::path> dump_views;
  // No progress output.
  bool quiet = false;
  // Work-directory mode (cluster.h): the per-model stages work only on this shard's models, and
  // ingest stores each under its plan id (its position in the sorted sources, plus one) and its
  // instances under (plan id - 1) x scales + scale index + 1. Unset: every model, next free ids.
  std::optional<ShardSpec> shard;
  // The inputs as DescribeInputsJson describes them, when already described (a work-directory
  // plan hashes the inputs once, not once per shard and step). Unset: described by RunBuild.
  std::optional<std::string> inputs_json;

  // Throws Error(kInvalidInput) "BuildOptions.<field> = <value>: must be ..." (or the nested
  // struct's own message, "SiftOptions.contrast_threshold = ..."). RunBuild calls it first.
  void Validate() const;
};

struct StageTiming {
  std::string stage;
  double seconds = 0;
  std::size_t models_done = 0;
};

struct BuildReport {
  std::size_t models_in_release = 0;
  std::size_t models_added = 0;
  std::vector<store::RejectRecord> rejects;  // every reject in the release
  std::size_t ignored_files = 0;
  std::vector<StageTiming> timings;
  bool complete = false;  // every requested stage done for every model
  // Why not complete: one line per stage left undone ("stage grasps: 3 models not done ...").
  std::vector<std::string> incomplete_reasons;

  // Human-readable report (models ok / rejected with reasons, time per stage).
  std::string Text() const;
};

BuildReport RunBuild(const BuildOptions& options);

// The parameters that determine a release's content (what its readers get back).
store::ReleaseParameters ReleaseParametersFor(const BuildOptions& options);
// ReleaseParametersFor(options).ToJson(): what the release records.
std::string ParametersJson(const BuildOptions& options);

}  // namespace capgrasp::release
