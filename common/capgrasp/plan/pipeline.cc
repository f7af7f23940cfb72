#include "capgrasp/plan/pipeline.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <optional>

#include "capgrasp/align/measures.h"
#include "capgrasp/grasp/collision.h"
#include "capgrasp/plan/point_grid.h"
#include "capgrasp/util/error.h"

namespace capgrasp::plan {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

void CheckDeadline(const PlanOptions& o, const char* stage) {
  if (o.deadline && Clock::now() > *o.deadline)
    throw DeadlineError(std::string("the request's time limit passed before ") + stage);
}

// body(i) for i in [0, n), on the pool when there is one; each i writes only its own slot.
void ForEach(ThreadPool* pool, std::size_t n, const std::function<void(std::size_t)>& body) {
  if (pool && n > 1)
    pool->ParallelFor(n, body);
  else
    for (std::size_t i = 0; i < n; ++i) body(i);
}

// Step 1 on one image: a copy of its depth with every pixel that is not the object set to 0.
DepthFrame Segment(const ScanImage& image, const std::optional<WorkspaceBox>& workspace, int i) {
  DepthFrame f = image.frame;
  f.depth_mm = image.frame.depth_mm.clone();
  const std::string who = "images[" + std::to_string(i) + "]";
  if (!image.mask.empty() &&
      (image.mask.type() != CV_8UC1 || image.mask.size() != f.depth_mm.size()))
    ThrowInvalid(who + ".mask: not an 8-bit mask of the depth image's size");
  for (int v = 0; v < f.depth_mm.rows; ++v) {
    auto* row = f.depth_mm.ptr<std::uint16_t>(v);
    const std::uint8_t* mask = image.mask.empty() ? nullptr : image.mask.ptr<std::uint8_t>(v);
    for (int u = 0; u < f.depth_mm.cols; ++u) {
      if (row[u] == 0) continue;
      bool keep = !mask || mask[u] != 0;
      if (keep && image.box)
        keep = u >= image.box->x && u < image.box->x + image.box->width && v >= image.box->y &&
               v < image.box->y + image.box->height;
      if (keep && workspace) {
        const Eigen::Vector3d p =
            f.camera_to_world * (f.intrinsics.PixelRay(u, v) * (row[u] * 1e-3));
        keep = (p.array() >= workspace->min_m.array()).all() &&
               (p.array() <= workspace->max_m.array()).all();
      }
      if (!keep) row[u] = 0;
    }
  }
  return f;
}

// Indices of the (at most) two instances whose radii bracket `size_m`.
std::vector<std::size_t> BracketingInstances(const std::vector<PreparedInstance>& inst,
                                             double size_m) {
  if (inst.size() <= 1)
    return inst.empty() ? std::vector<std::size_t>{} : std::vector<std::size_t>{0};
  std::size_t hi = 0;
  while (hi < inst.size() && inst[hi].info.sphere_radius_m < size_m) ++hi;
  if (hi == 0) return {0, 1};
  if (hi == inst.size()) return {inst.size() - 2, inst.size() - 1};
  return {hi - 1, hi};
}

// Depth of `p` inside a primitive (> 0 inside), from its own frame.
double DepthInside(const Primitive& prim, const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = prim.pose.inverse() * p;
  switch (prim.kind) {
    case Primitive::Kind::kBox:
      return (prim.half_size - q.cwiseAbs()).minCoeff();
    case Primitive::Kind::kSphere:
      return prim.radius - q.norm();
    case Primitive::Kind::kCapsule: {
      const double z = std::clamp(q.z(), -prim.half_length, prim.half_length);
      return prim.radius - (q - Eigen::Vector3d(0, 0, z)).norm();
    }
  }
  return -1;
}

struct Candidate {
  int neighbour = -1;
  std::size_t instance = 0;  // index into the prepared model's instances
  const store::StoredGrasp* stored = nullptr;
  Eigen::Isometry3d palm_world = Eigen::Isometry3d::Identity();
  int closed = 0, tested = 0;
  double epsilon_sum = 0;  // of the closed results and its own
  int epsilon_count = 0;
  double MeanEpsilon() const { return epsilon_count ? epsilon_sum / epsilon_count : 0; }
};

}  // namespace

std::string_view CrossTestSourceName(CrossTestSource source) {
  return source == CrossTestSource::kStored ? "stored" : "live";
}
std::string_view ScanCheckName(ScanCheck check) {
  switch (check) {
    case ScanCheck::kDrop:
      return "drop";
    case ScanCheck::kFlag:
      return "flag";
    case ScanCheck::kDemote:
      return "demote";
    case ScanCheck::kSkip:
      break;
  }
  return "skip";
}

void PlanOptions::Validate() const {
  auto bad = [](const std::string& field, const std::string& what) {
    ThrowInvalid("plan options: " + field + " " + what);
  };
  if (k < 1 || k > 64) bad("k", "= " + std::to_string(k) + ", expected 1..64");
  if (top_n < 1 || top_n > 1000) bad("top_n", "= " + std::to_string(top_n) + ", expected 1..1000");
  if (extend_k < 0 || extend_k > 64)
    bad("extend_k", "= " + std::to_string(extend_k) + ", expected 0..64");
  if (!(extend_below_inlier >= 0 && extend_below_inlier <= 1))
    bad("extend_below_inlier", "must be in [0, 1]");
  if (!(scan_penetration_m >= 0) || !std::isfinite(scan_penetration_m))
    bad("scan_penetration_m", "must be finite and >= 0");
  if (scan_penetration_points < 1) bad("scan_penetration_points", "must be >= 1");
  if (!(pregrasp_backoff_m >= 0) || !std::isfinite(pregrasp_backoff_m))
    bad("pregrasp_backoff_m", "must be finite and >= 0");
  if (neighbour_ids.size() > 64)
    bad("neighbour_ids", "holds " + std::to_string(neighbour_ids.size()) + " models, at most 64");
  for (std::size_t i = 0; i < neighbour_ids.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (neighbour_ids[i] == neighbour_ids[j])
        bad("neighbour_ids", "repeats model " + std::to_string(neighbour_ids[i]));
  if (scan_grasps < 0 || scan_grasps > 100)
    bad("scan_grasps", "= " + std::to_string(scan_grasps) + ", expected 0..100");
  if (!(scan_grasps_below_inlier >= 0) || !std::isfinite(scan_grasps_below_inlier))
    bad("scan_grasps_below_inlier", "must be finite and >= 0");
  if (scan_grasps > 0) {
    scan_hull.Validate();
    scan_planner.Validate();
  }
  transfer.Validate();
  seat.Validate();
  if (verify) verify->Validate();
  if (!(hub_weight >= 0) || !std::isfinite(hub_weight))
    bad("hub_weight", "= " + std::to_string(hub_weight) + ", expected finite and >= 0");
  if (crosstest_analysis == GraspAnalysis::kDynamic) {
    if (crosstest != CrossTestSource::kLive)
      bad("crosstest_analysis",
          "dynamic needs crosstest live (stored cross-tests are the release's)");
    dynamic.Validate();
  }
  if (workspace) {
    if (!workspace->min_m.allFinite() || !workspace->max_m.allFinite())
      bad("workspace", "must be finite");
    if ((workspace->min_m.array() >= workspace->max_m.array()).any())
      bad("workspace", "min_m must be below max_m on every axis");
  }
}

namespace {

// ScanPointsInsideHand with the points already on a grid: each link's primitive is tested
// against the points near its bounds only, a point counted once however many links hold it.
int PointsInsideHand(const HandModel& hand,
                     const Eigen::Isometry3d& palm_world,
                     const Eigen::VectorXd& joint_values,
                     std::span<const Eigen::Vector3d> points,
                     const PointGrid& grid,
                     double depth_m) {
  const std::vector<Eigen::Isometry3d> links = hand.LinkPosesFromJoints(joint_values);
  std::vector<char> counted(points.size(), 0);
  int inside = 0;
  for (std::size_t l = 0; l < hand.links().size(); ++l)
    for (const CollisionShape& shape : hand.links()[l].collision) {
      if (shape.kind == CollisionShape::Kind::kMesh) continue;
      const Primitive prim = Primitive::FromShape(shape, palm_world * links[l] * shape.pose);
      const Eigen::AlignedBox3d box = prim.Bounds();
      grid.ForEachNear(box, [&](int j) {
        if (counted[j] || !box.contains(points[j]) || !(DepthInside(prim, points[j]) > depth_m))
          return;
        counted[j] = 1;
        ++inside;
      });
    }
  return inside;
}

constexpr int kGridCells = 32;

}  // namespace

int ScanPointsInsideHand(const HandModel& hand,
                         const Eigen::Isometry3d& palm_world,
                         const Eigen::VectorXd& joint_values,
                         std::span<const Eigen::Vector3d> points,
                         double depth_m) {
  return PointsInsideHand(
      hand, palm_world, joint_values, points, PointGrid(points, kGridCells), depth_m);
}

void CheckAgainstScan(const HandModel& hand,
                      std::span<const Eigen::Vector3d> scan_points,
                      const PlanOptions& options,
                      RankedGrasp& g) {
  const PointGrid grid(scan_points, kGridCells);
  g.scan_points_inside = std::max(
      PointsInsideHand(
          hand, g.palm_world, g.pregrasp_joints, scan_points, grid, options.scan_penetration_m),
      PointsInsideHand(
          hand, g.palm_world, g.final_joints, scan_points, grid, options.scan_penetration_m));
  g.collides_with_scan = g.scan_points_inside >= options.scan_penetration_points;
}

PlanResult QueryGrasps(const GraspRelease& release,
                       ModelCache& cache,
                       std::span<const ScanImage> images,
                       const PlanOptions& options,
                       ThreadPool* pool) {
  options.Validate();
  const auto start = Clock::now();
  PlanResult result;
  if (images.empty()) ThrowInvalid("images: no image given");

  // 1. Segmentation.
  auto t = Clock::now();
  std::vector<DepthFrame> frames;
  for (std::size_t i = 0; i < images.size(); ++i) {
    DepthFrame f = Segment(images[i], options.workspace, static_cast<int>(i));
    if (cv::countNonZero(f.depth_mm) > 0) frames.push_back(std::move(f));
  }
  if (frames.empty())
    ThrowInvalid(
        "images: segmentation left no object pixel in any image (mask, box or "
        "workspace removed every valid depth reading)");
  result.images_used = static_cast<int>(frames.size());
  result.times.segmentation_ms = MsSince(t);
  CheckDeadline(options, "the query cap");

  // 2. Query cap.
  t = Clock::now();
  const ScanFrames scan = PrepareScanFrames(frames);  // masks and points once, for all below
  const QueryCap q = BuildQueryCap(scan, release.quantiser(), release.query_options(), pool);
  result.centroid_world = q.centroid;
  result.center_direction = q.center_direction;
  result.omega_sr = q.omega_sr;
  result.omega = q.omega;
  result.scan_points = scan.AllPoints();
  result.times.query_cap_ms = MsSince(t);
  CheckDeadline(options, "the search");

  // 3. Nearest models.
  t = Clock::now();
  std::vector<CapMatch> matches;
  int exclude = -1;  // index into release.models()
  if (options.neighbour_ids.empty()) {
    if (options.exclude_model_id) {
      const ModelInfo* info = release.FindModel(*options.exclude_model_id);
      if (!info)
        ThrowInvalid("plan options: exclude_model_id: model " +
                     std::to_string(*options.exclude_model_id) + " is not in the release");
      exclude = static_cast<int>(info - release.models().data());
    }
    const int most = std::max(options.k, options.extend_k);
    const int wanted = options.verify ? std::max(most, options.verify->top_k) : most;
    matches = release.Index(q.omega).Search(q.cap, wanted, exclude);
  } else {
    const std::vector<CapMatch> all = release.Index(q.omega).MatchAll(q.cap);
    for (std::int64_t id : options.neighbour_ids) {
      const ModelInfo* info = release.FindModel(id);
      if (!info)
        ThrowInvalid("plan options: neighbour_ids: model " + std::to_string(id) +
                     " is not in the release");
      matches.push_back(all[static_cast<std::size_t>(info - release.models().data())]);
    }
  }
  result.times.search_ms = MsSince(t);

  // 4. Prepared models (of every match verified), the scan as an alignment source, its size.
  t = Clock::now();
  std::vector<std::shared_ptr<const PreparedModel>> models;
  for (const CapMatch& m : matches) models.push_back(cache.Get(release.models()[m.model].model_id));
  const align::AlignSource source = align::ScanSource(scan, q);
  result.size_m = align::EstimateScanSize(source.points.points, source.center_direction).estimate_m;
  result.times.prepare_ms = MsSince(t);
  std::vector<double> fits(matches.size(), std::numeric_limits<double>::quiet_NaN());
  // Per match verified: the verification's pose (the scan scaled by .second -> model).
  std::vector<std::optional<std::pair<Eigen::Isometry3d, double>>> verify_poses(matches.size());
  if (options.verify && options.neighbour_ids.empty()) {
    CheckDeadline(options, "the verification");
    t = Clock::now();
    std::vector<const align::AlignModel*> aligners;
    for (const auto& m : models) aligners.push_back(&m->align);
    std::vector<align::VerifiedMatch> verified = align::Rerank(
        align::MakeVerifySource(source, *options.verify), matches, aligners, *options.verify, pool);
    if (const align::FitPriors* priors = release.Priors(q.omega);
        priors && options.hub_weight > 0) {
      align::HubCorrect(verified, *priors, exclude, options.hub_weight, options.hub_form);
      result.hub_corrected = true;
    }
    std::vector<std::shared_ptr<const PreparedModel>> reordered;
    for (std::size_t i = 0; i < verified.size(); ++i) {
      const auto at = std::find_if(matches.begin(), matches.end(), [&](const CapMatch& m) {
        return m.model == verified[i].match.model;
      });
      reordered.push_back(models[static_cast<std::size_t>(at - matches.begin())]);
      fits[i] = verified[i].fit;
      if (std::isfinite(verified[i].scale))
        verify_poses[i] = std::make_pair(verified[i].pose, verified[i].scale);
    }
    for (std::size_t i = 0; i < verified.size(); ++i) matches[i] = verified[i].match;
    models = std::move(reordered);
    result.times.verify_ms = MsSince(t);
  }
  // The k models, and behind them those an extension may add (caller's neighbours: never).
  const std::size_t first_k = std::min(matches.size(), static_cast<std::size_t>(options.k));
  const std::size_t kept =
      options.neighbour_ids.empty()
          ? std::max(first_k, std::min(matches.size(), static_cast<std::size_t>(options.extend_k)))
          : first_k;
  matches.resize(kept);
  models.resize(kept);
  verify_poses.resize(kept);
  CheckDeadline(options, "the alignment");

  // 5. Alignment to the bracketing instances.
  t = Clock::now();
  struct Chosen {
    std::size_t model;     // index into models
    std::size_t instance;  // into its instances
  };
  std::vector<Chosen> chosen;
  std::vector<align::AlignResult> aligned;
  auto report = [&](std::size_t c) {
    const PreparedModel& pm = *models[chosen[c].model];
    const PreparedInstance& inst = pm.instances[chosen[c].instance];
    const double s = inst.info.scale;
    const align::AlignResult& a = aligned[c];
    Neighbour& n = result.neighbours[c];
    n.model_id = pm.info->model_id;
    n.name = pm.info->name;
    n.class_name = pm.info->class_name;
    n.instance_id = inst.info.instance_id;
    n.scale = s;
    n.distance = matches[chosen[c].model].distance;
    n.fit = fits[chosen[c].model];
    n.instance_from_world.linear() = a.transform.linear();
    n.instance_from_world.translation() = s * a.transform.translation();
    n.residual_m = s * a.icp.robust_cost_m;
    n.inlier_fraction = a.icp.inlier_fraction;
    n.align_ms = 1e3 * (a.rough_seconds + a.icp_seconds);
  };
  auto scale_of = [&](std::size_t c) {
    return models[chosen[c].model]->instances[chosen[c].instance].info.scale;
  };
  // The models [model_begin, model_end) chosen at their bracketing instances and aligned. Per
  // model, the instance whose radius is nearest the scan's size is aligned in full; with
  // reuse_alignment the other bracketing instance starts from that pose (the scan scaled to it
  // about its centroid) and is refined by ICP alone.
  auto align_models = [&](std::size_t model_begin, std::size_t model_end) {
    const std::size_t begin = chosen.size();
    for (std::size_t m = model_begin; m < model_end; ++m)
      for (std::size_t i : BracketingInstances(models[m]->instances, result.size_m))
        chosen.push_back({m, i});
    result.neighbours.resize(chosen.size());
    aligned.resize(chosen.size());
    std::vector<std::size_t> full, refined, primary_of(chosen.size());
    for (std::size_t c = begin; c < chosen.size(); ++c) {
      const bool first = c == begin || chosen[c - 1].model != chosen[c].model;
      const bool second_of_pair = !first;
      if (!options.reuse_alignment ||
          (first && (c + 1 == chosen.size() || chosen[c + 1].model != chosen[c].model))) {
        full.push_back(c);
        primary_of[c] = c;
        continue;
      }
      if (second_of_pair) continue;
      const std::size_t other = c + 1;
      auto misfit = [&](std::size_t k) {
        const double r =
            models[chosen[k].model]->instances[chosen[k].instance].info.sphere_radius_m;
        return std::abs(std::log(r / std::max(result.size_m, 1e-12)));
      };
      const std::size_t p = misfit(other) < misfit(c) ? other : c;
      const std::size_t q = p == c ? other : c;
      full.push_back(p);
      refined.push_back(q);
      primary_of[p] = p;
      primary_of[q] = p;
    }
    ForEach(pool, full.size(), [&](std::size_t k) {
      CheckDeadline(options, "an alignment");
      const std::size_t c = full[k];
      const align::AlignSource scaled = align::ScaledSource(source, 1.0 / scale_of(c));
      const align::AlignModel& model = models[chosen[c].model]->align;
      const auto& seed = verify_poses[chosen[c].model];
      if (options.align_seed == PlanOptions::AlignSeed::kRough || !seed) {
        aligned[c] = align::Align(scaled, model, options.align, pool);
        return;
      }
      const Eigen::Isometry3d start =
          align::PoseAtScale(seed->first, source.centroid, seed->second, 1.0 / scale_of(c));
      aligned[c] = options.align_seed == PlanOptions::AlignSeed::kVerifyRefine
                       ? align::Refine(scaled, model, start, options.align)
                       : align::AlignFromStarts(scaled, model, {&start, 1}, options.align, pool);
    });
    ForEach(pool, refined.size(), [&](std::size_t k) {
      CheckDeadline(options, "an alignment");
      const std::size_t c = refined[k], p = primary_of[c];
      const double sc = scale_of(c);
      const Eigen::Isometry3d start =
          align::PoseAtScale(aligned[p].transform, source.centroid, 1.0 / scale_of(p), 1.0 / sc);
      aligned[c] = align::Refine(align::ScaledSource(source, 1.0 / sc),
                                 models[chosen[c].model]->align,
                                 start,
                                 options.align);
    });
    for (std::size_t c = begin; c < chosen.size(); ++c) report(c);
  };
  align_models(0, first_k);
  if (kept > first_k) {
    double best = 0;
    for (const Neighbour& n : result.neighbours) best = std::max(best, n.inlier_fraction);
    if (best < options.extend_below_inlier) {
      CheckDeadline(options, "the extended alignment");
      align_models(first_k, kept);
      result.neighbours_extended = true;
    }
  }
  result.times.align_ms = MsSince(t);

  // 6. Grasps into the world frame; grasps planned on the scan's hull.
  const std::size_t hull_neighbour = chosen.size();  // its index when planned
  std::vector<store::StoredGrasp> hull_grasps;       // outlive the candidates
  if (options.scan_grasps > 0) {
    double best = 0;
    for (const Neighbour& n : result.neighbours) best = std::max(best, n.inlier_fraction);
    if (best < options.scan_grasps_below_inlier) {
      CheckDeadline(options, "the scan grasps");
      t = Clock::now();
      try {
        const ScanHull hull =
            CompleteScan(scan, result.scan_points, q.center_direction, options.scan_hull);
        // Planned about the hull's centroid (the planner's frame), carried back to the world.
        Mesh local = hull.mesh;
        local.Transform(Eigen::Affine3d(Eigen::Translation3d(-hull.centroid)));
        const GraspObject object(local);
        PlannerOptions po = options.scan_planner;
        po.max_grasps = options.scan_grasps;
        // A request may ask for more grasps than the planner's defaults stop at.
        po.max_evaluations = std::max(po.max_evaluations, po.max_grasps);
        if (po.enough_candidates > 0)
          po.enough_candidates = std::max(po.enough_candidates, po.max_grasps);
        po.autograsp.quality.mu = release.summary().mu;
        const capgrasp::PlanResult planned = PlanGrasps(release.hand(), object, po);
        for (std::size_t i = 0; i < planned.grasps.size(); ++i)
          hull_grasps.push_back({-1, static_cast<int>(i), planned.grasps[i]});
        Neighbour n;
        n.model_id = -1;
        n.name = "scan hull";
        n.instance_id = -1;
        n.distance = std::numeric_limits<double>::quiet_NaN();
        n.instance_from_world = Eigen::Translation3d(-hull.centroid);
        n.inlier_fraction = hull.inlier_fraction;
        result.neighbours.push_back(n);
        result.scan_grasps = static_cast<int>(hull_grasps.size());
        if (hull_grasps.empty())
          result.scan_grasps_note = "no force-closure grasp on the scan hull";
      } catch (const Error& e) {
        if (e.kind() != ErrorKind::kInvalidInput) throw;
        result.scan_grasps_note = std::string("no scan hull: ") + e.what();  // e.g. a flat scan
      }
      result.times.scan_grasps_ms = MsSince(t);
    }
  }
  t = Clock::now();
  std::vector<Candidate> candidates;
  for (std::size_t c = 0; c < chosen.size(); ++c) {
    const PreparedInstance& inst = models[chosen[c].model]->instances[chosen[c].instance];
    const Eigen::Isometry3d world_from_instance =
        result.neighbours[c].instance_from_world.inverse();
    for (const store::StoredGrasp& g : inst.grasps) {
      if (g.grasp.result.quality.state != ClosureState::kClosed) continue;
      Candidate cand;
      cand.neighbour = static_cast<int>(c);
      cand.instance = chosen[c].instance;
      cand.stored = &g;
      cand.palm_world = world_from_instance * g.grasp.palm_pose;
      cand.epsilon_sum = g.grasp.result.quality.epsilon;
      cand.epsilon_count = 1;
      candidates.push_back(cand);
    }
  }
  for (const store::StoredGrasp& g : hull_grasps) {
    Candidate cand;
    cand.neighbour = static_cast<int>(hull_neighbour);
    cand.stored = &g;
    cand.palm_world =
        result.neighbours[hull_neighbour].instance_from_world.inverse() * g.grasp.palm_pose;
    cand.epsilon_sum = g.grasp.result.quality.epsilon;
    cand.epsilon_count = 1;
    candidates.push_back(cand);
  }
  result.candidates = static_cast<int>(candidates.size());
  result.times.transfer_ms = MsSince(t);
  CheckDeadline(options, "the cross-tests");

  // 7. Cross-tests on the other neighbours' chosen instances.
  t = Clock::now();
  if (options.crosstest == CrossTestSource::kStored && release.has_stored_crosstests()) {
    // The release's cross-tests: each grasp on its own model's nearest neighbours, tested by
    // approach-to-contact when the release was built (the paper's offline ranking).
    result.crosstest = CrossTestSource::kStored;
    for (Candidate& cand : candidates)
      if (const store::GraspTransfer* tr =  // none for the scan hull's (instance -1)
          release.Transfer(cand.stored->instance_id, cand.stored->rank)) {
        cand.tested = tr->tested;
        cand.closed = tr->closed_on;
        cand.epsilon_sum += tr->mean_epsilon * tr->closed_on;
        cand.epsilon_count += tr->closed_on;
      }
  } else {
    result.crosstest = CrossTestSource::kLive;
    if (options.crosstest == CrossTestSource::kStored)
      result.crosstest_note = "the release stores no cross-tests: simulated for this query (live)";
    AutoGraspOptions ag;
    ag.quality.mu = release.summary().mu;
    std::vector<std::unique_ptr<GraspSimulator>> simulators;
    for (const Chosen& ch : chosen)
      simulators.push_back(std::make_unique<GraspSimulator>(
          release.hand(), models[ch.model]->Object(ch.instance), ag));
    const bool dynamic = options.crosstest_analysis == GraspAnalysis::kDynamic;
    DynamicGraspOptions dynamic_options = options.dynamic;
    dynamic_options.quality.mu = ag.quality.mu;
    // Each chosen instance's mass properties (unset: no volume, so no dynamic test on it).
    std::vector<std::optional<MassProperties>> masses(chosen.size());
    if (dynamic)
      for (std::size_t c = 0; c < chosen.size(); ++c) try {
          masses[c] = ComputeMassProperties(
              models[chosen[c].model]->Object(chosen[c].instance).mesh(), dynamic_options.mass);
        } catch (const Error& e) {
          result.crosstest_note += std::string(result.crosstest_note.empty() ? "" : "; ") +
                                   "neighbour " + std::to_string(c) +
                                   " not tested dynamically: " + e.what();
        }
    ForEach(pool, candidates.size(), [&](std::size_t k) {
      CheckDeadline(options, "a cross-test");
      Candidate& cand = candidates[k];
      if (static_cast<std::size_t>(cand.neighbour) >= chosen.size()) return;  // the scan hull's
      const std::size_t own_model = chosen[cand.neighbour].model;
      for (std::size_t c = 0; c < chosen.size(); ++c) {
        if (chosen[c].model == own_model) continue;
        if (dynamic && !masses[c]) continue;
        const Eigen::Isometry3d palm = result.neighbours[c].instance_from_world * cand.palm_world;
        const TransferResult r =
            options.live_approach
                ? ApproachToContact(
                      *simulators[c], palm, cand.stored->grasp.pregrasp_dofs, options.transfer)
                : DirectTest(*simulators[c], palm, cand.stored->grasp.pregrasp_dofs);
        const AnalysedGrasp a =
            dynamic ? AnalyseTransfer(r,
                                      GraspAnalysis::kDynamic,
                                      release.hand(),
                                      models[chosen[c].model]->Object(chosen[c].instance),
                                      *masses[c],
                                      cand.stored->grasp.pregrasp_dofs,
                                      dynamic_options)
                    : StaticAnalysis(r);
        ++cand.tested;
        if (!a.start_collides && a.state == ClosureState::kClosed) {
          ++cand.closed;
          cand.epsilon_sum += a.epsilon;
          ++cand.epsilon_count;
        }
      }
    });
  }
  auto key = [&](const Candidate& c) {
    return RankKey{
        c.closed, c.tested, result.neighbours[c.neighbour].inlier_fraction, c.MeanEpsilon()};
  };
  std::stable_sort(
      candidates.begin(), candidates.end(), [&](const Candidate& a, const Candidate& b) {
        return RanksBefore(options.ranking, key(a), key(b));
      });
  result.times.crosstest_ms = MsSince(t);

  // 8. The top N, checked against the scan points.
  t = Clock::now();
  const HandModel& hand = release.hand();
  const Eigen::Vector3d approach_palm = hand.approach().direction.normalized();
  auto ranked = [&](const Candidate& cand) {
    const PlannedGrasp& g = cand.stored->grasp;
    RankedGrasp r;
    r.neighbour = cand.neighbour;
    r.grasp_rank = cand.stored->rank;
    r.carried_palm_world = cand.palm_world;
    r.palm_world = cand.palm_world;
    r.approach_world = cand.palm_world.linear() * approach_palm;
    r.pregrasp_dofs = g.pregrasp_dofs;
    r.final_dofs = g.result.final_dofs;
    r.pregrasp_joints = hand.JointValues(g.pregrasp_dofs);
    if (options.seat_on_scan) {
      const SeatResult seat = SeatOnScan(hand,
                                         cand.palm_world,
                                         r.approach_world,
                                         r.pregrasp_joints,
                                         result.scan_points,
                                         result.center_direction,
                                         options.seat);
      r.seated = seat.seated;
      r.seat_travel_m = seat.travel_m;
      r.palm_world.translation() += seat.travel_m * r.approach_world;
    }
    r.pregrasp_world = r.palm_world;
    r.pregrasp_world.translation() -= options.pregrasp_backoff_m * r.approach_world;
    r.final_joints = g.result.final_joints;
    r.own_epsilon = g.result.quality.epsilon;
    r.crosstest_closed = cand.closed;
    r.crosstest_tested = cand.tested;
    r.mean_epsilon = cand.MeanEpsilon();
    if (options.scan_check != ScanCheck::kSkip)
      CheckAgainstScan(hand, result.scan_points, options, r);
    return r;
  };
  // In batches of at least top_n, checked in parallel, taken in rank order: the same grasps
  // as one at a time, with few checks past the last one kept.
  const std::size_t batch =
      std::max<std::size_t>(static_cast<std::size_t>(options.top_n), pool ? 2 * pool->size() : 1);
  // Grasps whose hand would hold seen surface are passed over (kDrop: lost; kDemote: taken
  // after every clear one); kFlag keeps them in place.
  const bool passes_over =
      options.scan_check == ScanCheck::kDrop || options.scan_check == ScanCheck::kDemote;
  if (options.ranking == Ranking::kHedged) {
    // The hedge's order depends on which grasps the check drops: the grasps it would take if
    // none were dropped are checked in parallel first, any others as they are reached.
    std::vector<HedgeItem> items(candidates.size());
    for (std::size_t i = 0; i < candidates.size(); ++i)
      items[i] = {key(candidates[i]), result.neighbours[candidates[i].neighbour].model_id};
    std::vector<std::optional<RankedGrasp>> checked(candidates.size());
    const std::vector<std::size_t> likely = HedgedOrder(items, batch);
    ForEach(pool, likely.size(), [&](std::size_t k) {
      checked[likely[k]] = ranked(candidates[likely[k]]);
    });
    std::vector<std::size_t> passed_over;  // by the check, in the order reached
    std::vector<std::size_t> taken =
        HedgedOrder(items, static_cast<std::size_t>(options.top_n), [&](std::size_t i) {
          if (!checked[i]) checked[i] = ranked(candidates[i]);
          const bool drop = checked[i]->collides_with_scan && passes_over;
          if (drop) {
            ++result.dropped_by_scan_check;
            passed_over.push_back(i);
          }
          return !drop;
        });
    const std::size_t top_n = static_cast<std::size_t>(options.top_n);
    if (options.scan_check == ScanCheck::kDemote && taken.size() < top_n) {
      // Every clear grasp was taken: the demoted ones follow, hedged among themselves.
      std::vector<HedgeItem> rest;
      for (std::size_t i : passed_over) rest.push_back(items[i]);
      for (std::size_t j : HedgedOrder(rest, top_n - taken.size())) taken.push_back(passed_over[j]);
    }
    for (std::size_t i : taken) {
      checked[i]->rank = static_cast<int>(result.grasps.size());
      result.grasps.push_back(std::move(*checked[i]));
    }
  } else {
    std::vector<RankedGrasp> passed_over;
    for (std::size_t first = 0;
         first < candidates.size() && static_cast<int>(result.grasps.size()) < options.top_n;
         first += batch) {
      const std::size_t n = std::min(batch, candidates.size() - first);
      std::vector<RankedGrasp> checked(n);
      ForEach(pool, n, [&](std::size_t k) { checked[k] = ranked(candidates[first + k]); });
      for (RankedGrasp& r : checked) {
        if (static_cast<int>(result.grasps.size()) >= options.top_n) break;
        if (r.collides_with_scan && passes_over) {
          ++result.dropped_by_scan_check;
          if (options.scan_check == ScanCheck::kDemote) passed_over.push_back(std::move(r));
          continue;
        }
        r.rank = static_cast<int>(result.grasps.size());
        result.grasps.push_back(std::move(r));
      }
    }
    for (RankedGrasp& r : passed_over) {  // kDemote: every clear grasp was taken
      if (static_cast<int>(result.grasps.size()) >= options.top_n) break;
      r.rank = static_cast<int>(result.grasps.size());
      result.grasps.push_back(std::move(r));
    }
  }
  result.times.scan_check_ms = MsSince(t);
  if (result.neighbours.empty())
    result.outcome = "no neighbour: the release has no model to match";
  else if (candidates.empty())
    result.outcome = "no grasp: the nearest models have no force-closure grasps stored";
  else if (result.grasps.empty())
    result.outcome = "no grasp: every candidate's hand would collide with the seen surface";
  else
    result.outcome = "ok";
  result.times.total_ms = MsSince(start);
  return result;
}

}  // namespace capgrasp::plan
