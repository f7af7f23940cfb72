// Geometric verification of a scan's nearest models: the top K of the bag search (eq. 1)
// re-ranked by how well the scan's own points fit each model after a quick alignment. The bag
// keeps which words the scan shows and throws its 3D points away; two shapes with alike local
// features (a chair and a table) share words but not a surface, and the fit tells them apart.
//
// For each candidate model: the scan is scaled so its estimated bounding radius
// (EstimateScanSize) is the model's (the scale comes from the scan: a scan and a model of the
// same shape fit at any size), thinned (silhouette points, fit points), then the aligner's
// rough stage on the views sharing most words (RoughCandidates) and the principal-axes starts,
// each turned by the model's principal-frame turns, screened by a cheap seed-grid ICP, the
// best few refined by a short ICP (SelectStart). The fit is the smallest robust cost
// (IcpResult::robust_cost_m: every fit point's distance to the surface capped at the inlier
// radius, the cap for a point with no normal-compatible surface near it) over that cap: 0 when
// every point lies on the surface, 1 when none is near it. No ground truth is used.
// With visibility_pixels, the reverse as well: the model surface the scan's cameras would see
// under the fitted pose, scored against the scan's points (model surface where the camera saw
// nothing is evidence against the model); the fit is the weighted mean of both. ScoreFit
// scores a given pose. What was tried on the fit and lost (a depth and silhouette term, the
// reverse distance to tangent planes, scale searches, other starts) is in docs/results.md,
// "What we tried".
// The score that orders the K: fit + bag_weight * eq. 1 distance; the models after the K keep
// the bag's order. The defaults are the measured best (docs/results.md, "Scan queries").
// Thread-safe: everything is per call; the scan source and the models are only read.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <limits>
#include <memory>
#include <span>
#include <vector>

#include "capgrasp/align/aligner.h"
#include "capgrasp/features/bag.h"

namespace capgrasp::align {

struct VerifyOptions {
  int top_k = 20;                // bag-search candidates re-ranked (the rest keep their order)
  double bag_weight = 1;         // score = fit + bag_weight * eq. 1 distance
  std::size_t fit_points = 300;  // scan points of the short ICP and the robust cost
  std::size_t silhouette_points = 3000;  // scan points of the rough stage's silhouettes
  int candidate_views = 1;               // rough stage: model views by shared words
  int silhouette_cells_per_radius = 16;  // rough stage grid (Align: 32)
  int symmetry_turns = 4;                // turns of each start (AlignOptions::symmetry_turns)
  bool principal_axes_starts = true;     // the 4 principal-axes starts as well
  std::size_t screen_points = 100;       // the cheap screen (seed-grid correspondences)
  int screen_iterations = 4;
  int refine_count = 2;       // hypotheses refined after the screen
  int refine_iterations = 8;  // short ICP on fit_points
  // > 0: the fit also asks the reverse: the model surface the scan's cameras would see under
  // the fitted pose (rendered this many pixels across the model in each camera) must lie near
  // scan points. A model larger than the object, or with parts where the scan saw free space,
  // then costs what it shows. 0: scan -> model only.
  int visibility_pixels = 16;
  // The fit: the weighted mean of its terms, each in [0, 1] (the reverse drops out when it
  // cannot be scored, e.g. no camera sees the model). forward: the scan -> model robust cost
  // over the cap. reverse: over the rendered model pixels, the capped distance to the nearest
  // scan point.
  double forward_weight = 1;
  double reverse_weight = 1;
  // Both terms' cap (the inlier radius), as a share of the model's radius.
  double inlier_radius_fraction = 0.05;
  // Throws Error(kInvalidInput) naming the bad field and value.
  void Validate() const;
};

// A scan thinned once for verification against many models (its points and fit points
// subsampled, its size estimated). Throws Error(kInvalidInput) for a source with fewer than 10
// points or a degenerate size.
struct VerifySource {
  AlignSource source;  // thinned: points <= silhouette_points, icp_points <= fit_points
  double size_m = 0;   // EstimateScanSize of the full scan
  // Over source.points, for the reverse fit (built when options.visibility_pixels > 0).
  std::shared_ptr<const PointIndex> index;
};
VerifySource MakeVerifySource(const AlignSource& scan, const VerifyOptions& options = {});

struct FitCheck {
  double fit = 1;  // robust cost over the inlier radius, in [0, 1]: 0 = every point on the surface
  double scale = 1;  // the scan was scaled by this to the model's radius
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // scaled scan -> model
  // The fit's terms, each in [0, 1] (NaN: not scored): scan -> model, reverse.
  double forward = std::numeric_limits<double>::quiet_NaN();
  double reverse = std::numeric_limits<double>::quiet_NaN();
};

// The fit of the scan to one model (the steps above).
FitCheck CheckFit(const VerifySource& scan, const AlignModel& model, const VerifyOptions& options);

// The fit's terms of the scan scaled by `scale` at `pose` (scaled scan -> model), no search:
// e.g. a known pose's figures against the check's.
FitCheck ScoreFit(const VerifySource& scan,
                  const AlignModel& model,
                  const Eigen::Isometry3d& pose,
                  double scale,
                  const VerifyOptions& options);

struct VerifiedMatch {
  CapMatch match;                                         // as the bag search gave it
  double fit = std::numeric_limits<double>::quiet_NaN();  // NaN beyond the top K (not checked)
  double score = std::numeric_limits<double>::infinity();
  // The check's pose (the scan scaled by `scale` -> model); scale NaN beyond the top K.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  double scale = std::numeric_limits<double>::quiet_NaN();
  FitCheck check;  // the check's terms (beyond the top K: not checked)
};

// `matches`: the bag search's order (best first), `models[i]` the prepared model of
// matches[i] (at least min(top_k, matches.size()) of them; entries beyond may be null). The
// first top_k by score (ties: bag order), then the rest in bag order. With a pool, the checks
// run on it (the same result with any pool or none). Throws Error(kInvalidInput) for a null
// model within the top K or too few models.
std::vector<VerifiedMatch> Rerank(const VerifySource& scan,
                                  std::span<const CapMatch> matches,
                                  std::span<const AlignModel* const> models,
                                  const VerifyOptions& options,
                                  ThreadPool* pool = nullptr);

}  // namespace capgrasp::align
