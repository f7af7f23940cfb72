// Alignment of a partial scan, or of a whole model, to a database model (seed paper III-A):
// a rough stage from the Cap descriptors, then trimmed point-to-plane ICP.
//
// One code path for both sources. An AlignSource is oriented points in its own frame (a scan:
// world; a model: its mesh frame), their centroid, a centre view direction (centroid -> central
// camera), a Cap bag, the solid angle it spans, and for a scan its cameras (what hides the rest
// of the object). An AlignModel is a database model prepared once: dense surface samples with
// normals in a k-d tree, an Embree scene, its 60 view directions and their bags.
//
// Rough stage (RoughAlign), for each of the `candidate_views` model views sharing most codewords
// with the source's cap (eq. 4 ranks them; the paper keeps the first):
//  1. rotate the source so its centre direction lies on the model view's ray (shortest arc);
//  2. roll about that ray: silhouettes of both from the shared direction (orthographic
//     projections of the source points and of the model samples on a grid of radius/32 cells,
//     closed by one cell), IoU over roll angles every 10 deg, the best two peaks refined at 1
//     deg and then 0.25 deg; the candidate with the best IoU wins;
//  3. translate: the paper puts the source centroid on the model's centre of mass. A scan's
//     centroid is of its visible surface, biased toward the cameras; with `visible_centroid`
//     the silhouettes' area centroids are matched in the image plane, then the source centroid
//     is put on the centroid of the model surface the source's cameras would see under the
//     current estimate (rendered at reduced resolution, twice).
// Restarts (SelectStart): each candidate's pose also turned by the 24 rotations of the model's
// principal frame (near-symmetries: half turns, and quarter turns of box-like shapes), plus the
// principal-axes baseline's 4 starts, repeats dropped; each screened by a cheap ICP on the
// sample index's seed grid, the best 5 refined by a short ICP, the smallest robust cost (scan ->
// model only, no ground truth: every scan point's distance capped at the inlier radius, the cap
// for a point with no normal-compatible surface near it) wins.
// Fine stage (Icp): point-to-plane ICP on the voxel-thinned source points, correspondences by
// the nearest surface sample (k-d tree) or the exact closest surface point (Embree), pairs
// whose normals differ by more than 60 deg (signed for closed models) dropped (or, as an
// option, paired with a compatible sample nearby: a thin closed wall's near face), the
// `trim` share of the nearest pairs kept (trimmed ICP: robust to partial overlap and to
// differing shapes).
// Thread-safe: everything is per call; models and sources are only read.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <memory>
#include <span>
#include <vector>

#include "capgrasp/align/oriented_points.h"
#include "capgrasp/align/point_index.h"
#include "capgrasp/align/surface_query.h"
#include "capgrasp/features/bag.h"
#include "capgrasp/geometry/mesh.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/query/scan_cap.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/embree_scene.h"

namespace capgrasp {
class ThreadPool;
}

namespace capgrasp::align {

struct ModelPrepOptions {
  int samples = 20000;  // dense surface samples (k-d tree correspondences, silhouettes)
  std::uint64_t seed = 1;
  int seed_grid_cells = 48;  // the k-d tree's seed grid (exact, faster queries); 0: none
  // Throws Error(kInvalidInput) naming the bad field and value.
  void Validate() const;
};

struct AlignModel {
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();
  double radius_m = 0;                           // bounding sphere
  std::vector<Eigen::Vector3d> view_directions;  // 60, as rendered by the builder
  std::vector<Bag> view_bags;                    // 60, or empty (no cap search: view 0 only)
  OrientedPoints samples;
  PointIndex index;  // over samples.points
  // The mesh is closed and consistently wound: sample and surface normals point outward (turned
  // when it is wound inward) and the normal test is signed. false: open or non-manifold, the
  // sign is not trusted and the test compares normals up to sign.
  bool signed_normals = false;
  Eigen::Matrix3d principal_axes = Eigen::Matrix3d::Identity();  // of the samples
  std::shared_ptr<const MeshSurface> surface;  // Embree scene and exact closest points
};

// `view_directions`: the release's 60 view directions of this model (ViewDirections() unless
// the lattice was rotated); `view_bags`: their bags (may be empty). Throws for an empty mesh or
// a wrong count of directions / bags.
AlignModel PrepareModel(const EmbreeDevice& device,
                        const Mesh& mesh,
                        const MeshStats& stats,
                        std::vector<Eigen::Vector3d> view_directions,
                        std::vector<Bag> view_bags,
                        const ModelPrepOptions& options = {});

struct ScanCamera {
  PinholeIntrinsics intrinsics;
  Eigen::Isometry3d camera_to_world = Eigen::Isometry3d::Identity();
};

struct AlignSource {
  OrientedPoints points;      // every back-projected point (silhouettes)
  OrientedPoints icp_points;  // voxel-thinned (ICP)
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_direction = Eigen::Vector3d::UnitZ();
  Bag cap;
  double omega_sr = 0;
  std::vector<ScanCamera> cameras;  // empty: a whole model, nothing hidden
};

struct SourceOptions {
  int stride = 2;                       // back-projection pixel stride
  double voxel_radius_fraction = 0.04;  // ICP voxel, of the scan's bounding radius
  std::size_t max_icp_points = 600;
  // Throws Error(kInvalidInput) naming the bad field and value.
  void Validate() const;
};

// A scan: frames and the query cap built from them (BuildQueryCap: its centroid, centre
// direction, cap and Omega). Throws Error(kInvalidInput) when no frame has object points.
AlignSource ScanSource(std::span<const DepthFrame> frames,
                       const QueryCap& query,
                       const SourceOptions& options = {});
// The same from the frames the query cap was built from (PrepareScanFrames): their depth and
// object masks are not computed again.
AlignSource ScanSource(const ScanFrames& scan,
                       const QueryCap& query,
                       const SourceOptions& options = {});
// A whole model seen as a source, centred on its view `view`, with the cap of `omega_sr`.
AlignSource WholeModelSource(const AlignModel& model,
                             int view,
                             double omega_sr,
                             const SourceOptions& options = {});

struct RoughOptions {
  int candidate_views = 1;       // model views tried, by shared words (the paper: 1)
  bool visible_centroid = true;  // correct the scan centroid's bias (false: the paper's)
  int grid_cells_per_radius = 32;
  double coarse_step_deg = 10;
  // Both refined roll peaks of each view become candidates (for the short-ICP selection).
  bool roll_peaks_as_candidates = false;
  // Throws Error(kInvalidInput) naming the bad field and value.
  void Validate() const;
};

// kSamples: the nearest surface sample (k-d tree); kSurface: the exact closest surface point
// (Embree); kSeedGrid: the seed of the sample index's grid cell (O(1), approximate by about a
// cell; for screening many hypotheses).
enum class Correspondence { kSamples, kSurface, kSeedGrid };

struct IcpOptions {
  int max_iterations = 30;
  double trim = 0.8;  // share of the normal-compatible pairs kept (the nearest)
  double normal_max_deg = 60;
  Correspondence correspondence = Correspondence::kSamples;
  // > 0: on a closed model (signed normals), a point whose nearest sample faces away pairs with
  // the nearest compatible sample within this share of the model radius instead of being
  // dropped: on a wall thinner than the sample spacing the nearest sample is often on the far
  // face. Not with kSeedGrid (approximate by design; the search would cost it its O(1)). Off by
  // default: at 0.05 it lifted the YCB plate's inlier share at its true pose but moved neither
  // experiment (docs/results.md, "What we tried").
  double facing_search_fraction = 0;
  double converge_rotation_rad = 2e-4;
  double converge_translation_fraction = 2e-4;  // of the model radius
  double converge_rms_fraction = 0.002;         // or when the RMS falls by less than this share
  double inlier_radius_fraction = 0.05;         // of the model radius (inlier share)
  // One step's rotation and translation (of the model radius) at most, scaled down together.
  double max_step_rad = std::numeric_limits<double>::infinity();
  double max_step_fraction = std::numeric_limits<double>::infinity();
  // ICP stops (keeping the last pose) rather than move the source centroid farther than this
  // from the model's centre of mass, in model radii: a partial scan's centroid lies inside.
  double max_offset_fraction = 2.0;
  // Throws Error(kInvalidInput) naming the bad field and value.
  void Validate() const;
};

// The defaults are ours (measured best; the paper's recipe: candidate_views 1, visible_centroid
// false, symmetry_turns 0, principal_axes_starts false).
struct AlignOptions {
  RoughOptions rough{.candidate_views = 3};
  IcpOptions icp;
  bool run_icp = true;
  // With several candidates: pick the one whose short ICP (select_iterations on select_points
  // points) ends with the smallest select_score, rather than by overlap.
  bool select_by_icp = true;
  // kRobustCost (IcpResult::robust_cost_m) counts the source points that find no
  // normal-compatible surface near them; kTrimmedMean (the previous default) averages only the
  // nearest compatible pairs, so a wrong pose where few points fit can win (the single views it
  // lost had 13-300 points; in the clearest cases 15-35% of them within the inlier radius of
  // the chosen pose against 60-85% at the true pose). capgrasp-eval alignment, same scans: success
  // at Omega = 0 0.938 -> 0.974 on PSB, 0.987 -> 1.000 on YCB; Omega = pi unchanged (0.995, 1.000).
  // The select path also keeps the selected start when the final ICP ends at a higher cost (ICP
  // sliding off a good start on a few points).
  enum class SelectScore { kRobustCost, kTrimmedMean };
  SelectScore select_score = SelectScore::kRobustCost;
  int select_iterations = 8;
  std::size_t select_points = 250;
  int centroid_passes = 1;  // visible-centroid corrections per candidate (several candidates)
  // Symmetry restarts: every rough candidate is also turned by the rotations of the model's
  // principal frame about its centre of mass (4: the half turns about each axis and none; 24:
  // every axis permutation and flip, i.e. also the quarter turns of box-like shapes). Each such
  // hypothesis is screened by a cheap ICP (screen_iterations on screen_points points, seed-grid
  // correspondences) and the `refine_count` best go on to the select ICP above. Near-symmetric
  // shapes (boxes, cans, mugs) fit a turned pose almost as well by silhouette, so the rough stage
  // alone often picks one; only the residual after ICP tells them apart. 0 or 1: no restarts.
  int symmetry_turns = 24;
  // Also screen the principal-axes baseline's 4 starts (source axes onto the model's): cheap
  // extra hypotheses that help most on single views (Omega = 0) of elongated shapes.
  bool principal_axes_starts = true;
  std::size_t screen_points = 200;
  int screen_iterations = 8;
  int refine_count = 5;
  // A cheaper first screen over all hypotheses keeping the best prescreen_keep (off when not
  // above refine_count).
  int prescreen_keep = 0;
  std::size_t prescreen_points = 100;
  int prescreen_iterations = 4;
  // Checks rough and icp too.
  // Throws Error(kInvalidInput) naming the bad field and value.
  void Validate() const;
};

struct IcpResult {
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();  // source -> model
  double rms_m = 0;            // point-to-plane RMS over the kept pairs
  double inlier_fraction = 0;  // share of ICP points within inlier_radius of the model surface
  double trimmed_mean_m = 0;   // mean point-to-point distance of the kept pairs
  // Mean over every source point of its distance capped at the inlier radius, the cap for a
  // point without a normal-compatible pair: fit and coverage in one (Align's selection score).
  double robust_cost_m = std::numeric_limits<double>::infinity();
  int iterations = 0;
};

struct RoughCandidate {
  int view = -1;
  int shared_words = 0;
  double roll_rad = 0;
  double overlap = 0;  // silhouette IoU at the best roll
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
};

struct AlignResult {
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();  // source -> model
  Eigen::Isometry3d rough = Eigen::Isometry3d::Identity();
  RoughCandidate best;  // the rough stage's winner
  IcpResult icp;
  double rough_seconds = 0, icp_seconds = 0;
};

// Model views ranked by shared words with `cap` at `omega_sr` (eq. 4 order: most shared, then
// lower index); all 60 with 0 shared words when the model has no bags.
std::vector<std::pair<int, int>> RankViews(const AlignModel& model,
                                           const Bag& cap,
                                           double omega_sr);

// The rough stage for one model view: the best roll, and both refined roll peaks by overlap.
std::vector<RoughCandidate> RoughForViewPeaks(const AlignSource& source,
                                              const AlignModel& model,
                                              int view,
                                              const RoughOptions& options);
RoughCandidate RoughForView(const AlignSource& source,
                            const AlignModel& model,
                            int view,
                            const RoughOptions& options);
// The rough stage for each of the best candidate views, by decreasing overlap (no centroid
// correction yet).
std::vector<RoughCandidate> RoughCandidates(const AlignSource& source,
                                            const AlignModel& model,
                                            const RoughOptions& options);
// Step 3's correction of the scan centroid's bias (a no-op for sources without cameras).
void CorrectVisibleCentroid(const AlignSource& source,
                            const AlignModel& model,
                            RoughCandidate* candidate,
                            int passes = 2);
// The rough stage over the best candidate views (the best overlap wins).
RoughCandidate RoughAlign(const AlignSource& source,
                          const AlignModel& model,
                          const RoughOptions& options);

IcpResult Icp(const OrientedPoints& source,
              const AlignModel& model,
              const Eigen::Isometry3d& initial,
              const IcpOptions& options);

// The hypotheses SelectStart screens: each start turned by options.symmetry_turns (start
// index, pose), repeats dropped (rotation within about 0.04 deg and the source centroid within
// 1e-4 model radii of an earlier one): the 4 principal-axes starts are closed under the turns of
// the model's principal frame, so their 96 turned poses are the same 24 (measured: 168 -> 96
// hypotheses, the alignment 0.8 of the time).
std::vector<std::pair<int, Eigen::Isometry3d>> StartHypotheses(
    const AlignSource& source,
    const AlignModel& model,
    std::span<const Eigen::Isometry3d> starts,
    const AlignOptions& options);
// The restart and selection stage of Align: the StartHypotheses screened (when there are more
// than refine_count), the rest refined by the select ICP; the smallest options.select_score
// wins. Throws Error(kInvalidInput) for no starts, or when no hypothesis can be scored.
struct StartChoice {
  int start = -1;                                            // index into the starts
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();    // after the select ICP
  double score_m = std::numeric_limits<double>::infinity();  // its select_score
};
// With a pool, the hypotheses' ICPs run on it; the choice is the same with any pool or none.
StartChoice SelectStart(const AlignSource& source,
                        const AlignModel& model,
                        std::span<const Eigen::Isometry3d> starts,
                        const AlignOptions& options,
                        ThreadPool* pool = nullptr);

// Rough + fine; the start selection on `pool` when given (the same result with any pool).
AlignResult Align(const AlignSource& source,
                  const AlignModel& model,
                  const AlignOptions& options = {},
                  ThreadPool* pool = nullptr);

// Align's selection and fine stage from the caller's starts instead of the rough stage's (e.g.
// a pose the geometric verification found at another scale): SelectStart over the starts and
// their symmetry turns, then the final ICP with Align's guard. `best.transform` is the chosen
// start. Throws as SelectStart.
AlignResult AlignFromStarts(const AlignSource& source,
                            const AlignModel& model,
                            std::span<const Eigen::Isometry3d> starts,
                            const AlignOptions& options = {},
                            ThreadPool* pool = nullptr);

// The fine stage alone from `start` (source -> model), with Align's guard (the start kept when
// ICP ends at a higher robust cost): a pose known near, e.g. the same scan's alignment to the
// model at a neighbouring scale.
AlignResult Refine(const AlignSource& source,
                   const AlignModel& model,
                   const Eigen::Isometry3d& start,
                   const AlignOptions& options = {});

// Baselines. Principal axes: the source's and the model's principal axes matched in order, the
// 4 proper sign flips each refined by ICP, the best by trimmed distance kept; centroid: the
// centroid on the centre of mass, rotation untouched, then ICP.
AlignResult AlignPrincipalAxes(const AlignSource& source,
                               const AlignModel& model,
                               const IcpOptions& icp = {});
AlignResult AlignCentroid(const AlignSource& source,
                          const AlignModel& model,
                          const IcpOptions& icp = {});

// The scan scaled by `factor` about the world origin (points, centroid, camera centres): a scan
// brought to a model's scale.
AlignSource ScaledSource(const AlignSource& source, double factor);

// A pose of the source scaled by `from` (ScaledSource; source -> model) carried to the source
// scaled by `to`: the same rotation, the scaled centroid kept where it maps (a start for the
// same scan aligned at a neighbouring scale).
Eigen::Isometry3d PoseAtScale(const Eigen::Isometry3d& pose,
                              const Eigen::Vector3d& centroid,
                              double from,
                              double to);

// The principal-axes baseline's starts (the source's principal axes onto the model's, the 4
// proper sign flips), also screened by Align.
std::vector<Eigen::Isometry3d> PrincipalAxesStarts(const AlignSource& source,
                                                   const AlignModel& model);

// The 24 proper rotations that permute and flip the coordinate axes.
std::vector<Eigen::Matrix3d> AxisRotations();

}  // namespace capgrasp::align
