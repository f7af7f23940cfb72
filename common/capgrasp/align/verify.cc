#include "capgrasp/align/verify.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>
#include <string>

#include "capgrasp/align/measures.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/thread_pool.h"
#include "capgrasp/views/depth_render.h"

namespace capgrasp::align {

void VerifyOptions::Validate() const {
  auto bad = [](const std::string& field, const std::string& what) {
    ThrowInvalid("verify options: " + field + " " + what);
  };
  if (top_k < 1 || top_k > 1000) bad("top_k", "= " + std::to_string(top_k) + ", expected 1..1000");
  if (!(bag_weight >= 0) || !std::isfinite(bag_weight))
    bad("bag_weight", "must be finite and >= 0");
  if (fit_points < 10) bad("fit_points", "= " + std::to_string(fit_points) + ", expected >= 10");
  if (silhouette_points < 10)
    bad("silhouette_points", "= " + std::to_string(silhouette_points) + ", expected >= 10");
  if (candidate_views < 1 || candidate_views > kNumViews)
    bad("candidate_views", "= " + std::to_string(candidate_views) + ", expected 1..60");
  if (symmetry_turns != 0 && symmetry_turns != 1 && symmetry_turns != 4 && symmetry_turns != 24)
    bad("symmetry_turns", "= " + std::to_string(symmetry_turns) + ", expected 0, 1, 4 or 24");
  if (silhouette_cells_per_radius < 4 || silhouette_cells_per_radius > 128)
    bad("silhouette_cells_per_radius",
        "= " + std::to_string(silhouette_cells_per_radius) + ", expected 4..128");
  if (screen_points < 10)
    bad("screen_points", "= " + std::to_string(screen_points) + ", expected >= 10");
  if (screen_iterations < 0 || screen_iterations > 100)
    bad("screen_iterations", "= " + std::to_string(screen_iterations) + ", expected 0..100");
  if (refine_count < 1 || refine_count > 100)
    bad("refine_count", "= " + std::to_string(refine_count) + ", expected 1..100");
  if (visibility_pixels < 0 || visibility_pixels > 256)
    bad("visibility_pixels", "= " + std::to_string(visibility_pixels) + ", expected 0..256");
  if (refine_iterations < 0 || refine_iterations > 100)
    bad("refine_iterations", "= " + std::to_string(refine_iterations) + ", expected 0..100");
  for (const auto& [name, w] : {std::pair<const char*, double>{"forward_weight", forward_weight},
                                {"reverse_weight", reverse_weight}})
    if (!(w >= 0) || !std::isfinite(w)) bad(name, "must be finite and >= 0");
  if (!(forward_weight > 0)) bad("forward_weight", "must be > 0 (the term always scored)");
  if (!(inlier_radius_fraction > 0 && inlier_radius_fraction <= 0.5))
    bad("inlier_radius_fraction",
        "= " + std::to_string(inlier_radius_fraction) + ", expected in (0, 0.5]");
}

VerifySource MakeVerifySource(const AlignSource& scan, const VerifyOptions& options) {
  options.Validate();
  if (scan.points.size() < 10 || scan.icp_points.size() < 10)
    ThrowInvalid("verify source: the scan has " + std::to_string(scan.points.size()) +
                 " points and " + std::to_string(scan.icp_points.size()) +
                 " fit points, at least 10 of each needed");
  VerifySource v;
  v.size_m = EstimateScanSize(scan.points.points, scan.center_direction).estimate_m;
  if (!(v.size_m > 0) || !std::isfinite(v.size_m))
    ThrowInvalid("verify source: the scan's estimated size is not positive (all points equal?)");
  v.source.points = Subsample(scan.points, options.silhouette_points);
  v.source.icp_points = Subsample(scan.icp_points, options.fit_points);
  v.source.centroid = scan.centroid;
  v.source.center_direction = scan.center_direction;
  v.source.cap = scan.cap;
  v.source.omega_sr = scan.omega_sr;
  v.source.cameras = scan.cameras;
  if (options.visibility_pixels > 0)
    v.index = std::make_shared<const PointIndex>(v.source.points.points);
  return v;
}

namespace {

// The model rendered in each of the scaled scan's cameras under `pose` (scan -> model), about
// visibility_pixels across the model's bounding sphere: the mean over the model's pixels of the
// distance to the nearest scan point, capped at cap_m (scaled units), over cap_m; none when no
// camera sees the model.
std::optional<double> Reverse(const VerifySource& scan,
                              const AlignSource& scaled,
                              const AlignModel& model,
                              const Eigen::Isometry3d& pose,
                              double scale,
                              double cap_m,
                              const VerifyOptions& options) {
  if (!scan.index) return std::nullopt;
  double near_sum = 0;
  long near_count = 0;
  const double r = model.radius_m * 1.1;
  const Eigen::Isometry3d scan_from_model = pose.inverse();
  for (const ScanCamera& cam : scaled.cameras) {
    const Eigen::Isometry3d cam_to_model = pose * cam.camera_to_world;
    const Eigen::Vector3d c = cam_to_model.inverse() * model.center_of_mass;
    if (!(c.z() > r * 1.05)) continue;  // the model around the camera: no crop to render
    const PinholeIntrinsics& k = cam.intrinsics;
    const Eigen::Vector2d px = k.Project(c);
    const double rad = std::max(k.fx, k.fy) * r / (c.z() - r);
    const int stride = std::max(1, static_cast<int>(2 * rad / options.visibility_pixels));
    const int u0 = std::max(0, static_cast<int>(std::floor(px.x() - rad)));
    const int v0 = std::max(0, static_cast<int>(std::floor(px.y() - rad)));
    const int u1 = std::min(k.width - 1, static_cast<int>(std::ceil(px.x() + rad)));
    const int v1 = std::min(k.height - 1, static_cast<int>(std::ceil(px.y() + rad)));
    if (u1 < u0 || v1 < v0) continue;
    const PinholeIntrinsics crop = k.Crop(u0, v0, u1, v1, stride);
    const DepthImage d =
        RenderDepth(model.surface->scene(), crop, cam_to_model, RenderOptions{.jobs = 1});
    for (int v = 0; v < d.height; ++v)
      for (int u = 0; u < d.width; ++u) {
        const float z = d.at(u, v);
        if (!(z > 0)) continue;
        const Eigen::Vector3d p = scan_from_model * (cam_to_model * (crop.PixelRay(u, v) * z));
        double d2 = 0;
        scan.index->Nearest(p / scale, &d2);  // the index holds the unscaled scan
        near_sum += std::min(std::sqrt(d2) * scale, cap_m) / cap_m;
        ++near_count;
      }
  }
  if (near_count == 0) return std::nullopt;
  return near_sum / static_cast<double>(near_count);
}

// The aligner's options of the check.
AlignOptions CheckAlignOptions(const VerifyOptions& options) {
  AlignOptions o;
  o.rough.candidate_views = options.candidate_views;
  o.rough.grid_cells_per_radius = options.silhouette_cells_per_radius;
  o.rough.visible_centroid = false;  // its renders cost more than the fit gains here
  o.symmetry_turns = options.symmetry_turns;
  o.principal_axes_starts = options.principal_axes_starts;
  o.screen_points = options.screen_points;
  o.screen_iterations = options.screen_iterations;
  o.refine_count = options.refine_count;
  o.select_points = options.fit_points;
  o.select_iterations = options.refine_iterations;
  o.select_score = AlignOptions::SelectScore::kRobustCost;
  o.icp.inlier_radius_fraction = options.inlier_radius_fraction;
  return o;
}

// The rough stage's and the principal axes' starts turned and screened: the refine_count best
// hypotheses (scaled scan -> model).
std::vector<Eigen::Isometry3d> ScreenedHypotheses(const AlignSource& source,
                                                  const AlignModel& model,
                                                  const VerifyOptions& options) {
  const AlignOptions o = CheckAlignOptions(options);
  std::vector<Eigen::Isometry3d> starts;
  for (const RoughCandidate& c : RoughCandidates(source, model, o.rough))
    starts.push_back(c.transform);
  if (options.principal_axes_starts)
    for (const Eigen::Isometry3d& t : PrincipalAxesStarts(source, model)) starts.push_back(t);
  std::vector<std::pair<int, Eigen::Isometry3d>> hypotheses =
      StartHypotheses(source, model, starts, o);
  std::vector<Eigen::Isometry3d> out;
  if (static_cast<int>(hypotheses.size()) > options.refine_count) {
    // The screen on the seed grid (O(1) correspondences: the k-d tree's searches were 80% of
    // the time).
    IcpOptions grid = o.icp;
    if (model.index.has_seed_grid()) grid.correspondence = Correspondence::kSeedGrid;
    grid.max_iterations = options.screen_iterations;
    const OrientedPoints few = Subsample(source.icp_points, options.screen_points);
    std::vector<std::pair<double, std::size_t>> scored;
    for (std::size_t h = 0; h < hypotheses.size(); ++h) {
      const IcpResult r = Icp(few, model, hypotheses[h].second, grid);
      hypotheses[h].second = r.transform;
      scored.push_back({r.robust_cost_m, h});
    }
    std::stable_sort(
        scored.begin(), scored.end(), [](auto& a, auto& b) { return a.first < b.first; });
    for (int i = 0; i < options.refine_count; ++i)
      out.push_back(hypotheses[scored[i].second].second);
  } else {
    for (const auto& h : hypotheses) out.push_back(h.second);
  }
  return out;
}

// The short ICP of each hypothesis (seed grid), the exact robust cost (k-d tree) of each, and
// the terms at the best.
FitCheck FitAtScale(const VerifySource& scan,
                    const AlignSource& source,
                    const AlignModel& model,
                    std::span<const Eigen::Isometry3d> hypotheses,
                    double scale,
                    const VerifyOptions& options) {
  const AlignOptions o = CheckAlignOptions(options);
  IcpOptions grid = o.icp;
  if (model.index.has_seed_grid()) grid.correspondence = Correspondence::kSeedGrid;
  grid.max_iterations = options.refine_iterations;
  IcpOptions exact = o.icp;
  exact.max_iterations = 0;                       // the score only
  const OrientedPoints& fit = source.icp_points;  // already at most fit_points
  double best = std::numeric_limits<double>::infinity();
  Eigen::Isometry3d best_pose = Eigen::Isometry3d::Identity();
  for (const Eigen::Isometry3d& pose : hypotheses) {
    const Eigen::Isometry3d refined = Icp(fit, model, pose, grid).transform;
    const double cost = Icp(fit, model, refined, exact).robust_cost_m;
    if (cost < best) best = cost, best_pose = refined;
  }
  if (!std::isfinite(best)) ThrowInvalid("verify: no hypothesis could be scored (no fit points)");
  const double cap_m = o.icp.inlier_radius_fraction * model.radius_m;
  FitCheck out;
  out.scale = scale;
  out.pose = best_pose;
  out.forward = std::clamp(best / cap_m, 0.0, 1.0);
  // The fit: the weighted mean of the terms scored.
  double sum = options.forward_weight * out.forward;
  double weight = options.forward_weight;
  if (options.visibility_pixels > 0 && !source.cameras.empty() && model.surface &&
      options.reverse_weight > 0) {
    if (const auto back = Reverse(scan, source, model, best_pose, scale, cap_m, options)) {
      out.reverse = *back;
      sum += options.reverse_weight * out.reverse, weight += options.reverse_weight;
    }
  }
  out.fit = sum / weight;
  return out;
}

}  // namespace

FitCheck CheckFit(const VerifySource& scan, const AlignModel& model, const VerifyOptions& options) {
  options.Validate();
  if (!(model.radius_m > 0)) ThrowInvalid("verify: the model's radius is not positive");
  const double scale = model.radius_m / scan.size_m;
  const AlignSource source = ScaledSource(scan.source, scale);
  return FitAtScale(
      scan, source, model, ScreenedHypotheses(source, model, options), scale, options);
}

FitCheck ScoreFit(const VerifySource& scan,
                  const AlignModel& model,
                  const Eigen::Isometry3d& pose,
                  double scale,
                  const VerifyOptions& options) {
  options.Validate();
  if (!(model.radius_m > 0)) ThrowInvalid("verify: the model's radius is not positive");
  if (!(scale > 0) || !std::isfinite(scale)) ThrowInvalid("verify: the scale is not positive");
  VerifyOptions at = options;
  at.refine_iterations = 0;  // the pose as given
  const std::vector<Eigen::Isometry3d> one = {pose};
  return FitAtScale(scan, ScaledSource(scan.source, scale), model, one, scale, at);
}

std::vector<VerifiedMatch> Rerank(const VerifySource& scan,
                                  std::span<const CapMatch> matches,
                                  std::span<const AlignModel* const> models,
                                  const VerifyOptions& options,
                                  ThreadPool* pool) {
  options.Validate();
  const std::size_t k = std::min(matches.size(), static_cast<std::size_t>(options.top_k));
  if (models.size() < k)
    ThrowInvalid("verify: " + std::to_string(models.size()) + " models for the top " +
                 std::to_string(k) + " matches");
  std::vector<VerifiedMatch> out(matches.size());
  for (std::size_t i = 0; i < matches.size(); ++i) {
    out[i].match = matches[i];
    if (i < k && !models[i])
      ThrowInvalid("verify: no prepared model for match " + std::to_string(i) + " (model " +
                   std::to_string(matches[i].model) + ")");
  }
  auto check = [&](std::size_t i) {
    const FitCheck c = CheckFit(scan, *models[i], options);
    out[i].fit = c.fit;
    out[i].pose = c.pose;
    out[i].scale = c.scale;
    out[i].check = c;
    out[i].score = c.fit + options.bag_weight * matches[i].distance;
  };
  // Each check writes only its own slot.
  if (pool && k > 1)
    pool->ParallelFor(k, check);
  else
    for (std::size_t i = 0; i < k; ++i) check(i);
  std::stable_sort(
      out.begin(),
      out.begin() + static_cast<std::ptrdiff_t>(k),
      [](const VerifiedMatch& a, const VerifiedMatch& b) { return a.score < b.score; });
  return out;
}

}  // namespace capgrasp::align
