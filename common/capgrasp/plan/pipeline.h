// The online pipeline, one function shared by the query server and the evaluation: depth
// images of an unseen object -> grasps in the caller's frame, ranked (the seed paper's III-IV).
//  1. Segmentation per image: pixels outside a given mask, a pixel box, or (back-projected) a
//     workspace box in world coordinates are removed (a workspace box removes the table);
//     then the query cap keeps the largest connected component. Images left empty are dropped;
//     none left is Error(kInvalidInput).
//  2. Query cap (query/scan_cap.h) with the release's options; its Omega, centre direction.
//  3. The k nearest models by eq. 1 on the CapIndex of the scan's standard Omega (or the
//     caller's own neighbours); with `verify`, the top verify->top_k of the search re-ranked by
//     the scan's fit to each (align/verify.h: geometric verification), with hub_weight
//     hub-corrected by the release's fit priors (align/fit_priors.h), and the first k kept
//     (with the next ones up to extend_k held back for step 5).
//  4. The scan's size (align/measures.h) picks, per neighbour, the two instances whose
//     bounding radii bracket it (the two smallest or largest when outside the range).
//  5. The scan aligned to each instance (align/aligner.h; the scan is scaled by 1 / scale and
//     aligned to the model at scale 1, so the instance's pose is rigid: x_inst = R x + s t);
//     when none of the k models fits (the best inlier share below extend_below_inlier), the
//     held-back models are aligned too. Each in full, or with reuse_alignment the other of a
//     neighbour's two from the pose of the one nearest the scan's size by ICP alone, or with
//     align_seed from the verification's pose.
//  6. Every stored grasp of every chosen instance carried into the scan's (world) frame; with
//     scan_grasps, when the neighbours fit poorly, grasps planned on the scan's completed hull
//     (scan_hull.h) beside them, as from one more neighbour.
//  7. Cross-testing among the chosen neighbours (grasp-quality.md): each grasp from a neighbour
//     run by the static analysis (at the carried pose, or after approach-to-contact as the
//     release's cross-tests: live_approach) on every chosen instance of the other neighbours
//     (live; with crosstest_analysis dynamic, the dynamic test from that pose), or
//     read from the release's stored cross-tests; ranked (ranking.h) by the cross-test share
//     (closed + 1) / (tested + 2) times the inlier share of its neighbour's alignment to the
//     scan (a grasp that transfers among similar models, from a model that fits this scan), or
//     that hedged across neighbour models (a poorly fitting model gives way to the next after
//     one grasp), or by closed count (the paper's); ties by the mean epsilon of its closed
//     results including its own.
//  8. The top N, best first, each seated on the scan (scan_seat.h: the palm slid along its
//     approach to where the open hand touches the seen surface; seat_on_scan) and checked
//     against the scan points: a grasp whose open or closed hand holds scan points more than
//     `scan_penetration_m` inside a link would hit seen surface; it is flagged and moved behind
//     every clear grasp (or dropped, or kept in place and flagged).
// Thread-safe: everything is per call; the release is only read and the cache is thread-safe.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <chrono>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "capgrasp/align/aligner.h"
#include "capgrasp/align/fit_priors.h"
#include "capgrasp/align/verify.h"
#include "capgrasp/dynamics/grasp_analysis.h"
#include "capgrasp/grasp/planner.h"
#include "capgrasp/grasp/transfer.h"
#include "capgrasp/plan/grasp_release.h"
#include "capgrasp/plan/ranking.h"
#include "capgrasp/plan/scan_hull.h"
#include "capgrasp/plan/scan_seat.h"
#include "capgrasp/query/scan_cap.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/thread_pool.h"

namespace capgrasp::plan {

// The request's time limit passed between two stages (not the caller's data: kind kIo).
class DeadlineError : public Error {
 public:
  explicit DeadlineError(const std::string& message) : Error(ErrorKind::kIo, message) {}
};

struct WorkspaceBox {
  Eigen::Vector3d min_m = Eigen::Vector3d::Zero();  // world frame
  Eigen::Vector3d max_m = Eigen::Vector3d::Zero();
};

struct PixelBox {
  int x = 0, y = 0, width = 0, height = 0;
};

struct ScanImage {
  DepthFrame frame;
  cv::Mat mask;                 // CV_8UC1 of the frame's size, non-zero = object; or empty
  std::optional<PixelBox> box;  // pixels outside are not the object
};

enum class CrossTestSource { kStored = 0, kLive = 1 };
std::string_view CrossTestSourceName(CrossTestSource source);  // "stored", "live"
// kDrop: a grasp whose hand would hold seen surface is not returned; kFlag: it is returned in
// its place, flagged; kDemote: flagged and returned after every clear grasp (in their order);
// kSkip: no check in the pipeline (the caller checks the grasps it uses, CheckAgainstScan).
enum class ScanCheck { kDrop = 0, kFlag = 1, kSkip = 2, kDemote = 3 };
std::string_view ScanCheckName(ScanCheck check);  // "drop", "flag", "skip", "demote"
struct PlanOptions {
  int k = 3;  // nearest models, in [1, 64]
  // When none of the k models fits the scan (the best inlier share of their alignments below
  // extend_below_inlier), the next models of the search are aligned too, up to extend_k in all
  // (0 or <= k: never). A scan no stored model resembles gets more shapes to borrow from, at
  // the alignment cost of the few queries that need them; off by default: with extend_k = 5
  // the grasp experiment on YCB lost 0.005 within the first 2 candidates, on psb-subset it
  // changed nothing (docs/results/grasping.md).
  int extend_k = 0;
  double extend_below_inlier = 0.25;
  int top_n = 10;  // grasps returned at most, in [1, 1000]
  CrossTestSource crosstest = CrossTestSource::kStored;
  Ranking ranking = Ranking::kCrossTestFit;  // ranking.h
  std::optional<WorkspaceBox> workspace;
  ScanCheck scan_check = ScanCheck::kDemote;
  double scan_penetration_m = 0.004;  // deeper than this inside a link: a collision (noise)
  int scan_penetration_points = 3;    // at least this many such points
  double pregrasp_backoff_m = 0.10;   // the pre-grasp pose: the palm this far back on the approach
  // Each returned grasp's palm slid along its approach to where the open hand touches the scan
  // (scan_seat.h), so the grasp pose is on the seen surface; false: the carried pose as is.
  bool seat_on_scan = true;
  SeatOptions seat;
  // A model left out of the search (an evaluation's query object, a model known to be wrong).
  std::optional<std::int64_t> exclude_model_id;
  // When not empty, these models (release ids, at most 64, no repeats) replace the search: the
  // caller knows the neighbours (an evaluation's exact database cap, a user who knows the
  // object's kind); each is reported at its eq. 1 distance to the scan's cap, in the given order.
  std::vector<std::int64_t> neighbour_ids;
  // Live cross-tests: the static analysis at the carried pose (the direct test, false), or
  // approach-to-contact first as the release's stored cross-tests were (true, `transfer`).
  bool live_approach = false;
  TransferOptions transfer;
  // Live cross-tests: the static analysis (the default) or the dynamic one from the same pose
  // (dynamics/grasp_analysis.h; about 0.1 s per test: a query with 3 neighbours runs some
  // hundreds). Stored cross-tests are the release's (its crosstests stage's analysis).
  GraspAnalysis crosstest_analysis = GraspAnalysis::kStatic;
  DynamicGraspOptions dynamic;  // kDynamic; quality.mu is the release's
  // When set, the pipeline stops between stages once it is past (DeadlineError).
  std::optional<std::chrono::steady_clock::time_point> deadline;
  // Align's defaults but the 3 best screened starts refined rather than 5: on the load
  // benchmark's 20 scans 0.90 of the CPU a request, 194 of 200 returned grasps the same, the
  // neighbours' residual 2.322 -> 2.328 mm, inlier share 0.525 -> 0.524 (docs/api.md).
  align::AlignOptions align = [] {
    align::AlignOptions o;
    o.refine_count = 3;
    return o;
  }();
  // Of a neighbour's two bracketing instances, only the one nearest the scan's size aligned in
  // full, the other refined by ICP from that pose: about a third of the alignment's CPU saved,
  // but the server's end-to-end test closed 15 of 40 grasps on the left-out can with it against
  // 18 of 40 without (docs/api.md, the load benchmark), so it is not the default.
  bool reuse_alignment = false;
  // Where step 5's alignments start when the neighbours were verified. kRough: Align's rough
  // stage and start selection, per instance. kVerifySelect: the verification's pose of the
  // model (the scan at its own size; moved to the instance's scale about the scan centroid)
  // and its symmetry turns, screened and selected as Align's (no rough stage).
  // kVerifyRefine: the final ICP from that pose alone.
  enum class AlignSeed { kRough, kVerifySelect, kVerifyRefine };
  AlignSeed align_seed = AlignSeed::kRough;
  // Grasps planned on the scan itself (scan_hull.h: the seen points mirrored through a plane
  // facing the cameras, their convex hull, planned as the builder plans a model), up to
  // scan_grasps of them, when the best inlier share of the neighbours' alignments is below
  // scan_grasps_below_inlier (0: never; above 1: always). They enter the ranking as one more
  // neighbour, model_id -1, "scan hull": no cross-tests, so (0 + 1) / (0 + 2) = 0.5, times
  // the scan's inlier share on the hull. An object no stored model resembles still gets grasps
  // made for its own seen shape. On YCB they raised the share grasped within the first 2 / 4
  // candidates from 0.885 / 0.955 to 0.906 / 0.979 (always: 0.915 / 0.981, at about 0.75 s
  // more per request; docs/results/grasping.md).
  int scan_grasps = 5;
  double scan_grasps_below_inlier = 0.5;
  ScanHullOptions scan_hull;
  PlannerOptions scan_planner = [] {
    PlannerOptions o;
    o.max_trials = 400;
    o.enough_candidates = 40;
    o.max_evaluations = 30;
    return o;
  }();
  // Geometric verification of the search's top verify->top_k (step 3), on by default: it wins
  // retrieval and the grasp experiment (docs/results.md); none: the bag's order (the paper's).
  // Not applied to the caller's neighbour_ids.
  std::optional<align::VerifyOptions> verify = align::VerifyOptions{};
  // The hub correction of the verified ranking (align/fit_priors.h) by the release's stored
  // priors at the scan's estimated solid angle (its "priors" stage), exclude_model_id's own
  // scans left out, z-scored; > 0: on at that weight (0.1: the best measured for retrieval,
  // NN 0.762 -> 0.795 on psb-subset). Off by default: in the grasp experiment it lowered YCB's
  // share grasped within 4 candidates (0.981 -> 0.970) and raised psb-subset's (0.968 -> 0.980;
  // docs/results.md, "Hub correction").
  // Without priors at that solid angle, or without verify, the ranking is uncorrected
  // (PlanResult::hub_corrected).
  double hub_weight = 0;
  align::HubForm hub_form = align::HubForm::kZScore;
  // Throws Error(kInvalidInput) naming the bad field.
  void Validate() const;
};

struct StageTimes {
  double segmentation_ms = 0, query_cap_ms = 0, search_ms = 0, verify_ms = 0, prepare_ms = 0,
         align_ms = 0, scan_grasps_ms = 0, transfer_ms = 0, crosstest_ms = 0, scan_check_ms = 0,
         total_ms = 0;
};

struct Neighbour {
  std::int64_t model_id = 0;
  std::string name, class_name;
  std::int64_t instance_id = 0;
  double scale = 1.0;
  double distance = 1.0;  // eq. 1
  // The scan's fit (align/verify.h FitCheck::fit, 0 = on the surface) when it was verified;
  // NaN otherwise.
  double fit = std::numeric_limits<double>::quiet_NaN();
  // instance frame <- world (the alignment), the residual (robust cost, m) and inlier share
  Eigen::Isometry3d instance_from_world = Eigen::Isometry3d::Identity();
  double residual_m = 0;
  double inlier_fraction = 0;
  double align_ms = 0;  // this alignment's time (rough stage and ICP; not in the answer)
};

struct RankedGrasp {
  int rank = 0;
  int neighbour = -1;  // index into PlanResult::neighbours (its source instance)
  int grasp_rank = 0;  // the stored grasp's rank within its instance (its id with the instance)
  Eigen::Isometry3d palm_world = Eigen::Isometry3d::Identity();  // palm frame -> world
  // The neighbour's grasp carried by the alignment; palm_world is it moved by seat_travel_m
  // along the approach when seated on the scan.
  Eigen::Isometry3d carried_palm_world = Eigen::Isometry3d::Identity();
  bool seated = false;
  double seat_travel_m = 0;
  Eigen::Isometry3d pregrasp_world = Eigen::Isometry3d::Identity();  // backed off on the approach
  Eigen::Vector3d approach_world = Eigen::Vector3d::UnitZ();         // unit
  Eigen::VectorXd pregrasp_dofs, final_dofs;                         // hand DOF order, SI
  Eigen::VectorXd pregrasp_joints, final_joints;                     // hand joint order, SI
  double own_epsilon = 0;                                            // on its own instance (stored)
  int crosstest_closed = 0, crosstest_tested = 0;
  double mean_epsilon = 0;  // of its closed results, its own included
  int scan_points_inside = 0;
  bool collides_with_scan = false;
};

struct PlanResult {
  // In the search's order (verified: by fit), then scale; then the scan hull (model_id -1)
  // when scan grasps were planned.
  std::vector<Neighbour> neighbours;
  std::vector<RankedGrasp> grasps;  // best first
  std::string outcome;              // "ok", or why nothing graspable was found
  Eigen::Vector3d centroid_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_direction = Eigen::Vector3d::UnitZ();
  double omega_sr = 0;
  SolidAngle omega = SolidAngle::k0;
  double size_m = 0;  // the scan's estimated bounding radius
  int images_used = 0;
  int candidates = 0;                // grasps carried into the scan's frame
  int dropped_by_scan_check = 0;     // passed over by the check (kDrop: lost; kDemote: moved back)
  bool neighbours_extended = false;  // extend_k applied: the k models fitted poorly
  bool hub_corrected = false;        // the verified ranking was hub-corrected (hub_weight)
  int scan_grasps = 0;               // planned on the scan's hull (scan_grasps)
  std::string scan_grasps_note;      // why none were planned when they were wanted
  CrossTestSource crosstest = CrossTestSource::kLive;  // what was used
  std::string crosstest_note;
  std::vector<Eigen::Vector3d> scan_points;  // world, every 2nd pixel (pictures, tests)
  StageTimes times;
};

// Throws Error(kInvalidInput) for bad options or images (naming them) and when segmentation
// leaves nothing; DeadlineError past the deadline. With a pool, the verification (step 3), the
// alignments (5), live cross-tests (7) and scan checks (8) of this one request run on it (one
// client's latency on a multi-core server); the result is the same with any pool or none.
PlanResult QueryGrasps(const GraspRelease& release,
                       ModelCache& cache,
                       std::span<const ScanImage> images,
                       const PlanOptions& options,
                       ThreadPool* pool = nullptr);

// The scan points more than `depth_m` inside the hand's links at the given joint values with
// the palm at `palm_world` (the check of step 8).
int ScanPointsInsideHand(const HandModel& hand,
                         const Eigen::Isometry3d& palm_world,
                         const Eigen::VectorXd& joint_values,
                         std::span<const Eigen::Vector3d> points,
                         double depth_m);

// Step 8 on one grasp: sets g.scan_points_inside (the larger of the open and closed hand's
// count) and g.collides_with_scan (at least options.scan_penetration_points of them).
void CheckAgainstScan(const HandModel& hand,
                      std::span<const Eigen::Vector3d> scan_points,
                      const PlanOptions& options,
                      RankedGrasp& g);

}  // namespace capgrasp::plan
