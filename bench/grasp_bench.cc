// One static grasp analysis on the YCB mug (025_mug, 16,378 triangles) with the Barrett hand,
// and the collision queries it is made of.
//
// StaticAnalysis/exact: pre-grasp -> collision check -> closing every finger (conservative
// advancement, breakaway) -> contacts -> exact Ferrari-Canny epsilon (qhull). The pre-grasps
// are the 15 the planner keeps for the mug (seed 1), cycled; contacts_per_grasp and
// steps_per_grasp say how much work each was. StaticAnalysis/closing is the same without the
// epsilon, StaticAnalysis/screened adds the planner's cheap epsilon upper bound instead of
// qhull: the qhull hull of 6-D wrenches dominates the exact variant.
// Collision rows: one distal link (9 boxes) moved 5 mm off the mug's surface: exact distance
// (BVH), the BVH lower bound used for far links, the overlap test, and the brute-force
// baseline (every triangle, no BVH) in the same run.
//
// Needs ../shared/data (or $CAPGRASP_SHARED_DATA); skips with a message when it is absent.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "capgrasp/geometry/load.h"
#include "capgrasp/grasp/autograsp.h"
#include "capgrasp/grasp/collision.h"
#include "capgrasp/grasp/planner.h"
#include "capgrasp/hand/hand_model.h"

namespace {

constexpr const char* kMugPath = "ycb/025_mug/model.obj";

std::filesystem::path SharedData() {
  if (const char* env = std::getenv("CAPGRASP_SHARED_DATA"); env && *env) return env;
  return CAPGRASP_DEFAULT_SHARED_DATA;
}

struct Setup {
  std::optional<capgrasp::HandModel> hand;
  std::optional<capgrasp::GraspObject> mug;
  std::vector<capgrasp::PlannedGrasp> pregrasps;
  std::vector<capgrasp::Primitive> distal;  // a distal link's boxes near the surface
  std::string skip;
};

const Setup& Get() {
  static const Setup setup = [] {
    Setup s;
    const std::filesystem::path path = SharedData() / kMugPath;
    if (!std::filesystem::exists(path)) {
      s.skip = "shared data not found: " + path.string() + " (set CAPGRASP_SHARED_DATA)";
      return s;
    }
    s.hand.emplace(capgrasp::LoadHand("barrett"));
    s.mug.emplace(capgrasp::LoadMesh(path));
    capgrasp::PlannerOptions options;
    s.pregrasps = capgrasp::PlanGrasps(*s.hand, *s.mug, options).grasps;
    // The best grasp's first touching distal link at its final pose, moved 5 mm away from
    // the surface along its contact's normal.
    const auto& best = s.pregrasps.front();
    const auto poses = s.hand->LinkPosesFromJoints(best.result.final_joints);
    for (const auto& c : best.result.contacts) {
      if (!s.hand->links()[c.link].name.ends_with("_distal")) continue;
      const Eigen::Isometry3d away(Eigen::Translation3d(-0.005 * c.contact.normal));
      for (const auto& shape : s.hand->links()[c.link].collision)
        s.distal.push_back(capgrasp::Primitive::FromShape(
            shape, away * best.palm_pose * poses[c.link] * shape.pose));
      break;
    }
    if (s.distal.empty()) s.skip = "the best grasp has no distal contact";
    return s;
  }();
  return setup;
}

void StaticAnalysis(benchmark::State& state, bool exact, bool screen) {
  const Setup& s = Get();
  if (!s.skip.empty()) {
    state.SkipWithError(s.skip.c_str());
    return;
  }
  capgrasp::AutoGraspOptions options;
  options.evaluate_quality = exact;
  const capgrasp::GraspSimulator sim(*s.hand, *s.mug, options);
  std::size_t i = 0;
  double contacts = 0, steps = 0, closed = 0;
  for (auto _ : state) {
    const auto& g = s.pregrasps[i++ % s.pregrasps.size()];
    capgrasp::AutoGraspResult r = sim.Run(g.palm_pose, g.pregrasp_dofs);
    if (screen) {
      std::vector<capgrasp::GraspContact> c;
      for (const auto& hc : r.contacts) c.push_back(hc.contact);
      const double bound = capgrasp::EpsilonUpperBound(capgrasp::ContactWrenches(
          c, s.mug->center_of_mass(), s.mug->torque_radius(), options.quality));
      benchmark::DoNotOptimize(bound);
    }
    contacts += static_cast<double>(r.contacts.size());
    steps += r.steps;
    closed += r.quality.state == capgrasp::ClosureState::kClosed;
    benchmark::DoNotOptimize(r);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["contacts_per_grasp"] = contacts / n;
  state.counters["steps_per_grasp"] = steps / n;
  if (exact) state.counters["closed_share"] = closed / n;
  state.counters["triangles"] = static_cast<double>(s.mug->collider().num_triangles());
}

void CollisionQuery(benchmark::State& state, int kind) {
  const Setup& s = Get();
  if (!s.skip.empty()) {
    state.SkipWithError(s.skip.c_str());
    return;
  }
  const capgrasp::MeshCollider& collider = s.mug->collider();
  const capgrasp::Mesh& mesh = s.mug->mesh();
  double distance = 0;
  for (auto _ : state) {
    switch (kind) {
      case 0:
        distance = collider.Closest(s.distal).distance;
        break;
      case 1:
        distance = collider.LowerBound(s.distal);
        break;
      case 2:
        distance = collider.Collides(s.distal) ? 0.0 : 1.0;
        break;
      default: {
        distance = std::numeric_limits<double>::infinity();
        for (const auto& p : s.distal)
          for (const auto& tri : mesh.triangles)
            distance = std::min(distance, capgrasp::PrimitiveTriangleDistance(
                                              p, mesh.vertices[tri(0)].cast<double>(),
                                              mesh.vertices[tri(1)].cast<double>(),
                                              mesh.vertices[tri(2)].cast<double>())
                                              .distance);
      }
    }
    benchmark::DoNotOptimize(distance);
  }
  state.counters["distance_mm"] = distance * 1000.0;
  state.counters["boxes"] = static_cast<double>(s.distal.size());
}

BENCHMARK_CAPTURE(StaticAnalysis, exact, true, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(StaticAnalysis, closing, false, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(StaticAnalysis, screened, false, true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(CollisionQuery, exact_distance, 0)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(CollisionQuery, lower_bound, 1)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(CollisionQuery, overlap_test, 2)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(CollisionQuery, brute_force_baseline, 3)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
