// capgrasp-eval grasping: the seed paper's section IV. Every model of a release, in a seeded
// random pose, is scanned from 6 sets of nearby views; each scan goes through the query
// pipeline (plan/pipeline.h, the function behind POST /v1/grasp-plans) with the model itself
// left out of the search; the top candidates are tested on the model's true geometry by the
// static analysis and by the dynamic analysis, each after approach-to-contact as the release's
// cross-tests do. Ablations run on the same scans. The report is grasping_report.cc.
#include "grasping_eval.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <random>
#include <sstream>

#include "capgrasp/dynamics/dynamic_grasp.h"
#include "capgrasp/dynamics/mass_properties.h"
#include "capgrasp/eval/plot.h"
#include "capgrasp/features/bag.h"
#include "capgrasp/grasp/transfer.h"
#include "capgrasp/plan/grasp_release.h"
#include "capgrasp/plan/pipeline.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/util/cli_args.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/parallel.h"
#include "capgrasp/util/progress.h"
#include "capgrasp/util/strings.h"
#include "grasping_summary.h"
#include "scan_sim.h"

namespace capgrasp::eval_cli {

const char* const kGraspingUsage = R"(
  capgrasp-eval grasping --db RELEASE --json OUT.json --plot OUT.png [--models N] [--names LIST]
                         [--view-sets N] [--scale S] [--candidates N] [--ablations LIST]
                         [--ablation-view-sets N] [--dynamic main|all|none]
                         [--dynamic-time-step S] [--keep-own-model] [--retest-dynamic RUN.json]
                         [--verify K] [--hub-weight W] [--memory-mib M] [--jobs N] [--quiet]

The seed paper's grasp experiment (section IV, Figure 3). Every model of the release (the first
N with --models; only the named ones with --names, comma-separated), at its instance of scale S (default 1.0) as the true object, in a seeded
random pose: 6 view sets (--view-sets, 1..6), each centred on a face direction of the model's
oriented bounding box, rendered as a sensor sees it (a camera at the centre and a ring on the
boundary of an Omega = pi cap: 640 x 480, fx = fy = 525 px, 0.5 to 1.0 m away, noise on). Each
scan goes through the query pipeline (plan/pipeline.h, as POST /v1/grasp-plans) with the model
left out of the search, with the pipeline's defaults: 3 nearest models, each at the 2 scales bracketing the scan's size, aligned, grasps carried into
the scan's frame, ranked by the release's stored cross-test share times the source neighbour's
fit to the scan (plan/ranking.h), those whose hand would hold seen scan points moved behind
the clear ones. The first --candidates (default 5) are
tested on the model's true geometry, in the object's frame: static (approach-to-contact from
3 cm back, as the release's cross-tests, then the static analysis: success is force closure),
dynamic (the same approach, then the ODE test from there: success is force closure or weak
closure, the object held), static-direct (the static test at the returned grasp pose, no
approach: what a robot gets that moves there and closes; the pose is seated on the scan) and
static-carried (the same at the carried pose, not seated: the paper's static test).

Ablations on the same scans (--ablations, comma-separated; default all), each one change to
the pipeline's defaults (the main variant): hedged (cross-test x fit hedged across neighbour
models, plan/ranking.h), fit (cross-test x fit), crosstest (the paper's ranking: the stored
cross-tests' closed count, ties by mean epsilon), own-epsilon (the candidates ordered by their
stored grasp's own epsilon), random (a seeded random order), extend (k = 3 extended to 5 models
when the first 3 fit the scan poorly, plan/pipeline.h extend_k; off by default), drop (the
grasps the scan check passes over lost instead of demoted behind the clear ones), scan-grasps
(no grasps planned on the scan's own completed hull, plan/pipeline.h scan_grasps; by default
they join the neighbours' when the 3 models' best inlier share is below 0.5),
scan-grasps-0.25 (they join below 0.25), scan-grasps-always (whatever the fit), k1 and k5 (1
or 5 nearest models, never
extended), live (cross-tests simulated among the chosen neighbours for this query, by
approach-to-contact), exact (neighbours from the model's own stored database cap at Omega = pi
around the lattice view nearest the scan's centre, searched by eq. 1: what retrieval from the
scan costs), omega0 and omega-pi3 (scans of one camera, and of pi/3); none for none. Static and
static-direct analysis for every variant; dynamic for the main one (--dynamic main), every one
(all) or none; --dynamic-time-step: its ODE step (default the paper's 2.5 ms). The costly
ablations (k5, live, exact, omega0, omega-pi3: pipeline runs of their own) run on the first
--ablation-view-sets view sets (default 2). --keep-own-model (a diagnostic): the model stays
searchable. --verify K: every query's neighbours from the bag search's top K re-ranked by
geometric verification (align/verify.h; default 20, as the server; 0: off, the paper's bag
order). --hub-weight W: the hub correction of the verified ranking by the release's fit
priors (its priors stage) at weight W (default 0, off, as the server). --retest-dynamic
RUN.json: no queries; the dynamic tests of RUN's candidates run
again from the same approach poses, everything else kept (give RUN's --models).

Output: a table on stdout (variant, analysis, share of models grasped within the first
n = 1..5 candidates, mean over view sets, and the standard deviation between view sets), the
JSON (summary records plus every query's neighbours, candidates and outcomes, and times) and a
PNG like the paper's Figure 3 (static and dynamic, with the paper's published points).
capgrasp-eval grasping-report turns one or more JSON files into a Markdown page.
)";

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using Json = nlohmann::json;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// The pipeline runs of one query; the variants choose and order candidates from them.
enum Run { kMain = 0, kLive, kExact, kOmega0, kOmegaPi3, kNumRuns };
constexpr const char* kRunNames[kNumRuns] = {"main", "live", "exact", "omega0", "omega-pi3"};

// A variant: the run it draws from, the nearest models it keeps and how it orders them; each
// ablation changes one thing of the pipeline's defaults (plan::PlanOptions{}), which the main
// variant follows. kPipeline: the pipeline's default ranking; kHedged, kCrossTestFit,
// kCrossTest (the paper's closed count): plan/ranking.h.
enum class Order { kPipeline, kHedged, kCrossTestFit, kCrossTest, kOwnEpsilon, kRandom };
enum class Toggle { kDefault, kOff, kOn };
struct VariantSpec {
  std::string name;
  std::string ablation;  // the --ablations token that enables it ("" for the main variant)
  Run run;
  int k;
  Order order;
  bool costly;  // a pipeline run of its own (or k = 5): only on the first --ablation-view-sets
  // k extended to PlanOptions::extend_k when the first k models fit poorly (PlanOptions).
  Toggle extend = Toggle::kDefault;
  // The grasps the scan check passes over taken after every clear one (ScanCheck::kDemote) or
  // lost (kDrop).
  Toggle demote = Toggle::kDefault;
  // Grasps planned on the scan's hull (PlanOptions::scan_grasps) when the best of the k models'
  // inlier shares is below scan_below (0: the default's threshold).
  Toggle scan = Toggle::kDefault;
  double scan_below = 0;
};
const plan::PlanOptions& Defaults() {
  static const plan::PlanOptions o;
  return o;
}
bool Extends(const VariantSpec& v) {
  return v.extend == Toggle::kOn || (v.extend == Toggle::kDefault && Defaults().extend_k > v.k);
}
// How many models an extension takes: the default's, or 5 for the ablation when it is off.
int ExtendTo() { return Defaults().extend_k > Defaults().k ? Defaults().extend_k : 5; }
bool UsesScanGrasps(const VariantSpec& v) {
  return v.scan == Toggle::kOn || (v.scan == Toggle::kDefault && Defaults().scan_grasps > 0);
}
double ScanBelow(const VariantSpec& v) {
  return v.scan_below > 0 ? v.scan_below : Defaults().scan_grasps_below_inlier;
}
// How many scan grasps a run plans: the default's, or 5 for the ablations when it is off.
int ScanGraspCount() { return Defaults().scan_grasps > 0 ? Defaults().scan_grasps : 5; }
bool Demotes(const VariantSpec& v) {
  return v.demote == Toggle::kOn ||
         (v.demote == Toggle::kDefault && Defaults().scan_check == plan::ScanCheck::kDemote);
}
// The main variant's name: the pipeline's defaults in words.
std::string DefaultName() {
  const plan::PlanOptions& o = Defaults();
  std::string name = o.ranking == plan::Ranking::kHedged         ? "hedged cross-test x fit"
                     : o.ranking == plan::Ranking::kCrossTestFit ? "cross-test x fit"
                                                                 : "cross-test";
  if (o.extend_k > o.k)
    name += ", k " + std::to_string(o.k) + " -> " + std::to_string(o.extend_k) + " on a poor fit";
  if (o.scan_check == plan::ScanCheck::kDemote) name += ", demoting";
  if (o.scan_grasps > 0) {
    std::ostringstream below;
    below << o.scan_grasps_below_inlier;
    name += ", scan grasps below an inlier share of " + below.str();
  }
  return name + " (default)";
}
const std::vector<VariantSpec>& Variants() {
  using T = Toggle;
  static const std::vector<VariantSpec> v = {
      {DefaultName(), "", kMain, 3, Order::kPipeline, false},
      {"hedged cross-test x fit", "hedged", kMain, 3, Order::kHedged, false},
      {"cross-test x fit", "fit", kMain, 3, Order::kCrossTestFit, false},
      {"cross-test", "crosstest", kMain, 3, Order::kCrossTest, false},
      {"own-epsilon", "own-epsilon", kMain, 3, Order::kOwnEpsilon, false},
      {"random", "random", kMain, 3, Order::kRandom, false},
      {"k=3 extended to 5 on a poor fit", "extend", kMain, 3, Order::kPipeline, false, T::kOn},
      {"scan check drops", "drop", kMain, 3, Order::kPipeline, false, T::kDefault, T::kOff},
      {Defaults().scan_grasps > 0 ? "no scan grasps" : "scan grasps on a poor fit",
       "scan-grasps",
       kMain,
       3,
       Order::kPipeline,
       false,
       T::kDefault,
       T::kDefault,
       Defaults().scan_grasps > 0 ? T::kOff : T::kOn},
      {"scan grasps below an inlier share of 0.25",
       "scan-grasps-0.25",
       kMain,
       3,
       Order::kPipeline,
       false,
       T::kDefault,
       T::kDefault,
       T::kOn,
       0.25},
      {"scan grasps always",
       "scan-grasps-always",
       kMain,
       3,
       Order::kPipeline,
       false,
       T::kDefault,
       T::kDefault,
       T::kOn,
       1e9},
      {"k=1", "k1", kMain, 1, Order::kPipeline, false, T::kOff},
      {"k=5", "k5", kMain, 5, Order::kPipeline, true, T::kOff},
      {"live cross-test", "live", kLive, 3, Order::kPipeline, true},
      {"exact database cap", "exact", kExact, 3, Order::kPipeline, true},
      {"Omega 0", "omega0", kOmega0, 3, Order::kPipeline, true},
      {"Omega pi/3", "omega-pi3", kOmegaPi3, 3, Order::kPipeline, true},
  };
  return v;
}

struct Tested {
  Eigen::Isometry3d palm_object = Eigen::Isometry3d::Identity();  // the carried palm pose
  TransferResult approach;  // static, after approach-to-contact
  bool static_ok = false;
  bool direct_ok = false;  // the static test at the returned (seated) pose, no approach
  double direct_epsilon = 0;
  bool carried_ok = false;  // the same at the carried pose (the paper's static test)
  double carried_epsilon = 0;
  bool dynamic_run = false;
  DynamicGraspResult dynamic;
  bool dynamic_ok = false;
  double dynamic_seconds = 0;
};

struct RunResult {
  bool ran = false;
  std::string error;  // the query failed (nothing seen): no candidates
  plan::PlanResult plan;
  std::map<int, Tested> tests;          // by index into plan.grasps
  std::vector<signed char> scan_state;  // per grasp: -1 not checked yet, 0 clear, 1 collides
};

struct Query {
  std::size_t model = 0;  // index into the evaluated models
  int view_set = 0;
  std::uint64_t seed = 0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // object (instance) frame -> world
  std::array<RunResult, kNumRuns> runs;
  std::vector<std::vector<int>> chosen;  // per variant: indices into its run's grasps
  double seconds = 0, test_seconds = 0;
};

struct Truth {
  std::int64_t model_id = 0;
  std::string name, class_name;
  std::shared_ptr<const plan::PreparedModel> prepared;
  std::size_t instance = 0;  // the true object's instance
  const GraspObject* object = nullptr;
  MeshStats stats;  // of the true object (instance) mesh
  std::unique_ptr<GraspSimulator> simulator;
  std::optional<MassProperties> mass;
  std::string mass_error;  // why the dynamic test cannot run on it
};

// The candidates of `spec` from its run: the first spec.k distinct neighbour models, in the
// variant's order, those whose hand would hold seen scan points dropped (checked lazily: the
// pipeline's step 8 on the grasps reached), the first `count`.
std::vector<int> Choose(const VariantSpec& spec,
                        RunResult& run,
                        std::uint64_t seed,
                        int count,
                        const HandModel& hand,
                        const plan::PlanOptions& options) {
  plan::PlanResult& plan = run.plan;
  std::vector<std::int64_t> models;  // stored models (the scan hull, id -1, apart)
  for (const plan::Neighbour& n : plan.neighbours)
    if (n.model_id >= 0 && std::find(models.begin(), models.end(), n.model_id) == models.end())
      models.push_back(n.model_id);
  // The best inlier share of the alignments to the first `first` models.
  auto best_inlier = [&](std::size_t first) {
    double best = 0;
    for (const plan::Neighbour& n : plan.neighbours)
      if (std::find(models.begin(), models.begin() + first, n.model_id) != models.begin() + first)
        best = std::max(best, n.inlier_fraction);
    return best;
  };
  int k = spec.k;
  if (Extends(spec) && static_cast<int>(models.size()) > k &&
      best_inlier(k) < Defaults().extend_below_inlier)
    k = ExtendTo();
  if (static_cast<int>(models.size()) > k) models.resize(k);
  // The scan hull's grasps when the variant takes them and its k models fit poorly.
  const bool hull = UsesScanGrasps(spec) && best_inlier(models.size()) < ScanBelow(spec);
  std::vector<int> idx;
  for (std::size_t i = 0; i < plan.grasps.size(); ++i) {
    const std::int64_t id = plan.neighbours[plan.grasps[i].neighbour].model_id;
    if (id < 0 ? hull : std::find(models.begin(), models.end(), id) != models.end())
      idx.push_back(static_cast<int>(i));
  }
  if (spec.order == Order::kOwnEpsilon)
    std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) {
      return plan.grasps[a].own_epsilon > plan.grasps[b].own_epsilon;
    });
  auto key = [&](int i) {
    const plan::RankedGrasp& g = plan.grasps[i];
    return plan::RankKey{g.crosstest_closed,
                         g.crosstest_tested,
                         plan.neighbours[g.neighbour].inlier_fraction,
                         g.mean_epsilon};
  };
  Order order = spec.order;
  if (order == Order::kPipeline)
    order = options.ranking == plan::Ranking::kHedged         ? Order::kHedged
            : options.ranking == plan::Ranking::kCrossTestFit ? Order::kCrossTestFit
                                                              : Order::kCrossTest;
  const bool demote = Demotes(spec);
  if (order == Order::kCrossTest || order == Order::kCrossTestFit) {
    const plan::Ranking r =
        order == Order::kCrossTest ? plan::Ranking::kCrossTest : plan::Ranking::kCrossTestFit;
    std::stable_sort(
        idx.begin(), idx.end(), [&](int a, int b) { return plan::RanksBefore(r, key(a), key(b)); });
  }
  if (spec.order == Order::kRandom) {
    std::mt19937_64 rng(MixSeed(seed ^ 0x52414E44ULL));
    std::shuffle(idx.begin(), idx.end(), rng);
  }
  run.scan_state.resize(plan.grasps.size(), -1);
  auto clear = [&](int i) {
    if (run.scan_state[i] < 0) {
      plan::CheckAgainstScan(hand, plan.scan_points, options, plan.grasps[i]);
      run.scan_state[i] = plan.grasps[i].collides_with_scan ? 1 : 0;
    }
    return run.scan_state[i] == 0;
  };
  std::vector<int> out;
  if (order == Order::kHedged) {
    // The hedge's order depends on which grasps the check drops, as in the pipeline's step 8.
    std::vector<plan::HedgeItem> items;
    for (int i : idx) items.push_back({key(i), plan.neighbours[plan.grasps[i].neighbour].model_id});
    std::vector<std::size_t> dropped;
    for (std::size_t j :
         plan::HedgedOrder(items, static_cast<std::size_t>(count), [&](std::size_t j) {
           if (clear(idx[j])) return true;
           dropped.push_back(j);
           return false;
         }))
      out.push_back(idx[j]);
    if (demote && static_cast<int>(out.size()) < count) {
      // Every clear grasp was taken: the dropped ones follow, hedged among themselves.
      std::vector<plan::HedgeItem> rest;
      for (std::size_t j : dropped) rest.push_back(items[j]);
      for (std::size_t j : plan::HedgedOrder(rest, static_cast<std::size_t>(count) - out.size()))
        out.push_back(idx[dropped[j]]);
    }
    return out;
  }
  std::vector<int> dropped;
  for (int i : idx) {
    if (static_cast<int>(out.size()) >= count) break;
    if (clear(i))
      out.push_back(i);
    else
      dropped.push_back(i);
  }
  for (int i : dropped)
    if (demote && static_cast<int>(out.size()) < count) out.push_back(i);
  return out;
}

// The dynamic test from where approach-to-contact closed (the hand touching the object).
void RunDynamic(const Truth& truth,
                const HandModel& hand,
                bool start_collides,
                const Eigen::Isometry3d& closing_pose,
                const Eigen::VectorXd& pregrasp_dofs,
                const DynamicGraspOptions& options,
                Tested& t) {
  t.dynamic_run = true;
  if (start_collides) {  // the approach found the hand in collision: nothing to close
    t.dynamic = {};
    t.dynamic.outcome = DynamicOutcome::kApproachFailed;
    t.dynamic.error = "the backed-off pre-grasp collides with the object";
    t.dynamic_ok = false;
    return;
  }
  const auto t0 = Clock::now();
  t.dynamic =
      RunDynamicGrasp(hand, *truth.object, *truth.mass, closing_pose, pregrasp_dofs, options);
  t.dynamic_seconds = Since(t0);
  t.dynamic_ok = t.dynamic.outcome == DynamicOutcome::kForceClosure ||
                 t.dynamic.outcome == DynamicOutcome::kWeak;
}

Tested TestOnTruth(const Truth& truth,
                   const HandModel& hand,
                   const plan::RankedGrasp& g,
                   const Eigen::Isometry3d& pose,
                   bool dynamic,
                   const DynamicGraspOptions& dynamic_options) {
  Tested t;
  const Eigen::Isometry3d palm = pose.inverse() * g.carried_palm_world;  // object frame
  t.palm_object = palm;
  t.approach = ApproachToContact(*truth.simulator, palm, g.pregrasp_dofs);
  t.static_ok =
      !t.approach.start_collides && t.approach.result.quality.state == ClosureState::kClosed;
  auto direct_test = [&](const Eigen::Isometry3d& palm_object, bool& ok, double& epsilon) {
    const TransferResult r = DirectTest(*truth.simulator, palm_object, g.pregrasp_dofs);
    ok = !r.start_collides && r.result.quality.state == ClosureState::kClosed;
    epsilon = ok ? r.result.quality.epsilon : 0;
  };
  direct_test(pose.inverse() * g.palm_world, t.direct_ok, t.direct_epsilon);
  if (g.seated)
    direct_test(palm, t.carried_ok, t.carried_epsilon);
  else
    std::tie(t.carried_ok, t.carried_epsilon) = std::pair(t.direct_ok, t.direct_epsilon);
  if (dynamic && truth.mass)
    RunDynamic(truth,
               hand,
               t.approach.start_collides,
               t.approach.closing_pose,
               g.pregrasp_dofs,
               dynamic_options,
               t);
  return t;
}

Json PoseJson(const Eigen::Isometry3d& p) {
  Json m = Json::array();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m.push_back(p.matrix()(r, c));
  return m;
}

Json DynamicJson(const Tested& t) {
  return {{"ok", t.dynamic_ok},
          {"outcome", std::string(DynamicOutcomeName(t.dynamic.outcome))},
          {"epsilon", t.dynamic.quality.epsilon},
          {"displacement_m", t.dynamic.displacement_m},
          {"max_depth_m", t.dynamic.max_depth_m},
          {"steps", t.dynamic.steps},
          {"seconds", t.dynamic_seconds},
          {"error", t.dynamic.error}};
}

Eigen::Isometry3d PoseFromJson(const Json& m) {
  if (!m.is_array() || m.size() != 16) ThrowInvalid("grasping JSON: a pose is not 16 numbers");
  Eigen::Matrix4d a;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) a(r, c) = m[4 * r + c].get<double>();
  Eigen::Isometry3d p;
  p.matrix() = a;
  return p;
}

Json RunJson(const RunResult& r) {
  Json j;
  if (!r.error.empty()) {
    j["error"] = r.error;
    return j;
  }
  const plan::PlanResult& p = r.plan;
  j["outcome"] = p.outcome;
  j["size_m"] = p.size_m;
  j["omega"] = std::string(SolidAngleName(p.omega));
  j["candidates"] = p.candidates;
  j["neighbours_extended"] = p.neighbours_extended;
  j["scan_grasps"] = p.scan_grasps;
  if (!p.scan_grasps_note.empty()) j["scan_grasps_note"] = p.scan_grasps_note;
  j["crosstest"] = std::string(plan::CrossTestSourceName(p.crosstest));
  j["plan_ms"] = p.times.total_ms;
  j["align_ms"] = p.times.align_ms;
  j["stage_ms"] = {{"segmentation", p.times.segmentation_ms},
                   {"query_cap", p.times.query_cap_ms},
                   {"search", p.times.search_ms},
                   {"prepare", p.times.prepare_ms},
                   {"align", p.times.align_ms},
                   {"scan_grasps", p.times.scan_grasps_ms},
                   {"transfer", p.times.transfer_ms},
                   {"crosstest", p.times.crosstest_ms},
                   {"scan_check", p.times.scan_check_ms}};
  for (const plan::Neighbour& n : p.neighbours)
    j["neighbours"].push_back({{"model_id", n.model_id},
                               {"name", n.name},
                               {"class", n.class_name},
                               {"scale", n.scale},
                               {"distance", n.distance},
                               {"residual_m", n.residual_m},
                               {"inlier_fraction", n.inlier_fraction}});
  for (const auto& [i, t] : r.tests) {
    const plan::RankedGrasp& g = p.grasps[i];
    const plan::Neighbour& n = p.neighbours[g.neighbour];
    Json c = {{"index", i},
              {"source_model_id", n.model_id},
              {"source_scale", n.scale},
              {"grasp_rank", g.grasp_rank},
              {"own_epsilon", g.own_epsilon},
              {"crosstest_closed", g.crosstest_closed},
              {"crosstest_tested", g.crosstest_tested},
              {"mean_epsilon", g.mean_epsilon},
              {"seated", g.seated},
              {"seat_travel_m", g.seat_travel_m},
              {"static",
               {{"ok", t.static_ok},
                {"start_collides", t.approach.start_collides},
                {"epsilon", t.static_ok ? t.approach.result.quality.epsilon : 0.0},
                {"travel_m", t.approach.travel_m}}},
              {"static_direct", {{"ok", t.direct_ok}, {"epsilon", t.direct_epsilon}}},
              {"static_carried", {{"ok", t.carried_ok}, {"epsilon", t.carried_epsilon}}},
              {"palm_object", PoseJson(t.palm_object)},
              {"closing_pose", PoseJson(t.approach.closing_pose)},
              {"pregrasp_dofs",
               std::vector<double>(g.pregrasp_dofs.data(),
                                   g.pregrasp_dofs.data() + g.pregrasp_dofs.size())}};
    if (t.dynamic_run) c["dynamic"] = DynamicJson(t);
    j["tested"].push_back(c);
  }
  return j;
}

// The records of every enabled variant from the queries' JSON (so a re-test of the JSON gives
// the same figures as the run): a variant over the view sets it ran on, and the main one also
// over the ablations' view sets, so they compare on the same scans.
std::vector<GraspingRecord> SummariseQueries(const Json& out) {
  const int view_sets = out.at("view_sets").get<int>();
  const int ablation_sets = out.at("ablation_view_sets").get<int>();
  const int count = out.at("candidates").get<int>();
  const std::string dynamic_mode = out.at("dynamic").get<std::string>();
  // Runs from before the fit ranking was the pipeline's default had the paper's as main.
  const std::string main_variant = out.value("main_variant", std::string("cross-test"));
  std::vector<GraspingRecord> records;
  auto summarise = [&](std::size_t v, const std::string& name, int sets) {
    const VariantSpec& spec = Variants()[v];
    for (const std::string analysis : {"static", "dynamic", "static-direct", "static-carried"}) {
      const bool dyn = analysis == "dynamic";
      // Runs from before grasps were seated on the scan hold no carried-pose test.
      if (analysis == "static-carried" && !out.value("seat_on_scan", false)) continue;
      if (dyn && !(dynamic_mode == "all" || (dynamic_mode == "main" && spec.name == main_variant)))
        continue;
      const std::string key = analysis == "static-direct"    ? "static_direct"
                              : analysis == "static-carried" ? "static_carried"
                                                             : analysis;
      std::vector<std::vector<int>> first(sets);  // [view set][model]: first success, 0 none
      for (const Json& q : out.at("queries")) {
        const int set = q.at("view_set").get<int>();
        if (set >= sets) continue;
        if (dyn && !q.at("dynamics").get<bool>()) continue;  // the paper's dynamic average, too
        int hit = 0;
        const Json* run = q.contains("runs") && q["runs"].contains(kRunNames[spec.run])
                              ? &q["runs"][kRunNames[spec.run]]
                              : nullptr;
        if (run && run->contains("tested") && q.contains("chosen") &&
            q["chosen"].contains(spec.name)) {
          std::map<int, const Json*> tested;
          for (const Json& t : (*run)["tested"]) tested[t.at("index").get<int>()] = &t;
          const auto chosen = q["chosen"][spec.name].get<std::vector<int>>();
          for (std::size_t c = 0; c < chosen.size() && !hit; ++c) {
            const Json& t = *tested.at(chosen[c]);
            if (t.contains(key) && t[key].at("ok").get<bool>()) hit = static_cast<int>(c) + 1;
          }
        }
        first[set].push_back(hit);
      }
      records.push_back(SummariseFirstSuccess(name, analysis, first, count));
    }
  };
  // A variant is summarised where the queries hold its choices: the run chose them (so a
  // run from before a variant existed, or with another main variant, is read as it ran).
  auto in_queries = [&](const std::string& name) {
    for (const Json& q : out.at("queries"))
      if (q.contains("chosen") && q["chosen"].contains(name)) return true;
    return false;
  };
  for (std::size_t v = 0; v < Variants().size(); ++v) {
    const VariantSpec& spec = Variants()[v];
    if (!in_queries(spec.name)) continue;
    const int sets = spec.costly ? std::min(ablation_sets, view_sets) : view_sets;
    if (sets == 0) continue;
    summarise(v, spec.name, sets);
    if (spec.name == main_variant && ablation_sets > 0 && ablation_sets < view_sets)
      summarise(
          v, spec.name + " (view sets 1-" + std::to_string(ablation_sets) + ")", ablation_sets);
  }
  return records;
}

// Summarises `out` into its records, prints the table, writes the JSON and the plot.
void WriteOutputs(Json& out, const fs::path& json_path, const fs::path& plot_path) {
  const std::vector<GraspingRecord> records = SummariseQueries(out);
  out["records"] = Json::array();
  for (const GraspingRecord& r : records) out["records"].push_back(RecordJson(r));
  std::cout << "variant                 analysis        ";
  for (int n = 1; n <= out["candidates"].get<int>(); ++n) std::cout << " n<=" << n << "          ";
  std::cout << "\n";
  for (const GraspingRecord& r : records) std::cout << FormatRecordRow(r) << "\n";
  std::ofstream file(json_path);
  file << out.dump(1) << "\n";
  file.close();
  if (!file) ThrowIo("cannot write " + json_path.string());
  WriteFigure3Png(plot_path,
                  records,
                  fs::path(out["release"].get<std::string>()).stem().string(),
                  out["models"].get<std::size_t>(),
                  out["view_sets"].get<int>(),
                  out.value("main_variant", std::string("cross-test")));
}

// The true objects: the first `max_models` models at their instance of `scale`.
std::vector<Truth> PrepareTruths(const plan::GraspRelease& release,
                                 plan::ModelCache& cache,
                                 int max_models,
                                 double scale,
                                 int jobs,
                                 bool quiet) {
  const double mu = release.summary().mu;
  const HandModel& hand = release.hand();
  std::vector<Truth> truths(
      std::min<std::size_t>(release.models().size(), static_cast<std::size_t>(max_models)));
  Progress progress("prepare models", truths.size(), quiet);
  ParallelFor(truths.size(), jobs, [&](std::size_t i) {
    const plan::ModelInfo& info = release.models()[i];
    Truth& t = truths[i];
    t.model_id = info.model_id;
    t.name = info.name;
    t.class_name = info.class_name;
    t.prepared = cache.Get(info.model_id);
    bool found = false;
    for (std::size_t k = 0; k < t.prepared->instances.size(); ++k)
      if (std::abs(t.prepared->instances[k].info.scale - scale) < 1e-9) {
        t.instance = k;
        found = true;
      }
    if (!found)
      ThrowInvalid("--scale " + std::to_string(scale) + ": model '" + info.name +
                   "' has no instance at that scale");
    t.object = &t.prepared->Object(t.instance);
    t.stats = ComputeMeshStats(t.object->mesh());
    AutoGraspOptions ag;
    ag.quality.mu = mu;
    t.simulator = std::make_unique<GraspSimulator>(hand, *t.object, ag);
    try {
      t.mass = ComputeMassProperties(t.object->mesh());
    } catch (const Error& e) {
      t.mass_error = e.what();
    }
    progress.Advance();
  });
  return truths;
}

// --retest-dynamic: the dynamic tests of an earlier run's JSON run again (the same candidates,
// from the same approach-to-contact poses), everything else kept; then summarised and written.
void RetestDynamic(const fs::path& from,
                   const plan::GraspRelease& release,
                   const std::vector<Truth>& truths,
                   const HandModel& hand,
                   const DynamicGraspOptions& dynamic_options,
                   int jobs,
                   bool quiet,
                   const fs::path& json_path,
                   const fs::path& plot_path) {
  std::ifstream in(from);
  if (!in) ThrowIo("cannot read " + from.string());
  Json out;
  try {
    out = Json::parse(in);
  } catch (const Json::exception& e) {
    ThrowInvalid(from.string() + ": not JSON (" + e.what() + ")");
  }
  if (out.value("release_id", std::string()) != release.summary().release_id)
    ThrowInvalid(from.string() + ": made on release " + out.value("release_id", std::string("?")) +
                 ", not on this one (" + release.summary().release_id + ")");
  std::map<std::int64_t, const Truth*> by_id;
  for (const Truth& t : truths) by_id[t.model_id] = &t;
  Json& queries = out.at("queries");
  const auto t0 = Clock::now();
  std::vector<double> seconds;
  std::mutex mutex;
  Progress progress("dynamic re-tests", queries.size(), quiet);
  ParallelFor(queries.size(), jobs, [&](std::size_t i) {
    Json& q = queries[i];
    const auto it = by_id.find(q.at("model_id").get<std::int64_t>());
    if (it == by_id.end())
      ThrowInvalid(from.string() + ": model " + q["model_id"].dump() +
                   " is not among the models prepared (give the run's --models)");
    const Truth& truth = *it->second;
    if (!truth.mass) return;
    for (auto& [name, run] : q["runs"].items()) {
      if (!run.contains("tested")) continue;
      for (Json& c : run["tested"]) {
        if (!c.contains("dynamic")) continue;
        const auto dofs = c.at("pregrasp_dofs").get<std::vector<double>>();
        Tested t;
        RunDynamic(
            truth,
            hand,
            c.at("static").at("start_collides").get<bool>(),
            PoseFromJson(c.at("closing_pose")),
            Eigen::Map<const Eigen::VectorXd>(dofs.data(), static_cast<Eigen::Index>(dofs.size())),
            dynamic_options,
            t);
        c["dynamic"] = DynamicJson(t);
        if (t.dynamic.steps > 0) {
          std::lock_guard lock(mutex);
          seconds.push_back(t.dynamic_seconds);
        }
      }
    }
    progress.Advance();
  });
  progress.Finish();
  out["times"]["dynamic_test_seconds_median"] = Median(seconds);
  out["dynamic_retest"] = {{"from", from.string()}, {"wall_seconds", Since(t0)}};
  out["dynamic_time_step_s"] = dynamic_options.time_step_s;
  WriteOutputs(out, json_path, plot_path);
}

}  // namespace

int RunGrasping(const std::vector<std::string>& argv) {
  const CliArgs args = ParseCliArgs(argv,
                                    {"--db",
                                     "--json",
                                     "--plot",
                                     "--models",
                                     "--names",
                                     "--view-sets",
                                     "--scale",
                                     "--candidates",
                                     "--ablations",
                                     "--dynamic",
                                     "--memory-mib",
                                     "--ablation-view-sets",
                                     "--retest-dynamic",
                                     "--dynamic-time-step",
                                     "--verify",
                                     "--hub-weight",
                                     "--jobs"},
                                    {"--quiet", "--keep-own-model"});
  const fs::path db_path = args.Required("--db");
  const fs::path json_path = args.Required("--json");
  const fs::path plot_path = args.Required("--plot");
  const int max_models =
      args.Has("--models") ? IntArg(*args.Get("--models"), "--models", 1, 1000000) : 1000000;
  const int view_sets =
      args.Has("--view-sets") ? IntArg(*args.Get("--view-sets"), "--view-sets", 1, 6) : 6;
  const int ablation_sets =
      args.Has("--ablation-view-sets")
          ? IntArg(*args.Get("--ablation-view-sets"), "--ablation-view-sets", 0, 6)
          : 2;
  const int count =
      args.Has("--candidates") ? IntArg(*args.Get("--candidates"), "--candidates", 1, 20) : 5;
  const int jobs = args.Has("--jobs") ? IntArg(*args.Get("--jobs"), "--jobs", 0, 4096) : 0;
  const int memory_mib = args.Has("--memory-mib")
                             ? IntArg(*args.Get("--memory-mib"), "--memory-mib", 64, 1 << 20)
                             : 8192;
  const bool quiet = args.Has("--quiet");
  const bool keep_own = args.Has("--keep-own-model");
  // Geometric verification of the bag search's top K in every query (align/verify.h); 0: off.
  const int verify_k =
      args.Has("--verify") ? IntArg(*args.Get("--verify"), "--verify", 0, 200) : 20;
  // The hub correction by the release's fit priors (plan/pipeline.h hub_weight); 0: off.
  double hub_weight = plan::PlanOptions{}.hub_weight;
  if (auto h = args.Get("--hub-weight")) {
    char* end = nullptr;
    hub_weight = std::strtod(h->c_str(), &end);
    if (h->empty() || *end != '\0' || !(hub_weight >= 0 && hub_weight <= 10))
      throw UsageError{"--hub-weight: expected a number in [0, 10], got '" + *h + "'"};
  }
  double scale = 1.0;
  if (auto s = args.Get("--scale")) {
    char* end = nullptr;
    scale = std::strtod(s->c_str(), &end);
    if (s->empty() || *end != '\0' || !(scale > 0))
      throw UsageError{"--scale: expected a positive number, got '" + *s + "'"};
  }
  double time_step = DynamicGraspOptions{}.time_step_s;
  if (auto s = args.Get("--dynamic-time-step")) {
    char* end = nullptr;
    time_step = std::strtod(s->c_str(), &end);
    if (s->empty() || *end != '\0' || !(time_step > 0) || time_step > 0.05)
      throw UsageError{"--dynamic-time-step: expected seconds in (0, 0.05], got '" + *s + "'"};
  }
  std::string dynamic_mode = args.Get("--dynamic").value_or("main");
  if (dynamic_mode != "main" && dynamic_mode != "all" && dynamic_mode != "none")
    throw UsageError{"--dynamic: expected main, all or none, got '" + dynamic_mode + "'"};
  std::vector<std::string> ablations;  // default: every variant's
  for (const VariantSpec& v : Variants())
    if (!v.ablation.empty()) ablations.push_back(v.ablation);
  if (auto list = args.Get("--ablations")) {
    const std::vector<std::string> known = ablations;
    std::string names;
    for (const std::string& k : known) names += (names.empty() ? "" : ",") + k;
    ablations.clear();
    if (*list != "none")
      for (const std::string& a : SplitString(*list, ',')) {
        if (std::find(known.begin(), known.end(), a) == known.end())
          throw UsageError{"--ablations: unknown '" + a + "' (known: " + names + ", or none)"};
        ablations.push_back(a);
      }
  }
  auto enabled = [&](const VariantSpec& v) {
    return v.ablation.empty() ||
           std::find(ablations.begin(), ablations.end(), v.ablation) != ablations.end();
  };
  std::array<bool, kNumRuns> run_wanted{};
  for (const VariantSpec& v : Variants())
    if (enabled(v)) run_wanted[v.run] = true;
  bool run_k5 = false, run_extend = false;  // the main run with 5 neighbours, or extended
  bool run_scan_grasps = false;             // every run plans scan grasps; the variants choose
  for (const VariantSpec& v : Variants())
    if (enabled(v)) {
      run_k5 |= v.k == 5;
      run_extend |= v.run == kMain && Extends(v);
      run_scan_grasps |= UsesScanGrasps(v);
    }
  std::vector<std::string> names;
  if (auto list = args.Get("--names")) {
    std::stringstream ss(*list);
    for (std::string n; std::getline(ss, n, ',');)
      if (!n.empty()) names.push_back(n);
    if (names.empty()) throw UsageError{"--names: no model name given"};
  }

  if (!fs::exists(db_path)) throw UsageError{"--db: no such file: " + db_path.string()};
  const auto t_start = Clock::now();
  const plan::GraspRelease release(plan::OpenReleaseFile(db_path));
  plan::ModelCache cache(release, static_cast<std::size_t>(memory_mib) << 20);
  const double mu = release.summary().mu;
  const HandModel& hand = release.hand();

  DynamicGraspOptions dynamic_options;
  dynamic_options.quality.mu = mu;
  dynamic_options.time_step_s = time_step;
  dynamic_options.Validate();
  std::vector<Truth> truths = PrepareTruths(release, cache, max_models, scale, jobs, quiet);
  if (auto from = args.Get("--retest-dynamic")) {
    RetestDynamic(*from, release, truths, hand, dynamic_options, jobs, quiet, json_path, plot_path);
    return 0;
  }

  for (const std::string& n : names)
    if (std::none_of(truths.begin(), truths.end(), [&](const Truth& t) { return t.name == n; }))
      throw UsageError{"--names: no model '" + n + "' among the models evaluated"};
  std::vector<Query> queries;
  std::size_t models_queried = 0;
  for (std::size_t m = 0; m < truths.size(); ++m) {
    if (!names.empty() && std::find(names.begin(), names.end(), truths[m].name) == names.end())
      continue;
    ++models_queried;
    for (int v = 0; v < view_sets; ++v) {
      Query q;
      q.model = m;
      q.view_set = v;
      q.seed = MixSeed((static_cast<std::uint64_t>(truths[m].model_id) << 8) ^
                       static_cast<std::uint64_t>(v) ^ 0x6752415350ULL);
      q.pose = RandomPose(q.seed);
      queries.push_back(std::move(q));
    }
  }

  std::atomic<int> failed_queries{0};
  {
    Progress progress("grasp queries", queries.size(), quiet);
    ParallelFor(queries.size(), jobs, [&](std::size_t qi) {
      Query& q = queries[qi];
      const Truth& truth = truths[q.model];
      const auto t0 = Clock::now();
      Mesh posed = truth.object->mesh();
      posed.Transform(Eigen::Affine3d(q.pose.matrix()));
      const EmbreeScene scene(cache.device(), posed);
      const Eigen::Vector3d centre_object =
          (q.view_set % 2 == 0 ? 1.0 : -1.0) * truth.stats.obb.axes.col(q.view_set / 2);
      const Eigen::Vector3d centre = q.pose.linear() * centre_object;
      const Eigen::Vector3d target = q.pose * truth.stats.sphere_center;
      std::map<SolidAngle, std::vector<plan::ScanImage>> scans;
      auto scan_of = [&](SolidAngle omega) -> const std::vector<plan::ScanImage>& {
        auto it = scans.find(omega);
        if (it != scans.end()) return it->second;
        std::vector<plan::ScanImage> images;
        for (DepthFrame& f :
             RenderRingScan(scene, target, truth.stats.sphere_radius_m, centre, omega, q.seed))
          images.push_back({std::move(f), {}, {}});
        return scans.emplace(omega, std::move(images)).first->second;
      };
      plan::PlanOptions base;
      base.top_n = 1000;
      base.scan_check = plan::ScanCheck::kSkip;  // checked lazily on the grasps chosen
      if (run_scan_grasps) {  // planned whatever the fit; each variant's Choose gates them
        base.scan_grasps = ScanGraspCount();
        base.scan_grasps_below_inlier = 1e9;
      }
      if (!keep_own) base.exclude_model_id = truth.model_id;
      if (verify_k > 0)
        base.verify->top_k = verify_k;
      else
        base.verify.reset();
      base.hub_weight = verify_k > 0 ? hub_weight : 0;
      for (int r = 0; r < kNumRuns; ++r) {
        if (!run_wanted[r] || (r != kMain && q.view_set >= ablation_sets)) continue;
        plan::PlanOptions o = base;
        SolidAngle omega = SolidAngle::kPi;
        o.k = r == kMain && run_k5 && q.view_set < ablation_sets ? 5 : 3;
        // The extend ablation draws on the main run's extension (the first 3 models' alignments
        // are the same either way).
        if (r == kMain && run_extend) o.extend_k = std::max(o.extend_k, ExtendTo());
        if (r == kLive) {
          o.crosstest = plan::CrossTestSource::kLive;
          o.live_approach = true;  // as the stored cross-tests and the tests on the truth
        }
        if (r == kOmega0) omega = SolidAngle::k0;
        if (r == kOmegaPi3) omega = SolidAngle::kPiOver3;
        if (r == kExact) {
          // The model's own database cap at pi around the lattice view nearest the centre.
          const plan::ModelInfo& info = release.models()[q.model];
          int best = 0;
          for (std::size_t v = 0; v < info.view_directions.size(); ++v)
            if (info.view_directions[v].normalized().dot(centre_object) >
                info.view_directions[best].normalized().dot(centre_object))
              best = static_cast<int>(v);
          const Bag cap = MakeCap(info.view_bags, best, Steradians(SolidAngle::kPi));
          for (const CapMatch& m : release.Index(SolidAngle::kPi)
                                       .Search(cap, 3, keep_own ? -1 : static_cast<int>(q.model)))
            o.neighbour_ids.push_back(release.models()[m.model].model_id);
        }
        RunResult& rr = q.runs[r];
        rr.ran = true;
        try {
          rr.plan = plan::QueryGrasps(release, cache, scan_of(omega), o);
        } catch (const Error& e) {
          if (e.kind() != ErrorKind::kInvalidInput) throw;
          rr.error = e.what();  // nothing seen: a failed query, not a failed run
          if (r == kMain) ++failed_queries;
        }
      }
      const auto t1 = Clock::now();
      for (std::size_t v = 0; v < Variants().size(); ++v) {
        const VariantSpec& spec = Variants()[v];
        q.chosen.emplace_back();
        if (!enabled(spec)) continue;
        RunResult& rr = q.runs[spec.run];
        if (!rr.error.empty()) continue;
        if (!spec.ablation.empty() && spec.costly && q.view_set >= ablation_sets) continue;
        q.chosen.back() = Choose(spec, rr, q.seed, count, hand, base);
        const bool dynamic = dynamic_mode == "all" || (dynamic_mode == "main" && v == 0);
        for (int i : q.chosen.back()) {
          auto it = rr.tests.find(i);
          if (it != rr.tests.end() && (it->second.dynamic_run || !dynamic || !truth.mass)) continue;
          rr.tests[i] =
              TestOnTruth(truth, hand, rr.plan.grasps[i], q.pose, dynamic, dynamic_options);
        }
      }
      q.test_seconds = Since(t1);
      q.seconds = Since(t0);
      progress.Advance();
    });
  }

  // JSON.
  Json out;
  out["release"] = db_path.string();
  out["release_id"] = release.summary().release_id;
  out["mu"] = mu;
  out["scale"] = scale;
  out["models"] = models_queried;
  out["view_sets"] = view_sets;
  out["candidates"] = count;
  out["own_model"] = keep_own ? "kept" : "left out";
  out["verify_top_k"] = verify_k;
  out["hub_weight"] = verify_k > 0 ? hub_weight : 0;
  out["release_fit_priors"] = release.Priors(SolidAngle::kPi) != nullptr;
  out["sensor_model"] = std::string(SensorModelName(kScanSensorModel));
  out["main_variant"] = Variants()[0].name;
  out["dynamic"] = dynamic_mode;
  out["dynamic_time_step_s"] = dynamic_options.time_step_s;
  out["ablations"] = ablations;
  out["failed_queries"] = failed_queries.load();
  int no_mass = 0;
  for (const Truth& t : truths) no_mass += !t.mass;
  out["models_without_dynamics"] = no_mass;
  out["jobs"] = jobs;
  out["wall_seconds"] = Since(t_start);
  std::vector<double> plan_ms, query_s, test_s, dyn_s;
  int same_class = 0, classified = 0;
  for (const Query& q : queries) {
    query_s.push_back(q.seconds);
    test_s.push_back(q.test_seconds);
    const RunResult& m = q.runs[kMain];
    if (m.error.empty()) {
      plan_ms.push_back(m.plan.times.total_ms);
      const std::string& cls = truths[q.model].class_name;
      if (!cls.empty() && !m.plan.neighbours.empty()) {
        ++classified;
        same_class += m.plan.neighbours[0].class_name == cls;
      }
      for (const auto& [i, t] : m.tests)
        if (t.dynamic_run && t.dynamic.steps > 0) dyn_s.push_back(t.dynamic_seconds);
    }
  }
  out["times"] = {{"query_seconds_median", Median(query_s)},
                  {"query_seconds_mean", Mean(query_s)},
                  {"test_seconds_median", Median(test_s)},
                  {"main_plan_ms_median", Median(plan_ms)},
                  {"dynamic_test_seconds_median", Median(dyn_s)}};
  out["nearest_same_class"] = classified ? static_cast<double>(same_class) / classified : -1.0;
  out["classified_queries"] = classified;
  out["ablation_view_sets"] = ablation_sets;
  out["seat_on_scan"] = plan::PlanOptions{}.seat_on_scan;
  for (const Query& q : queries) {
    Json j = {{"model_id", truths[q.model].model_id},
              {"name", truths[q.model].name},
              {"class", truths[q.model].class_name},
              {"view_set", q.view_set},
              {"seed", q.seed},
              {"pose", PoseJson(q.pose)},
              {"seconds", q.seconds},
              {"test_seconds", q.test_seconds},
              {"dynamics", truths[q.model].mass.has_value()}};
    for (int r = 0; r < kNumRuns; ++r)
      if (q.runs[r].ran) j["runs"][kRunNames[r]] = RunJson(q.runs[r]);
    for (std::size_t v = 0; v < Variants().size(); ++v)
      if (enabled(Variants()[v])) j["chosen"][Variants()[v].name] = q.chosen[v];
    out["queries"].push_back(j);
  }
  WriteOutputs(out, json_path, plot_path);
  if (!quiet)
    std::cerr << "grasping: " << queries.size() << " queries in " << Since(t_start) << " s ("
              << failed_queries.load() << " saw nothing), " << json_path.string() << ", "
              << plot_path.string() << "\n";
  return 0;
}

}  // namespace capgrasp::eval_cli
