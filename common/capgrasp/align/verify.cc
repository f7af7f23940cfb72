#include "capgrasp/align/verify.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <optional>
#include <string>

#include "capgrasp/align/measures.h"
#include "capgrasp/geometry/stats.h"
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
                                {"reverse_weight", reverse_weight},
                                {"depth_weight", depth_weight}})
    if (!(w >= 0) || !std::isfinite(w)) bad(name, "must be finite and >= 0");
  if (!(forward_weight > 0)) bad("forward_weight", "must be > 0 (the term always scored)");
  if (!(reverse_max_slope >= 0) || !std::isfinite(reverse_max_slope))
    bad("reverse_max_slope", "must be finite and >= 0");
  if (scale_factors.empty() || scale_factors.size() > 16)
    bad("scale_factors",
        "has " + std::to_string(scale_factors.size()) + " entries, expected 1..16");
  for (double f : scale_factors)
    if (!(f >= 0.2 && f <= 5))
      bad("scale_factors", "holds " + std::to_string(f) + ", expected 0.2..5");
}

VerifySource MakeVerifySource(const AlignSource& scan, const VerifyOptions& options) {
  options.Validate();
  if (scan.points.size() < 10 || scan.icp_points.size() < 10)
    ThrowInvalid("verify source: the scan has " + std::to_string(scan.points.size()) +
                 " points and " + std::to_string(scan.icp_points.size()) +
                 " fit points, at least 10 of each needed");
  VerifySource v;
  const ScanSize size = EstimateScanSize(scan.points.points, scan.center_direction);
  v.size_m = size.estimate_m;
  v.silhouette_m = size.silhouette_radius_m;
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

struct ReverseTerms {
  std::optional<double> nearest;  // in [0, 1]: the model's visible surface -> scan points
  std::optional<double> depth;    // in [0, 1]: the depth / silhouette comparison
};

// The model rendered in each of the scaled scan's cameras under `pose` (scan -> model), about
// `pixels` across the model's bounding sphere. nearest: mean over the rendered model pixels of
// the distance to the nearest scan point, capped at cap_m (scaled units), over cap_m. depth:
// the scan points splatted into the same pixels (their depth range per pixel); per pixel the
// model depth's distance to that range, capped, over cap_m, and 1 for a pixel that only the
// model (space the camera saw empty) or, with `depth_union`, only the scan covers. Either is
// none when no camera sees the model.
ReverseTerms Reverse(const VerifySource& scan,
                     const AlignSource& scaled,
                     const AlignModel& model,
                     const Eigen::Isometry3d& pose,
                     double scale,
                     double cap_m,
                     const VerifyOptions& options) {
  const bool want_nearest = options.reverse_weight > 0 && scan.index;
  const bool want_depth = options.depth_weight > 0;
  double near_sum = 0, depth_sum = 0;
  long near_count = 0, depth_count = 0;
  const double r = model.radius_m * 1.1;
  const Eigen::Isometry3d scan_from_model = pose.inverse();
  std::vector<float> zmin, zmax;
  for (const ScanCamera& cam : scaled.cameras) {
    const Eigen::Isometry3d cam_to_model = pose * cam.camera_to_world;
    const Eigen::Vector3d c = cam_to_model.inverse() * model.center_of_mass;
    if (!(c.z() > r * 1.05)) continue;  // the model around the camera: no crop to render
    const PinholeIntrinsics& k = cam.intrinsics;
    const Eigen::Vector2d px = k.Project(c);
    const double rad = std::max(k.fx, k.fy) * r / (c.z() - r);
    const int stride = std::max(1, static_cast<int>(2 * rad / options.visibility_pixels));
    double lo_u = px.x() - rad, hi_u = px.x() + rad, lo_v = px.y() - rad, hi_v = px.y() + rad;
    const Eigen::Isometry3d world_to_cam = cam.camera_to_world.inverse();
    if (want_depth && options.depth_union)  // the window holds the scan's pixels as well
      for (const Eigen::Vector3d& p : scaled.points.points)
        if (const Eigen::Vector3d q = world_to_cam * p; q.z() > 0) {
          const Eigen::Vector2d uv = k.Project(q);
          lo_u = std::min(lo_u, uv.x()), hi_u = std::max(hi_u, uv.x());
          lo_v = std::min(lo_v, uv.y()), hi_v = std::max(hi_v, uv.y());
        }
    const int u0 = std::max(0, static_cast<int>(std::floor(lo_u)));
    const int v0 = std::max(0, static_cast<int>(std::floor(lo_v)));
    const int u1 = std::min(k.width - 1, static_cast<int>(std::ceil(hi_u)));
    const int v1 = std::min(k.height - 1, static_cast<int>(std::ceil(hi_v)));
    if (u1 < u0 || v1 < v0) continue;
    const PinholeIntrinsics crop = k.Crop(u0, v0, u1, v1, stride);
    const DepthImage d =
        RenderDepth(model.surface->scene(), crop, cam_to_model, RenderOptions{.jobs = 1});
    const std::size_t cells = static_cast<std::size_t>(d.width) * d.height;
    if (want_depth) {
      zmin.assign(cells, std::numeric_limits<float>::infinity());
      zmax.assign(cells, -std::numeric_limits<float>::infinity());
      for (const Eigen::Vector3d& p : scaled.points.points)
        if (const Eigen::Vector3d q = world_to_cam * p; q.z() > 0) {
          const Eigen::Vector2d uv = crop.Project(q);
          const int u = static_cast<int>(std::lround(uv.x()));
          const int v = static_cast<int>(std::lround(uv.y()));
          if (u < 0 || v < 0 || u >= d.width || v >= d.height) continue;
          const std::size_t i = static_cast<std::size_t>(v) * d.width + u;
          zmin[i] = std::min(zmin[i], static_cast<float>(q.z()));
          zmax[i] = std::max(zmax[i], static_cast<float>(q.z()));
        }
    }
    for (int v = 0; v < d.height; ++v)
      for (int u = 0; u < d.width; ++u) {
        const float z = d.at(u, v);
        const std::size_t i = static_cast<std::size_t>(v) * d.width + u;
        if (z > 0 && options.reverse_max_slope > 0) {
          // Surface the sensor does not return (grazing, or beside a depth jump): not scored.
          const double step = options.reverse_max_slope * z / crop.fx;
          bool steep = false;
          for (auto [du, dv] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
            const int un = u + du, vn = v + dv;
            if (un < 0 || vn < 0 || un >= d.width || vn >= d.height) continue;
            const float zn = d.at(un, vn);
            if (zn > 0 && std::abs(zn - z) > step) steep = true;
          }
          if (steep) continue;
        }
        if (want_depth) {
          const bool seen = zmin[i] <= zmax[i];
          if (z > 0 && seen) {
            const double off =
                std::max({0.0, zmin[i] - static_cast<double>(z), static_cast<double>(z) - zmax[i]});
            depth_sum += std::min(off, cap_m) / cap_m;
            ++depth_count;
          } else if (z > 0 || (seen && options.depth_union)) {
            depth_sum += 1;
            ++depth_count;
          }
        }
        if (want_nearest && z > 0) {
          const Eigen::Vector3d p = scan_from_model * (cam_to_model * (crop.PixelRay(u, v) * z));
          double d2 = 0;
          const Eigen::Vector3d pu = p / scale;  // the index holds the unscaled scan
          const int j = scan.index->Nearest(pu, &d2);
          double dist = std::sqrt(d2) * scale;
          if (options.reverse_to_plane && j >= 0) {
            // To the scan point's tangent plane within the cap around it: the points are a
            // sampling of the surface a few millimetres apart, not the surface.
            const Eigen::Vector3d& n = scan.source.points.normals[static_cast<std::size_t>(j)];
            dist = std::abs(n.dot(pu - scan.source.points.points[static_cast<std::size_t>(j)])) *
                       scale +
                   std::max(0.0, dist - cap_m);
          }
          near_sum += std::min(dist, cap_m) / cap_m;
          ++near_count;
        }
      }
  }
  ReverseTerms out;
  if (near_count > 0) out.nearest = near_sum / static_cast<double>(near_count);
  if (depth_count > 0) out.depth = depth_sum / static_cast<double>(depth_count);
  return out;
}

// The robust cost (IcpResult::robust_cost_m: per fit point the distance capped at cap_m, the
// cap without a normal-compatible sample near) with each point's distance to its nearest
// model sample's tangent plane, plus how far beyond the cap that sample lies.
double PlaneCost(const OrientedPoints& fit,
                 const AlignModel& model,
                 const Eigen::Isometry3d& pose,
                 double cap_m,
                 double normal_max_deg) {
  if (fit.size() == 0) return std::numeric_limits<double>::infinity();
  const double cos_max = std::cos(normal_max_deg * std::numbers::pi / 180);
  double cost = 0;
  for (std::size_t i = 0; i < fit.size(); ++i) {
    const Eigen::Vector3d p = pose * fit.points[i];
    double d2 = 0;
    const int j = model.index.Nearest(p, &d2);
    if (j < 0) {
      cost += cap_m;
      continue;
    }
    const Eigen::Vector3d& nq = model.samples.normals[static_cast<std::size_t>(j)];
    double dot = nq.dot(pose.linear() * fit.normals[i]);
    if (!model.signed_normals) dot = std::abs(dot);
    if (dot < cos_max) {
      cost += cap_m;
      continue;
    }
    const double d = std::abs(nq.dot(p - model.samples.points[static_cast<std::size_t>(j)])) +
                     std::max(0.0, std::sqrt(d2) - cap_m);
    cost += std::min(d, cap_m);
  }
  return cost / static_cast<double>(fit.size());
}

// The aligner's options of the check.
AlignOptions CheckAlignOptions(const VerifyOptions& options) {
  AlignOptions o;
  o.rough.candidate_views = options.candidate_views;
  o.rough.grid_cells_per_radius = options.silhouette_cells_per_radius;
  o.rough.visible_centroid = options.visible_centroid;
  o.symmetry_turns = options.symmetry_turns;
  o.principal_axes_starts = options.principal_axes_starts;
  o.screen_points = options.screen_points;
  o.screen_iterations = options.screen_iterations;
  o.refine_count = options.refine_count;
  o.select_points = options.fit_points;
  o.select_iterations = options.refine_iterations;
  o.select_score = AlignOptions::SelectScore::kRobustCost;
  return o;
}

// The rough stage's and the principal axes' starts turned and screened at one scale: the
// refine_count best hypotheses (scaled scan -> model).
std::vector<Eigen::Isometry3d> ScreenedHypotheses(const AlignSource& source,
                                                  const AlignModel& model,
                                                  const VerifyOptions& options) {
  const AlignOptions o = CheckAlignOptions(options);
  std::vector<Eigen::Isometry3d> starts;
  for (const RoughCandidate& c : RoughCandidates(source, model, o.rough))
    starts.push_back(c.transform);
  if (options.principal_axes_starts)
    for (const Eigen::Isometry3d& t : PrincipalAxesStarts(source, model)) starts.push_back(t);
  if (options.visible_centroid)
    for (Eigen::Isometry3d& t : starts) {
      RoughCandidate c;
      c.transform = t;
      CorrectVisibleCentroid(source, model, &c, 1);
      t = c.transform;
    }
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

// The short ICP of each hypothesis at one scale (seed grid), the exact robust cost (k-d tree)
// of each, then the terms of the best: the check at that scale.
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
  const double cap_m = o.icp.inlier_radius_fraction * model.radius_m;
  const bool reverse = options.visibility_pixels > 0 && !source.cameras.empty() && model.surface &&
                       (options.reverse_weight > 0 || options.depth_weight > 0);
  // The terms of one pose; the fit their weighted mean.
  auto terms = [&](const Eigen::Isometry3d& pose, double forward_m) {
    FitCheck c;
    c.scale = scale;
    c.pose = pose;
    c.forward = std::clamp(forward_m / cap_m, 0.0, 1.0);
    double sum = options.forward_weight * c.forward;
    double weight = options.forward_weight;
    if (reverse) {
      const ReverseTerms back = Reverse(scan, source, model, pose, scale, cap_m, options);
      if (back.nearest) c.reverse = *back.nearest;
      if (back.depth) c.depth = *back.depth;
      if (back.nearest) sum += options.reverse_weight * *back.nearest;
      if (back.nearest) weight += options.reverse_weight;
      if (back.depth) sum += options.depth_weight * *back.depth, weight += options.depth_weight;
    }
    c.fit = sum / weight;
    return c;
  };
  FitCheck out;
  out.fit = std::numeric_limits<double>::infinity();
  double best = std::numeric_limits<double>::infinity();
  Eigen::Isometry3d best_pose = Eigen::Isometry3d::Identity();
  for (const Eigen::Isometry3d& pose : hypotheses) {
    const Eigen::Isometry3d refined = Icp(fit, model, pose, grid).transform;
    const double cost = options.forward_to_plane
                            ? PlaneCost(fit, model, refined, cap_m, o.icp.normal_max_deg)
                            : Icp(fit, model, refined, exact).robust_cost_m;
    if (!std::isfinite(cost)) continue;
    if (options.select_by_fit) {
      // Every refined hypothesis's whole fit: a pose that puts the scan on the model's surface
      // but shows the cameras model surface where they saw none loses to the one that does not.
      const FitCheck c = terms(refined, cost);
      if (c.fit < out.fit) out = c;
    } else if (cost < best) {
      best = cost, best_pose = refined;
    }
  }
  if (!options.select_by_fit && std::isfinite(best)) out = terms(best_pose, best);
  if (!std::isfinite(out.fit))
    ThrowInvalid("verify: no hypothesis could be scored (no fit points)");
  return out;
}

}  // namespace

FitCheck CheckFit(const VerifySource& scan, const AlignModel& model, const VerifyOptions& options) {
  options.Validate();
  if (!(model.radius_m > 0)) ThrowInvalid("verify: the model's radius is not positive");
  const double estimate = model.radius_m / scan.size_m;
  FitCheck out;
  out.fit = std::numeric_limits<double>::infinity();
  if (options.silhouette_scale && scan.silhouette_m > 0) {
    // The whole check at each rough-stage view's outline scale.
    const OrientedPoints few = Subsample(model.samples, 2000);
    const std::vector<std::pair<int, int>> views =
        RankViews(model, scan.source.cap, scan.source.omega_sr);
    for (int i = 0; i < options.candidate_views && i < static_cast<int>(views.size()); ++i) {
      const Eigen::Vector3d d = model.view_directions[views[i].first].normalized();
      std::vector<Eigen::Vector3d> flat;
      flat.reserve(few.size());
      for (const Eigen::Vector3d& p : few.points) flat.push_back(p - p.dot(d) * d);
      Eigen::Vector3d c;
      double r = 0;
      BoundingSphere(flat, c, r);
      const double scale = r / scan.silhouette_m;
      if (!(scale > 0) || !std::isfinite(scale)) continue;
      const AlignSource source = ScaledSource(scan.source, scale);
      const std::vector<Eigen::Isometry3d> hypotheses = ScreenedHypotheses(source, model, options);
      const FitCheck c2 = FitAtScale(scan, source, model, hypotheses, scale, options);
      if (c2.fit < out.fit) out = c2;
    }
  }
  std::vector<Eigen::Isometry3d> at_estimate;
  if (options.scale_refine_only)
    at_estimate = ScreenedHypotheses(ScaledSource(scan.source, estimate), model, options);
  for (double factor : options.scale_factors) {
    const double scale = estimate * factor;
    const AlignSource source = ScaledSource(scan.source, scale);
    std::vector<Eigen::Isometry3d> hypotheses;
    if (options.scale_refine_only)
      for (const Eigen::Isometry3d& pose : at_estimate)
        hypotheses.push_back(PoseAtScale(pose, scan.source.centroid, estimate, scale));
    else
      hypotheses = ScreenedHypotheses(source, model, options);
    const FitCheck c = FitAtScale(scan, source, model, hypotheses, scale, options);
    if (c.fit < out.fit) out = c;  // ties: the earlier scale
  }
  return out;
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
  at.refine_iterations = 0;
  at.select_by_fit = false;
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
