// The grasp planner over a whole dataset (default: the 78 YCB objects at real size, scale 1,
// one thread, the Barrett, mu 0.5, seed 1): per object the force-closure grasps found (up to
// 15), their epsilons and the planning time (wall and this thread's CPU time: the machine is
// shared). Prints a table and writes JSON.
//
//   capgrasp_grasp_planner_bench [--manifest FILE] [--out FILE.json] [--limit N]
//                                [--grasps N] [--trials N] [--enough-candidates N]
//                                [--hand NAME] [--seed N]
//
// Summary: share of objects with >= 5 force-closure grasps (target >= 95%), median epsilon of
// the stored grasps, planning time per object (median, max; target <= 10 s for a 16k-triangle
// mesh, e.g. 025_mug). Not a Google Benchmark: one whole run is the measurement.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "capgrasp/geometry/load.h"
#include "capgrasp/grasp/autograsp.h"
#include "capgrasp/grasp/expanding_polytope.h"
#include "capgrasp/grasp/planner.h"
#include "capgrasp/hand/hand_model.h"
#include "capgrasp/util/strings.h"

namespace {

std::filesystem::path SharedData() {
  if (const char* env = std::getenv("CAPGRASP_SHARED_DATA"); env && *env) return env;
  return CAPGRASP_DEFAULT_SHARED_DATA;
}

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Row {
  std::string name;
  std::size_t triangles = 0;
  int grasps = 0;
  double best_epsilon = 0, median_epsilon = 0;
  int polytope_fallbacks = 0;    // stored grasps the expanding polytope left to qhull
  double polytope_max_diff = 0;  // largest |its epsilon - qhull's| over the others
  double wall_s = 0, cpu_s = 0;
  int trials = 0, candidates = 0, evaluations = 0;
  std::vector<double> epsilons;
};

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path manifest = SharedData() / "ycb/manifest.csv";
  std::string out_path = "grasp_planner_bench.json";
  std::string hand_name = "barrett";
  int limit = 0;
  capgrasp::PlannerOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--manifest")
      manifest = value();
    else if (a == "--out")
      out_path = value();
    else if (a == "--limit")
      limit = std::stoi(value());
    else if (a == "--grasps")
      options.max_grasps = std::stoi(value());
    else if (a == "--trials")
      options.max_trials = std::stoi(value());
    else if (a == "--enough-candidates")
      options.enough_candidates = std::stoi(value());
    else if (a == "--hand")
      hand_name = value();
    else if (a == "--seed")
      options.seed = std::stoull(value());
    else {
      std::cerr << "unknown argument " << a << "\n";
      return 2;
    }
  }
  if (!std::filesystem::exists(manifest)) {
    std::cerr << "skipped: " << manifest << " not found (set CAPGRASP_SHARED_DATA)\n";
    return 0;
  }
  const capgrasp::HandModel hand = capgrasp::LoadHand(hand_name);
  options.autograsp.quality.mu = hand.friction().mu;

  // manifest: name,mesh,units[,...] with a header line; meshes relative to its directory.
  std::ifstream in(manifest);
  std::string line;
  std::getline(in, line);
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<std::string> cols;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
    if (cols.size() < 3) continue;
    if (limit > 0 && static_cast<int>(rows.size()) >= limit) break;
    Row row;
    row.name = cols[0];
    capgrasp::MeshLoadOptions load;
    load.units = capgrasp::ParseLengthUnit(cols[2]);
    const capgrasp::Mesh mesh = capgrasp::LoadMesh(manifest.parent_path() / cols[1], load);
    row.triangles = mesh.num_triangles();
    const capgrasp::GraspObject object(mesh);
    const auto wall0 = std::chrono::steady_clock::now();
    const double cpu0 = ThreadCpuSeconds();
    const capgrasp::PlanResult plan = capgrasp::PlanGrasps(hand, object, options);
    row.cpu_s = ThreadCpuSeconds() - cpu0;
    row.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    row.grasps = static_cast<int>(plan.grasps.size());
    for (const auto& g : plan.grasps) {
      row.epsilons.push_back(g.result.quality.epsilon);
      // The stored epsilon is qhull's; the static analysis's expanding polytope must agree.
      std::vector<capgrasp::GraspContact> contacts;
      for (const auto& hc : g.result.contacts) contacts.push_back(hc.contact);
      const auto fast = capgrasp::ExpandingPolytopeEpsilon(capgrasp::ContactWrenches(
          contacts, object.center_of_mass(), object.torque_radius(), options.autograsp.quality));
      if (fast.status != capgrasp::ExpandingPolytopeResult::Status::kClosed)
        ++row.polytope_fallbacks;
      else
        row.polytope_max_diff =
            std::max(row.polytope_max_diff, std::abs(fast.epsilon - g.result.quality.epsilon));
    }
    row.best_epsilon = row.epsilons.empty() ? 0 : row.epsilons.front();
    row.median_epsilon = Median(row.epsilons);
    row.trials = plan.trials;
    row.candidates = plan.candidates;
    row.evaluations = plan.evaluations;
    std::printf(
        "%-28s %7zu tris  %2d grasps  eps best %.4f median %.4f  cpu %6.2f s  wall %6.2f s\n",
        row.name.c_str(),
        row.triangles,
        row.grasps,
        row.best_epsilon,
        row.median_epsilon,
        row.cpu_s,
        row.wall_s);
    std::fflush(stdout);
    rows.push_back(std::move(row));
  }

  int with5 = 0, fallbacks = 0;
  double max_diff = 0;
  std::vector<double> all_eps, cpu, wall;
  nlohmann::json objects = nlohmann::json::array();
  for (const auto& r : rows) {
    with5 += r.grasps >= 5;
    fallbacks += r.polytope_fallbacks;
    max_diff = std::max(max_diff, r.polytope_max_diff);
    all_eps.insert(all_eps.end(), r.epsilons.begin(), r.epsilons.end());
    cpu.push_back(r.cpu_s);
    wall.push_back(r.wall_s);
    objects.push_back({{"name", r.name},
                       {"triangles", r.triangles},
                       {"grasps", r.grasps},
                       {"epsilons", r.epsilons},
                       {"cpu_s", r.cpu_s},
                       {"wall_s", r.wall_s},
                       {"trials", r.trials},
                       {"candidates", r.candidates},
                       {"evaluations", r.evaluations}});
  }
  const double share = rows.empty() ? 0 : static_cast<double>(with5) / rows.size();
  nlohmann::json summary = {
      {"objects", rows.size()},
      {"with_at_least_5", with5},
      {"share_with_at_least_5", share},
      {"stored_grasps", all_eps.size()},
      {"median_epsilon", Median(all_eps)},
      {"expanding_polytope_fallbacks", fallbacks},
      {"expanding_polytope_max_epsilon_difference", max_diff},
      {"cpu_s_median", Median(cpu)},
      {"cpu_s_max", cpu.empty() ? 0 : *std::max_element(cpu.begin(), cpu.end())},
      {"wall_s_median", Median(wall)},
      {"wall_s_max", wall.empty() ? 0 : *std::max_element(wall.begin(), wall.end())},
      {"hand", hand_name},
      {"mu", options.autograsp.quality.mu},
      {"seed", options.seed},
      {"max_grasps", options.max_grasps},
      {"max_trials", options.max_trials},
      {"enough_candidates", options.enough_candidates}};
  std::printf(
      "\nobjects %zu, >= 5 force-closure grasps: %d (%.1f%%), stored grasps %zu, median "
      "epsilon %.4f\nplanning time per object, one thread: CPU median %.2f s, max %.2f s;"
      " wall median %.2f s, max %.2f s\n",
      rows.size(),
      with5,
      100 * share,
      all_eps.size(),
      Median(all_eps),
      Median(cpu),
      summary["cpu_s_max"].get<double>(),
      Median(wall),
      summary["wall_s_max"].get<double>());
  std::ofstream(out_path) << nlohmann::json{{"summary", summary}, {"objects", objects}}.dump(1)
                          << "\n";
  std::printf(
      "expanding polytope on the stored grasps: largest epsilon difference from qhull "
      "%.3g, %d left to qhull\n",
      max_diff,
      fallbacks);
  std::printf("wrote %s\n", out_path.c_str());
  return 0;
}
