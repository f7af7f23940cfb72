#include "capgrasp/align/aligner.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "capgrasp/util/error.h"
#include "capgrasp/util/thread_pool.h"
#include "capgrasp/views/depth_render.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp::align {

namespace {

// Throws Error(kInvalidInput) "Struct.field = value: must be ...".
template <typename T>
void Require(bool ok, const char* owner, const char* field, T value, const char* want) {
  if (ok) return;
  std::ostringstream os;
  os << owner << "." << field << " = " << value << ": must be " << want;
  ThrowInvalid(os.str());
}

}  // namespace

void ModelPrepOptions::Validate() const {
  Require(samples >= 1, "ModelPrepOptions", "samples", samples, ">= 1");
  Require(seed_grid_cells >= 0, "ModelPrepOptions", "seed_grid_cells", seed_grid_cells, ">= 0");
}

void SourceOptions::Validate() const {
  Require(stride >= 1, "SourceOptions", "stride", stride, ">= 1");
  Require(voxel_radius_fraction > 0,
          "SourceOptions",
          "voxel_radius_fraction",
          voxel_radius_fraction,
          "> 0");
  Require(max_icp_points >= 1, "SourceOptions", "max_icp_points", max_icp_points, ">= 1");
}

void RoughOptions::Validate() const {
  Require(candidate_views >= 1 && candidate_views <= kNumViews,
          "RoughOptions",
          "candidate_views",
          candidate_views,
          "in [1, 60]");
  // Both are divisors (the silhouette grid's cell size, the coarse roll steps).
  Require(grid_cells_per_radius >= 1,
          "RoughOptions",
          "grid_cells_per_radius",
          grid_cells_per_radius,
          ">= 1");
  Require(coarse_step_deg > 0 && coarse_step_deg <= 90,
          "RoughOptions",
          "coarse_step_deg",
          coarse_step_deg,
          "in (0, 90]");
}

void IcpOptions::Validate() const {
  Require(max_iterations >= 0, "IcpOptions", "max_iterations", max_iterations, ">= 0");
  Require(trim > 0 && trim <= 1, "IcpOptions", "trim", trim, "in (0, 1]");
  Require(normal_max_deg > 0 && normal_max_deg <= 180,
          "IcpOptions",
          "normal_max_deg",
          normal_max_deg,
          "in (0, 180]");
  Require(facing_search_fraction >= 0 && facing_search_fraction <= 1,
          "IcpOptions",
          "facing_search_fraction",
          facing_search_fraction,
          "in [0, 1]");
  Require(converge_rotation_rad >= 0,
          "IcpOptions",
          "converge_rotation_rad",
          converge_rotation_rad,
          ">= 0");
  Require(converge_translation_fraction >= 0,
          "IcpOptions",
          "converge_translation_fraction",
          converge_translation_fraction,
          ">= 0");
  Require(converge_rms_fraction >= 0,
          "IcpOptions",
          "converge_rms_fraction",
          converge_rms_fraction,
          ">= 0");
  Require(inlier_radius_fraction > 0,
          "IcpOptions",
          "inlier_radius_fraction",
          inlier_radius_fraction,
          "> 0");
  Require(max_step_rad > 0, "IcpOptions", "max_step_rad", max_step_rad, "> 0");
  Require(max_step_fraction > 0, "IcpOptions", "max_step_fraction", max_step_fraction, "> 0");
  Require(max_offset_fraction > 0, "IcpOptions", "max_offset_fraction", max_offset_fraction, "> 0");
}

void AlignOptions::Validate() const {
  rough.Validate();
  icp.Validate();
  Require(select_iterations >= 0, "AlignOptions", "select_iterations", select_iterations, ">= 0");
  Require(select_points >= 1, "AlignOptions", "select_points", select_points, ">= 1");
  Require(centroid_passes >= 0, "AlignOptions", "centroid_passes", centroid_passes, ">= 0");
  Require(symmetry_turns >= 0, "AlignOptions", "symmetry_turns", symmetry_turns, ">= 0");
  Require(screen_points >= 1, "AlignOptions", "screen_points", screen_points, ">= 1");
  Require(screen_iterations >= 0, "AlignOptions", "screen_iterations", screen_iterations, ">= 0");
  Require(refine_count >= 1, "AlignOptions", "refine_count", refine_count, ">= 1");
  Require(prescreen_keep >= 0, "AlignOptions", "prescreen_keep", prescreen_keep, ">= 0");
  Require(prescreen_points >= 1, "AlignOptions", "prescreen_points", prescreen_points, ">= 1");
  Require(prescreen_iterations >= 0,
          "AlignOptions",
          "prescreen_iterations",
          prescreen_iterations,
          ">= 0");
}
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

OrientedPoints ThinForIcp(const OrientedPoints& points, const SourceOptions& o) {
  Eigen::Vector3d c;
  double r = 0;
  BoundingSphere(points.points, c, r);
  OrientedPoints thin = VoxelDownsample(points, std::max(r, 1e-6) * o.voxel_radius_fraction);
  return Subsample(thin, o.max_icp_points);
}

// A square occupancy grid of silhouette cells centred on the origin of its plane coordinates.
struct Silhouette {
  int n = 0;
  double h = 0;
  cv::Mat occ;  // CV_8U, 1 = occupied
  int count = 0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();  // area centroid, plane coordinates

  bool Occupied(const Eigen::Vector2d& x) const {
    const int i = static_cast<int>(std::floor(x.x() / h)) + n / 2;
    const int j = static_cast<int>(std::floor(x.y() / h)) + n / 2;
    return i >= 0 && j >= 0 && i < n && j < n && occ.at<std::uint8_t>(j, i);
  }
  Eigen::Vector2d CellCentre(int i, int j) const {
    return {(i - n / 2 + 0.5) * h, (j - n / 2 + 0.5) * h};
  }
};

Silhouette Rasterise(std::span<const Eigen::Vector3d> points,
                     const Eigen::Vector3d& origin,
                     const Eigen::Vector3d& a,
                     const Eigen::Vector3d& b,
                     double h) {
  double extent = 0;
  for (const auto& p : points) {
    const Eigen::Vector3d d = p - origin;
    extent = std::max({extent, std::abs(d.dot(a)), std::abs(d.dot(b))});
  }
  Silhouette s;
  s.h = h;
  s.n = 2 * (static_cast<int>(std::ceil(extent / h)) + 3);
  s.occ = cv::Mat::zeros(s.n, s.n, CV_8U);
  for (const auto& p : points) {
    const Eigen::Vector3d d = p - origin;
    const int i = static_cast<int>(std::floor(d.dot(a) / h)) + s.n / 2;
    const int j = static_cast<int>(std::floor(d.dot(b) / h)) + s.n / 2;
    s.occ.at<std::uint8_t>(j, i) = 1;
  }
  // Closing by one cell: sparse points (thinned scans, samples) leave pinholes.
  cv::morphologyEx(
      s.occ, s.occ, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  for (int j = 0; j < s.n; ++j)
    for (int i = 0; i < s.n; ++i)
      if (s.occ.at<std::uint8_t>(j, i)) ++s.count, s.centroid += s.CellCentre(i, j);
  if (s.count) s.centroid /= s.count;
  return s;
}

Eigen::Vector2d Rot2(double t, const Eigen::Vector2d& x) {
  const double c = std::cos(t), s = std::sin(t);
  return {c * x.x() - s * x.y(), s * x.x() + c * x.y()};
}

// Centroid of the model surface that `cameras` (world poses, mapped by model_from_source) see,
// rendered at a reduced, common pixel stride over each camera's crop of the model's sphere.
std::optional<Eigen::Vector3d> VisibleCentroid(const AlignModel& model,
                                               std::span<const ScanCamera> cameras,
                                               const Eigen::Isometry3d& model_from_source) {
  constexpr int kTargetPixels = 40;  // across the model's crop, central camera
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  long count = 0;
  int stride = 0;
  const double r = model.radius_m * 1.1;
  for (const ScanCamera& cam : cameras) {
    const Eigen::Isometry3d cam_to_model = model_from_source * cam.camera_to_world;
    const Eigen::Vector3d c = cam_to_model.inverse() * model.center_of_mass;
    const PinholeIntrinsics& K = cam.intrinsics;
    int u0 = 0, v0 = 0, u1 = K.width - 1, v1 = K.height - 1;
    if (c.z() > r * 1.05) {
      const Eigen::Vector2d px = K.Project(c);
      const double rad = std::max(K.fx, K.fy) * r / (c.z() - r);
      u0 = std::max(u0, static_cast<int>(std::floor(px.x() - rad)));
      v0 = std::max(v0, static_cast<int>(std::floor(px.y() - rad)));
      u1 = std::min(u1, static_cast<int>(std::ceil(px.x() + rad)));
      v1 = std::min(v1, static_cast<int>(std::ceil(px.y() + rad)));
      if (stride == 0) stride = std::max(1, static_cast<int>(2 * rad / kTargetPixels));
    }
    if (stride == 0) stride = std::max(1, K.width / kTargetPixels);
    if (u1 < u0 || v1 < v0) continue;
    const PinholeIntrinsics crop = K.Crop(u0, v0, u1, v1, stride);
    const DepthImage d =
        RenderDepth(model.surface->scene(), crop, cam_to_model, RenderOptions{.jobs = 1});
    for (int v = 0; v < d.height; ++v)
      for (int u = 0; u < d.width; ++u)
        if (const float z = d.at(u, v); z > 0)
          sum += cam_to_model * (crop.PixelRay(u, v) * z), ++count;
  }
  if (count == 0) return std::nullopt;
  return Eigen::Vector3d(sum / static_cast<double>(count));
}

}  // namespace

AlignModel PrepareModel(const EmbreeDevice& device,
                        const Mesh& mesh,
                        const MeshStats& stats,
                        std::vector<Eigen::Vector3d> view_directions,
                        std::vector<Bag> view_bags,
                        const ModelPrepOptions& options) {
  options.Validate();
  if (mesh.empty()) ThrowInvalid("alignment model: empty mesh");
  if (view_directions.empty())
    view_directions.assign(ViewDirections().begin(), ViewDirections().end());
  if (view_directions.size() != kNumViews)
    ThrowInvalid("alignment model: " + std::to_string(view_directions.size()) +
                 " view directions, expected 60");
  if (!view_bags.empty() && view_bags.size() != kNumViews)
    ThrowInvalid("alignment model: " + std::to_string(view_bags.size()) +
                 " view bags, expected 60 or none");
  AlignModel m;
  m.center_of_mass = stats.center_of_mass;
  m.radius_m = stats.sphere_radius_m;
  for (auto& d : view_directions) d.normalize();
  m.view_directions = std::move(view_directions);
  m.view_bags = std::move(view_bags);
  // A closed mesh's normals are turned outward whatever its winding; an open or non-manifold
  // mesh's sign is not trusted and the normal test ignores it.
  const int sign = OutwardNormalSign(mesh);
  m.signed_normals = sign != 0;
  m.samples = SampleSurface(mesh, options.samples, options.seed);
  if (sign < 0)
    for (auto& n : m.samples.normals) n = -n;
  m.index =
      PointIndex(m.samples.points, m.samples.normals, options.seed_grid_cells, 0.25 * m.radius_m);
  m.principal_axes = PrincipalAxes(m.samples.points);
  m.surface = std::make_shared<MeshSurface>(device, mesh, sign < 0 ? -1.0 : 1.0);
  return m;
}

namespace {

AlignSource SourceOf(OrientedPoints points,
                     std::span<const DepthFrame> frames,
                     const QueryCap& query,
                     const SourceOptions& options) {
  AlignSource s;
  s.points = std::move(points);
  if (s.points.size() < 10) ThrowInvalid("scan source: fewer than 10 object points with normals");
  s.icp_points = ThinForIcp(s.points, options);
  s.centroid = query.centroid;
  s.center_direction = query.center_direction.normalized();
  s.cap = query.cap;
  s.omega_sr = Steradians(query.omega);
  for (const DepthFrame& f : frames) s.cameras.push_back({f.intrinsics, f.camera_to_world});
  return s;
}

}  // namespace

AlignSource ScanSource(std::span<const DepthFrame> frames,
                       const QueryCap& query,
                       const SourceOptions& options) {
  options.Validate();
  return SourceOf(BackProjectOriented(frames, options.stride), frames, query, options);
}

AlignSource ScanSource(const ScanFrames& scan,
                       const QueryCap& query,
                       const SourceOptions& options) {
  options.Validate();
  return SourceOf(BackProjectOriented(scan, options.stride), scan.frames, query, options);
}

AlignSource WholeModelSource(const AlignModel& model,
                             int view,
                             double omega_sr,
                             const SourceOptions& options) {
  options.Validate();
  if (view < 0 || view >= static_cast<int>(model.view_directions.size()))
    ThrowInvalid("whole-model source: bad view " + std::to_string(view));
  AlignSource s;
  s.points = Subsample(model.samples, 8000);
  s.icp_points = ThinForIcp(model.samples, options);
  s.centroid = model.center_of_mass;
  s.center_direction = model.view_directions[view];
  s.omega_sr = omega_sr;
  if (!model.view_bags.empty()) s.cap = MakeCap(model.view_bags, view, omega_sr);
  return s;
}

std::vector<std::pair<int, int>> RankViews(const AlignModel& model,
                                           const Bag& cap,
                                           double omega_sr) {
  std::vector<std::pair<int, int>> ranked;  // (view, shared words)
  for (int v = 0; v < kNumViews; ++v) {
    int shared = 0;
    if (!model.view_bags.empty() && cap.num_bits() == model.view_bags[0].num_bits())
      shared = IntersectionCount(MakeCap(model.view_bags, v, omega_sr), cap);
    ranked.push_back({v, shared});
  }
  std::stable_sort(
      ranked.begin(), ranked.end(), [](auto& a, auto& b) { return a.second > b.second; });
  return ranked;
}

std::vector<RoughCandidate> RoughForViewPeaks(const AlignSource& source,
                                              const AlignModel& model,
                                              int view,
                                              const RoughOptions& options) {
  options.Validate();
  const Eigen::Vector3d ds = source.center_direction.normalized();
  const Eigen::Vector3d dv = model.view_directions.at(view);
  const Eigen::Matrix3d r0 = Eigen::Quaterniond::FromTwoVectors(ds, dv).toRotationMatrix();
  const Eigen::Vector3d as = ds.unitOrthogonal(), bs = ds.cross(as);
  const Eigen::Vector3d av = r0 * as, bv = r0 * bs;
  const double h = model.radius_m / options.grid_cells_per_radius;
  const Silhouette ms = Rasterise(model.samples.points, model.center_of_mass, av, bv, h);
  const Silhouette ss = Rasterise(source.points.points, source.centroid, as, bs, h);
  const Eigen::Vector2d s_off = options.visible_centroid ? ss.centroid : Eigen::Vector2d::Zero();
  const Eigen::Vector2d m_off = options.visible_centroid ? ms.centroid : Eigen::Vector2d::Zero();
  std::vector<Eigen::Vector2d> cells;
  cells.reserve(ss.count);
  for (int j = 0; j < ss.n; ++j)
    for (int i = 0; i < ss.n; ++i)
      if (ss.occ.at<std::uint8_t>(j, i)) cells.push_back(ss.CellCentre(i, j) - s_off);
  auto iou = [&](double t) {
    const double c = std::cos(t), s = std::sin(t);
    int inter = 0;
    for (const auto& x : cells)
      inter += ms.Occupied({c * x.x() - s * x.y() + m_off.x(), s * x.x() + c * x.y() + m_off.y()});
    const int uni = ss.count + ms.count - inter;
    return uni > 0 ? static_cast<double>(inter) / uni : 0.0;
  };
  // Coarse over the circle, then the two best local maxima refined.
  const double deg = std::numbers::pi / 180;
  const int steps = std::max(4, static_cast<int>(std::lround(360 / options.coarse_step_deg)));
  const double step = 2 * std::numbers::pi / steps;
  std::vector<double> coarse(steps);
  for (int k = 0; k < steps; ++k) coarse[k] = iou(k * step);
  std::vector<int> peaks;
  for (int k = 0; k < steps; ++k)
    if (coarse[k] >= coarse[(k + steps - 1) % steps] && coarse[k] >= coarse[(k + 1) % steps])
      peaks.push_back(k);
  std::sort(peaks.begin(), peaks.end(), [&](int a, int b) { return coarse[a] > coarse[b]; });
  if (peaks.size() > 2) peaks.resize(2);
  std::vector<RoughCandidate> out;
  for (int k : peaks) {
    double t0 = k * step, v0 = coarse[k];
    for (double fine : {1.0 * deg, 0.25 * deg}) {
      const double span = fine == 1.0 * deg ? step : 1.0 * deg;
      double bt = t0, bv = v0;
      for (double t = t0 - span; t <= t0 + span + 1e-12; t += fine)
        if (const double v = iou(t); v > bv) bv = v, bt = t;
      t0 = bt, v0 = bv;
    }
    RoughCandidate c;
    c.view = view;
    c.roll_rad = std::remainder(t0, 2 * std::numbers::pi);
    c.overlap = std::max(v0, 0.0);
    const Eigen::Matrix3d rot = Eigen::AngleAxisd(t0, dv).toRotationMatrix() * r0;
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = rot;
    // The paper: source centroid on the centre of mass. Else the silhouettes' area centroids meet.
    const Eigen::Vector2d shift = m_off - Rot2(t0, s_off);
    t.translation() =
        model.center_of_mass + shift.x() * av + shift.y() * bv - rot * source.centroid;
    c.transform = t;
    out.push_back(c);
  }
  std::stable_sort(out.begin(), out.end(), [](const RoughCandidate& a, const RoughCandidate& b) {
    return a.overlap > b.overlap;
  });
  return out;
}

RoughCandidate RoughForView(const AlignSource& source,
                            const AlignModel& model,
                            int view,
                            const RoughOptions& options) {
  return RoughForViewPeaks(source, model, view, options).front();
}

void CorrectVisibleCentroid(const AlignSource& source,
                            const AlignModel& model,
                            RoughCandidate* c,
                            int passes) {
  if (source.cameras.empty() || !model.surface) return;
  for (int pass = 0; pass < passes; ++pass) {
    const auto vis = VisibleCentroid(model, source.cameras, c->transform);
    if (!vis) break;
    c->transform.translation() += *vis - c->transform * source.centroid;
  }
}

std::vector<RoughCandidate> RoughCandidates(const AlignSource& source,
                                            const AlignModel& model,
                                            const RoughOptions& options) {
  options.Validate();
  const auto ranked = RankViews(model, source.cap, source.omega_sr);
  std::vector<RoughCandidate> out;
  const int k = std::clamp(options.candidate_views, 1, kNumViews);
  for (int i = 0; i < k; ++i) {
    auto peaks = RoughForViewPeaks(source, model, ranked[i].first, options);
    if (!options.roll_peaks_as_candidates) peaks.resize(1);
    for (RoughCandidate& c : peaks) {
      c.shared_words = ranked[i].second;
      out.push_back(c);
    }
  }
  std::stable_sort(out.begin(), out.end(), [](const RoughCandidate& a, const RoughCandidate& b) {
    return a.overlap > b.overlap;
  });
  return out;
}

RoughCandidate RoughAlign(const AlignSource& source,
                          const AlignModel& model,
                          const RoughOptions& options) {
  RoughCandidate best = RoughCandidates(source, model, options).front();
  if (options.visible_centroid) CorrectVisibleCentroid(source, model, &best, 2);
  return best;
}

IcpResult Icp(const OrientedPoints& source,
              const AlignModel& model,
              const Eigen::Isometry3d& initial,
              const IcpOptions& o) {
  o.Validate();
  IcpResult res;
  res.transform = initial;
  const std::size_t n = source.size();
  if (n == 0) return res;
  const double cos_max = std::cos(o.normal_max_deg * std::numbers::pi / 180);
  const double r = model.radius_m;
  // Only signed normals put a wall's far face out of reach; on an open mesh both faces pass, and
  // a point pulled past a perpendicular edge to a farther sample fits worse (the YCB mug's
  // ADD-S: 2.0 mm, over the 1% of its diameter the alignment tests allow).
  const double facing2 = o.correspondence == Correspondence::kSeedGrid || !model.signed_normals
                             ? 0.0
                             : std::pow(o.facing_search_fraction * r, 2);
  struct Pair {
    Eigen::Vector3d p, q, nq;
    double d2;
  };
  std::vector<Pair> pairs;
  pairs.reserve(n);
  auto trim_pairs = [&] {
    const std::size_t keep = static_cast<std::size_t>(std::ceil(o.trim * pairs.size()));
    if (keep < pairs.size()) {
      std::nth_element(
          pairs.begin(), pairs.begin() + keep, pairs.end(), [](const Pair& a, const Pair& b) {
            return a.d2 < b.d2;
          });
      pairs.resize(keep);
    }
  };
  // Each point's previous match: the bound its next nearest-sample search starts from (the pose
  // moves little between iterations, so the search is fast; its result does not change).
  std::vector<int> match(n, -1);
  auto correspond = [&](const Eigen::Isometry3d& t, bool trim) {
    pairs.clear();
    const Eigen::Matrix3d rot = t.linear();
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d p = t * source.points[i];
      Eigen::Vector3d q, nq;
      double d2 = 0;
      if (o.correspondence != Correspondence::kSurface || !model.surface) {
        const int j =
            o.correspondence == Correspondence::kSeedGrid
                ? model.index.Seed(p, &d2)
                : model.index.Nearest(p, &d2, std::numeric_limits<double>::infinity(), match[i]);
        match[i] = j;
        q = model.samples.points[j];
        nq = model.samples.normals[j];
      } else {
        const SurfacePoint sp = model.surface->Closest(p);
        q = sp.point, nq = sp.normal, d2 = sp.distance * sp.distance;
      }
      const Eigen::Vector3d np = rot * source.normals[i];
      double dot = nq.dot(np);
      if (!model.signed_normals && dot < 0) dot = -dot, nq = -nq;
      if (dot < cos_max) {
        if (!(facing2 > 0) || !model.index.has_normals()) continue;
        const int j = model.index.NearestFacing(p, np, cos_max, facing2, &d2);
        if (j < 0) continue;
        q = model.samples.points[j];
        nq = model.samples.normals[j];
      }
      pairs.push_back({p, q, nq, d2});
    }
    if (trim) trim_pairs();
  };
  Eigen::Vector3d source_centroid = Eigen::Vector3d::Zero();
  for (const auto& p : source.points) source_centroid += p;
  source_centroid /= static_cast<double>(n);
  double best_rms = std::numeric_limits<double>::infinity();
  int stalls = 0;
  for (int it = 0; it < o.max_iterations; ++it) {
    correspond(res.transform, true);
    if (pairs.size() < 6) break;
    Eigen::Matrix<double, 6, 6> hm = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (const Pair& pr : pairs) {
      Eigen::Matrix<double, 6, 1> j;
      j.head<3>() = pr.p.cross(pr.nq);
      j.tail<3>() = pr.nq;
      const double e = pr.nq.dot(pr.p - pr.q);
      hm += j * j.transpose();
      g += j * e;
    }
    hm.diagonal().array() += 1e-12 * hm.trace() + 1e-18;
    Eigen::Matrix<double, 6, 1> x = -hm.ldlt().solve(g);
    if (!x.allFinite()) break;
    // Bounded: a planar or cylindrical patch leaves directions nearly unconstrained, where a
    // step can run off (measured: poses 50 diameters away on PSB tables and chairs).
    const double scale = std::min({1.0,
                                   o.max_step_rad / std::max(x.head<3>().norm(), 1e-300),
                                   o.max_step_fraction * r / std::max(x.tail<3>().norm(), 1e-300)});
    x *= scale;
    const Eigen::Vector3d w = x.head<3>(), tau = x.tail<3>();
    Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
    if (w.norm() > 0)
      delta.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    delta.translation() = tau;
    const Eigen::Isometry3d next = delta * res.transform;
    if ((next * source_centroid - model.center_of_mass).norm() > o.max_offset_fraction * r)
      break;  // ran off
    res.transform = next;
    res.iterations = it + 1;
    if (w.norm() < o.converge_rotation_rad && tau.norm() < o.converge_translation_fraction * r)
      break;
    // Sliding along a symmetry moves the pose without changing the fit: stop when the residual
    // has stopped falling.
    double sse = 0;
    for (const Pair& pr : pairs) sse += std::pow(pr.nq.dot(pr.p - pr.q), 2);
    const double rms = std::sqrt(sse / pairs.size());
    if (rms < (1 - o.converge_rms_fraction) * best_rms) {
      best_rms = rms, stalls = 0;
    } else if (++stalls >= 3) {
      break;  // (the trimmed set changes, so one step up or flat is not yet convergence)
    }
  }
  // Final figures at the result.
  const double tau = o.inlier_radius_fraction * r;
  correspond(res.transform, false);
  double cost = tau * static_cast<double>(n - pairs.size());
  for (const Pair& pr : pairs) cost += std::min(std::sqrt(pr.d2), tau);
  res.robust_cost_m = cost / static_cast<double>(n);
  trim_pairs();
  double sse = 0, sum = 0;
  for (const Pair& pr : pairs) {
    const double e = pr.nq.dot(pr.p - pr.q);
    sse += e * e;
    sum += std::sqrt(pr.d2);
  }
  res.rms_m = pairs.empty() ? 0 : std::sqrt(sse / pairs.size());
  res.trimmed_mean_m = pairs.empty() ? std::numeric_limits<double>::infinity() : sum / pairs.size();
  const double inlier2 = std::pow(o.inlier_radius_fraction * r, 2);
  std::size_t inliers = 0;
  for (const Pair& pr : pairs) inliers += pr.d2 < inlier2;
  res.inlier_fraction = static_cast<double>(inliers) / n;
  return res;
}

namespace {

// Turns of the model's principal frame about its centre of mass: x -> c + P A P^T (x - c).
std::vector<Eigen::Isometry3d> SymmetryTurns(const AlignModel& model, int count) {
  std::vector<Eigen::Matrix3d> rotations;
  if (count >= 24) {
    rotations = AxisRotations();
  } else {
    rotations.push_back(Eigen::Matrix3d::Identity());
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d f = -Eigen::Vector3d::Ones();
      f[k] = 1;
      rotations.push_back(f.asDiagonal());
    }
  }
  std::vector<Eigen::Isometry3d> out;
  const Eigen::Matrix3d& p = model.principal_axes;
  for (const Eigen::Matrix3d& a : rotations) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = p * a * p.transpose();
    t.translation() = model.center_of_mass - t.linear() * model.center_of_mass;
    out.push_back(t);
  }
  return out;
}

}  // namespace

std::vector<std::pair<int, Eigen::Isometry3d>> StartHypotheses(
    const AlignSource& source,
    const AlignModel& model,
    std::span<const Eigen::Isometry3d> starts,
    const AlignOptions& options) {
  options.Validate();
  std::vector<std::pair<int, Eigen::Isometry3d>> hypotheses;
  const auto turns = options.symmetry_turns > 1
                         ? SymmetryTurns(model, options.symmetry_turns)
                         : std::vector<Eigen::Isometry3d>{Eigen::Isometry3d::Identity()};
  const double r2 = std::pow(1e-4 * model.radius_m, 2);
  auto repeat = [&](const Eigen::Isometry3d& pose) {
    const Eigen::Vector3d c = pose * source.centroid;
    for (const auto& [i, h] : hypotheses)
      if ((h.linear() - pose.linear()).squaredNorm() < 1e-6 &&
          (h * source.centroid - c).squaredNorm() < r2)
        return true;
    return false;
  };
  for (std::size_t i = 0; i < starts.size(); ++i)
    for (const Eigen::Isometry3d& t : turns)
      if (const Eigen::Isometry3d pose = t * starts[i]; !repeat(pose))
        hypotheses.push_back({static_cast<int>(i), pose});
  return hypotheses;
}

StartChoice SelectStart(const AlignSource& source,
                        const AlignModel& model,
                        std::span<const Eigen::Isometry3d> starts,
                        const AlignOptions& options,
                        ThreadPool* pool) {
  options.Validate();
  if (starts.empty()) ThrowInvalid("alignment: no start poses to select from");
  std::vector<std::pair<int, Eigen::Isometry3d>> hypotheses =
      StartHypotheses(source, model, starts, options);
  const bool robust = options.select_score == AlignOptions::SelectScore::kRobustCost;
  // body(i) for every i, on the pool when there is one; each i writes only its own slot.
  auto for_each = [&](std::size_t n, const std::function<void(std::size_t)>& body) {
    if (pool && n > 1)
      pool->ParallelFor(n, body);
    else
      for (std::size_t i = 0; i < n; ++i) body(i);
  };
  auto score = [&](const IcpResult& r) { return robust ? r.robust_cost_m : r.trimmed_mean_m; };
  // Screen cheaply and keep the best `keep` (stable: ties keep the given order).
  auto screen = [&](std::size_t points, int iterations, int keep) {
    if (keep <= 0 || static_cast<int>(hypotheses.size()) <= keep) return;
    const OrientedPoints few = Subsample(source.icp_points, points);
    IcpOptions o = options.icp;
    o.max_iterations = iterations;
    if (model.index.has_seed_grid()) o.correspondence = Correspondence::kSeedGrid;
    std::vector<std::pair<double, std::size_t>> scored(hypotheses.size());
    for_each(hypotheses.size(), [&](std::size_t h) {
      const IcpResult r = Icp(few, model, hypotheses[h].second, o);
      hypotheses[h].second = r.transform;
      scored[h] = {score(r), h};
    });
    std::stable_sort(
        scored.begin(), scored.end(), [](auto& a, auto& b) { return a.first < b.first; });
    std::vector<std::pair<int, Eigen::Isometry3d>> kept;
    for (int k = 0; k < keep; ++k) kept.push_back(hypotheses[scored[k].second]);
    hypotheses = std::move(kept);
  };
  if (options.prescreen_keep > options.refine_count)
    screen(options.prescreen_points, options.prescreen_iterations, options.prescreen_keep);
  screen(options.screen_points, options.screen_iterations, options.refine_count);
  const OrientedPoints few = Subsample(source.icp_points, options.select_points);
  IcpOptions quick = options.icp;
  quick.max_iterations = options.select_iterations;
  std::vector<IcpResult> refined(hypotheses.size());
  for_each(hypotheses.size(),
           [&](std::size_t h) { refined[h] = Icp(few, model, hypotheses[h].second, quick); });
  StartChoice best;  // the first of the smallest scores, as one at a time
  for (std::size_t h = 0; h < hypotheses.size(); ++h)
    if (score(refined[h]) < best.score_m)
      best = {hypotheses[h].first, refined[h].transform, score(refined[h])};
  // Every score infinite or NaN: no points to fit (select/screen points 0) or NaN points.
  if (best.start < 0)
    ThrowInvalid(
        "alignment: no start hypothesis could be scored (AlignOptions select_points / "
        "screen_points "
        "must be > 0 and the source points finite)");
  return best;
}

namespace {

// The final ICP from `start`; with `guard`, the start kept when it scores better: ICP can slide
// off a good start on a few points (measured: a PSB ship's single view of 104 points, 0.02 ->
// 0.17 diameters).
IcpResult FineStage(const AlignSource& source,
                    const AlignModel& model,
                    const Eigen::Isometry3d& start,
                    const IcpOptions& icp,
                    bool guard) {
  IcpResult r = Icp(source.icp_points, model, start, icp);
  if (guard) {
    IcpOptions none = icp;
    none.max_iterations = 0;
    if (IcpResult at_start = Icp(source.icp_points, model, start, none);
        at_start.robust_cost_m < r.robust_cost_m)
      r = at_start;
  }
  return r;
}

}  // namespace

AlignResult Align(const AlignSource& source,
                  const AlignModel& model,
                  const AlignOptions& options,
                  ThreadPool* pool) {
  options.Validate();
  AlignResult out;
  const auto t0 = Clock::now();
  Eigen::Isometry3d start;
  bool select_guard = false;
  const bool several = options.rough.candidate_views > 1 || options.rough.roll_peaks_as_candidates;
  if (options.run_icp && options.select_by_icp &&
      (several || options.symmetry_turns > 1 || options.principal_axes_starts)) {
    std::vector<RoughCandidate> candidates = RoughCandidates(source, model, options.rough);
    std::vector<Eigen::Isometry3d> starts;
    for (RoughCandidate& c : candidates) {
      if (options.rough.visible_centroid)
        CorrectVisibleCentroid(source, model, &c, several ? options.centroid_passes : 2);
      starts.push_back(c.transform);
    }
    if (options.principal_axes_starts)
      for (const Eigen::Isometry3d& t : PrincipalAxesStarts(source, model)) starts.push_back(t);
    const StartChoice choice = SelectStart(source, model, starts, options, pool);
    start = choice.pose;
    select_guard = options.select_score == AlignOptions::SelectScore::kRobustCost;
    if (choice.start < static_cast<int>(candidates.size())) {
      out.best = candidates[choice.start];
    } else {
      out.best.transform = starts[choice.start];  // a principal-axes start: no view, no overlap
    }
  } else {
    out.best = RoughAlign(source, model, options.rough);
    start = out.best.transform;
  }
  out.rough = out.transform = out.best.transform;
  const auto t1 = Clock::now();
  out.rough_seconds = Seconds(t0, t1);
  if (options.run_icp) {
    out.icp = FineStage(source, model, start, options.icp, select_guard);
    out.transform = out.icp.transform;
    out.icp_seconds = Seconds(t1, Clock::now());
  }
  return out;
}

AlignResult AlignFromStarts(const AlignSource& source,
                            const AlignModel& model,
                            std::span<const Eigen::Isometry3d> starts,
                            const AlignOptions& options,
                            ThreadPool* pool) {
  options.Validate();
  const auto t0 = Clock::now();
  AlignResult out;
  const StartChoice choice = SelectStart(source, model, starts, options, pool);
  out.rough = out.transform = out.best.transform = starts[choice.start];
  const auto t1 = Clock::now();
  out.rough_seconds = Seconds(t0, t1);
  out.icp = FineStage(source,
                      model,
                      choice.pose,
                      options.icp,
                      options.select_score == AlignOptions::SelectScore::kRobustCost);
  out.transform = out.icp.transform;
  out.icp_seconds = Seconds(t1, Clock::now());
  return out;
}

AlignResult Refine(const AlignSource& source,
                   const AlignModel& model,
                   const Eigen::Isometry3d& start,
                   const AlignOptions& options) {
  options.Validate();
  const auto t0 = Clock::now();
  AlignResult out;
  out.rough = out.transform = out.best.transform = start;
  out.icp = FineStage(source,
                      model,
                      start,
                      options.icp,
                      options.select_score == AlignOptions::SelectScore::kRobustCost);
  out.transform = out.icp.transform;
  out.icp_seconds = Seconds(t0, Clock::now());
  return out;
}

AlignResult AlignPrincipalAxes(const AlignSource& source,
                               const AlignModel& model,
                               const IcpOptions& icp) {
  icp.Validate();
  const auto t0 = Clock::now();
  AlignResult best;
  best.icp.trimmed_mean_m = std::numeric_limits<double>::infinity();
  for (const Eigen::Isometry3d& t : PrincipalAxesStarts(source, model)) {
    const IcpResult r = Icp(source.icp_points, model, t, icp);
    if (r.trimmed_mean_m < best.icp.trimmed_mean_m) {
      best.icp = r;
      best.rough = t;
      best.transform = r.transform;
    }
  }
  best.icp_seconds = Seconds(t0, Clock::now());
  return best;
}

AlignResult AlignCentroid(const AlignSource& source,
                          const AlignModel& model,
                          const IcpOptions& icp) {
  icp.Validate();
  const auto t0 = Clock::now();
  AlignResult out;
  out.rough.translation() = model.center_of_mass - source.centroid;
  out.icp = Icp(source.icp_points, model, out.rough, icp);
  out.transform = out.icp.transform;
  out.icp_seconds = Seconds(t0, Clock::now());
  return out;
}

AlignSource ScaledSource(const AlignSource& s, double factor) {
  AlignSource out = s;
  for (auto& p : out.points.points) p *= factor;
  for (auto& p : out.icp_points.points) p *= factor;
  out.centroid *= factor;
  for (auto& c : out.cameras) c.camera_to_world.translation() *= factor;
  return out;
}

Eigen::Isometry3d PoseAtScale(const Eigen::Isometry3d& pose,
                              const Eigen::Vector3d& centroid,
                              double from,
                              double to) {
  Eigen::Isometry3d out = pose;
  out.translation() += pose.linear() * (centroid * (from - to));
  return out;
}

std::vector<Eigen::Isometry3d> PrincipalAxesStarts(const AlignSource& source,
                                                   const AlignModel& model) {
  const Eigen::Matrix3d as = PrincipalAxes(source.points.points);
  std::vector<Eigen::Isometry3d> out;
  for (const Eigen::Vector3d& f : {Eigen::Vector3d(1, 1, 1),
                                   Eigen::Vector3d(1, -1, -1),
                                   Eigen::Vector3d(-1, 1, -1),
                                   Eigen::Vector3d(-1, -1, 1)}) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = model.principal_axes * f.asDiagonal() * as.transpose();
    t.translation() = model.center_of_mass - t.linear() * source.centroid;
    out.push_back(t);
  }
  return out;
}

std::vector<Eigen::Matrix3d> AxisRotations() {
  std::vector<Eigen::Matrix3d> out;
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& p : perms) {
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
      for (int k = 0; k < 3; ++k) m(k, p[k]) = (signs >> k & 1) ? -1.0 : 1.0;
      if (m.determinant() > 0) out.push_back(m);
    }
  }
  return out;
}

}  // namespace capgrasp::align
