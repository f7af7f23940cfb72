// The parameters a release was built with, as its `releases.parameters_json` records them. The
// builder writes ToJson(); every reader (GraspDatabase, and through it the server, the
// evaluations and the tools) parses FromJson(), so a key the builder writes is the key every
// reader reads. FromJson refuses a missing key, an unknown key or a value of the wrong type,
// naming its path ("release parameters.sift.contrast_threshold"): nothing falls back to a
// default. Each options struct inside reads and writes its own part (SiftOptions::FromJson,
// CodebookOptions::FromJson, CanonicalViewOptions::FromJson).
// Value types; pure functions, thread-safe.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "capgrasp/features/codebook.h"
#include "capgrasp/features/sift.h"
#include "capgrasp/geometry/scales.h"
#include "capgrasp/geometry/units.h"
#include "capgrasp/query/scan_cap.h"
#include "capgrasp/views/canonical.h"
#include "capgrasp/views/model_views.h"

namespace capgrasp::store {

// The "grasps" stage's parameters.
struct GraspParameters {
  std::string hand = "barrett";  // hands/NAME.json
  double mu = 0.5;               // friction coefficient
  int grasps_per_instance = 15;  // force-closure grasps wanted per model instance
  std::uint64_t seed = 1;        // planner seed
  int trials = 800;              // approach trials per instance
  // Trials stop once this many candidates are found (0: every trial). Written to the JSON only
  // when set, so releases built without it keep their parameters text and release id.
  int enough_candidates = 0;

  bool operator==(const GraspParameters&) const = default;
};

// The .cla file classing directory inputs, by canonical path and content (a rerun from
// another directory or spelling resumes).
struct ClassesFile {
  std::string path;    // canonical, absolute
  std::string sha256;  // of the file's bytes, hex

  bool operator==(const ClassesFile&) const = default;
};

// The "neighbours" stage's parameters.
struct NeighbourParameters {
  int count = 20;                                // neighbours stored per model
  double omega_sr = 4 * 3.14159265358979323846;  // CapSet solid angle
  std::string distance = "paper";                // "paper" (eq. 3 Jaccard) or "idf"
  std::string alignment = "whole model, view 0, aligner defaults";

  bool operator==(const NeighbourParameters&) const = default;
};

// The "crosstests" stage's parameters (the transfer test of grasp/transfer.h).
struct CrossTestParameters {
  int neighbours = 10;  // each grasp tested on this many of its model's nearest
  std::string transfer = "approach-to-contact";
  double backoff_m = 0.03;
  double max_travel_m = 0.08;
  double approach_gap_m = 1.5e-4;
  // The analysis after approach-to-contact: "static" or "dynamic" (recorded only when not
  // static, so releases from before the option read back the same).
  std::string analysis = "static";

  bool operator==(const CrossTestParameters&) const = default;
};

// The "priors" stage's parameters (the hub correction's fit priors, release/priors_stage.cc):
// the nominal solid angles of the simulated scans, the bounding-box face directions scanned per
// model, and the candidates verified per scan. Written to the JSON only when not the defaults,
// so releases built before the stage keep their text and release id (and can gain the stage).
struct PriorParameters {
  std::vector<std::string> omegas = {"0", "pi"};
  int centres = 6;
  int top_k = 20;

  bool operator==(const PriorParameters&) const = default;
};

struct ReleaseParameters {
  // Planning scales (multiples of the reference size), one model instance each.
  std::vector<double> scales = {0.75, 1.0, 1.25, 1.5};
  // Depth view size in pixels (square).
  int view_resolution = 256;
  // Views per model (kNumViews; a release of another lattice is refused by readers).
  int views = kNumViews;
  // Bounding-sphere radius unitless meshes are scaled to.
  double toy_reference_radius_m = kToyReferenceRadiusM;
  // Model views: camera distance in bounding radii (ModelViewOptions::distance_factor).
  double distance_factor = ModelViewOptions{}.distance_factor;
  // Units of directory and .cla inputs.
  LengthUnit directory_units = LengthUnit::kUnitless;
  // The .cla file classing directory inputs, when one was given.
  std::optional<ClassesFile> classes;
  // How a rendered view became its 8-bit feature image.
  Framing framing = Framing::kSphere;
  // The seed turning each model's view lattice, when set.
  std::optional<std::uint64_t> view_rotation_seed;
  // The views' bags: "clean" (the rendered views' features), "sensor" (the views seen by the
  // simulated sensor through the query-cap function) or "both" (OR-ed). Written to the JSON
  // only when not clean, so releases built before the option keep their text and release id.
  std::string db_views = "clean";
  // The canonical view (its size is view_resolution).
  CanonicalViewOptions canonical;
  SiftOptions sift;
  CodebookOptions codebook;  // jobs is not recorded (results do not depend on it)
  GraspParameters grasps;
  NeighbourParameters neighbours;
  CrossTestParameters crosstests;
  PriorParameters priors;

  // Canonical JSON (the builder's, compared byte for byte on a resumed build).
  std::string ToJson() const;
  // Throws Error(kInvalidInput) naming the key at fault.
  static ReleaseParameters FromJson(const std::string& text);
  // The query-cap options a scan needs to be comparable with this release's views: framing,
  // canonical view, sphere distance factor, SIFT (the rest at QueryCapOptions' defaults).
  QueryCapOptions QueryOptions() const;

  bool operator==(const ReleaseParameters&) const;
};

}  // namespace capgrasp::store
