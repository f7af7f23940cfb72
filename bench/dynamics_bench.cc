// Static against dynamic grasp analysis over the stored grasps of a release (default: every
// model, one thread): each stored grasp's pre-grasp is run again through the static test
// (autograsp.h) and through the dynamic one (dynamics/dynamic_grasp.h), at the release's mu
// and the model's mass (else density 1000 kg/m^3). The stored grasps all closed statically
// when planned, so a second set fills the other row of the confusion matrix: every stored
// pre-grasp with the palm shifted sideways by --shift-mm (default 10) along the palm's y axis
// (across the thumb-to-fingers line), the object then off centre in the hand.
//
//   capgrasp_dynamics_bench --db RELEASE.db [--out FILE.json] [--limit N] [--shift-mm D]
//                           [--per-model N] [--sample-seed S] [--no-shifted] [--skip-models N]
//                           [--set NAME=VALUE]...
//
// --per-model N: each model's first N grasps by rank, or with --sample-seed S a sample of N
// drawn with that seed (std::mt19937_64 seeded with S and the model id).
//
// Prints per set the share closing statically and dynamically (force closure or weak), the
// confusion matrix, the dynamic outcomes, and the median CPU time (this thread's clock) per
// dynamic test (target <= 0.3 s); lists the grasps static analysis rejects that close
// dynamically. Not a Google Benchmark: one whole run is the measurement.
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "capgrasp/dynamics/dynamic_grasp.h"
#include "capgrasp/grasp/autograsp.h"
#include "capgrasp/grasp/grasp_json.h"
#include "capgrasp/hand/hand_model.h"
#include "capgrasp/store/grasps_store.h"
#include "capgrasp/store/release_store.h"

namespace {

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

bool DynamicCloses(capgrasp::DynamicOutcome o) {
  return o == capgrasp::DynamicOutcome::kForceClosure || o == capgrasp::DynamicOutcome::kWeak;
}

struct Tally {
  int n = 0;
  int matrix[2][2] = {{0, 0}, {0, 0}};  // [static closed][dynamic closed]
  std::map<std::string, int> outcomes;
  std::vector<double> cpu;
  std::vector<double> static_eps, dynamic_eps;  // both closed

  void Add(bool s, const capgrasp::DynamicGraspResult& d, double seconds, double s_eps) {
    ++n;
    const bool dc = DynamicCloses(d.outcome);
    ++matrix[s][dc];
    ++outcomes[std::string(capgrasp::DynamicOutcomeName(d.outcome))];
    cpu.push_back(seconds);
    if (s && dc) {
      static_eps.push_back(s_eps);
      dynamic_eps.push_back(d.quality.epsilon);
    }
  }
  nlohmann::ordered_json Json() const {
    nlohmann::ordered_json j;
    j["grasps"] = n;
    j["static_closed_share"] = n ? double(matrix[1][0] + matrix[1][1]) / n : 0.0;
    j["dynamic_closed_share"] = n ? double(matrix[0][1] + matrix[1][1]) / n : 0.0;
    j["static_closed_dynamic_closed"] = matrix[1][1];
    j["static_closed_dynamic_not"] = matrix[1][0];
    j["static_not_dynamic_closed"] = matrix[0][1];
    j["static_not_dynamic_not"] = matrix[0][0];
    j["outcomes"] = outcomes;
    j["median_cpu_s"] = Median(cpu);
    j["p90_cpu_s"] = [&] {
      std::vector<double> v = cpu;
      std::sort(v.begin(), v.end());
      return v.empty() ? 0.0 : v[std::min(v.size() - 1, v.size() * 9 / 10)];
    }();
    j["median_static_epsilon_both_closed"] = Median(static_eps);
    j["median_dynamic_epsilon_both_closed"] = Median(dynamic_eps);
    return j;
  }
  void Print(const std::string& name) const {
    std::printf("\n%s: %d grasps\n", name.c_str(), n);
    std::printf("  closing statically %.3f, dynamically %.3f\n",
                n ? double(matrix[1][0] + matrix[1][1]) / n : 0.0,
                n ? double(matrix[0][1] + matrix[1][1]) / n : 0.0);
    std::printf("  confusion        dynamic closed  dynamic not\n");
    std::printf("  static closed    %14d  %11d\n", matrix[1][1], matrix[1][0]);
    std::printf("  static not       %14d  %11d\n", matrix[0][1], matrix[0][0]);
    std::printf("  outcomes:");
    for (const auto& [k, v] : outcomes) std::printf(" %s %d", k.c_str(), v);
    std::printf("\n  CPU per dynamic test: median %.3f s\n", Median(cpu));
    std::printf("  median epsilon where both close: static %.4f, dynamic %.4f\n",
                Median(static_eps),
                Median(dynamic_eps));
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::string db_path, out_path = "dynamics_bench.json";
  int limit = 0, per_model = 0, skip_models = 0;
  std::optional<std::uint64_t> sample_seed;
  bool shifted_set = true;
  std::string only_model;  // --model NAME: that model only
  int only_rank = -1;      // --rank N: that grasp only
  double shift_mm = 10.0;
  std::vector<std::pair<std::string, double>> overrides;
  double density_override = 0;  // > 0: density instead of the release's mass
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--db") {
      db_path = value();
    } else if (a == "--out") {
      out_path = value();
    } else if (a == "--limit") {
      limit = std::stoi(value());
    } else if (a == "--per-model") {
      per_model = std::stoi(value());
    } else if (a == "--model") {
      only_model = value();
    } else if (a == "--rank") {
      only_rank = std::stoi(value());
    } else if (a == "--skip-models") {
      skip_models = std::stoi(value());
    } else if (a == "--no-shifted") {
      shifted_set = false;
    } else if (a == "--sample-seed") {
      sample_seed = std::stoull(value());
    } else if (a == "--shift-mm") {
      shift_mm = std::stod(value());
    } else if (a == "--set") {
      // A dynamic option for sensitivity runs: name=value (see the list below).
      const std::string kv = value();
      const auto eq = kv.find('=');
      if (eq == std::string::npos) {
        std::cerr << "--set: expected name=value, got '" << kv << "'\n";
        return 2;
      }
      overrides.emplace_back(kv.substr(0, eq), std::stod(kv.substr(eq + 1)));
    } else {
      std::cerr
          << "usage: capgrasp_dynamics_bench --db RELEASE.db [--out FILE.json] [--limit N]"
             " [--shift-mm D] [--per-model N] [--sample-seed S] [--no-shifted] [--skip-models N]"
             " [--set NAME=VALUE]...\n";
      return 2;
    }
  }
  if (db_path.empty()) {
    std::cerr << "capgrasp_dynamics_bench: --db RELEASE.db is required (build one with "
                 "capgrasp-build --stages ingest,grasps)\n";
    return 2;
  }
  try {
    auto store = capgrasp::store::ReleaseStore::OpenReadOnly(db_path);
    double mu = 0.5;
    std::string hand_name = "barrett";
    if (auto p = store.ParametersJson()) {
      const auto j = nlohmann::json::parse(*p);
      if (j.contains("grasps")) {
        mu = j["grasps"].value("mu", mu);
        hand_name = j["grasps"].value("hand", hand_name);
      }
    }
    const capgrasp::HandModel hand = capgrasp::LoadHand(hand_name);
    capgrasp::AutoGraspOptions static_options;
    static_options.quality.mu = mu;
    capgrasp::DynamicGraspOptions dynamic_options;
    dynamic_options.quality.mu = mu;
    for (const auto& [name, v] : overrides) {
      auto& o = dynamic_options;
      if (name == "time_step_s")
        o.time_step_s = v;
      else if (name == "closing_speed_rad_s")
        o.closing_speed_rad_s = v;
      else if (name == "contact_speed_factor")
        o.contact_speed_factor = v;
      else if (name == "max_correcting_speed_m_s")
        o.max_correcting_speed_m_s = v;
      else if (name == "contact_erp")
        o.contact_erp = v;
      else if (name == "contact_cfm")
        o.contact_cfm = v;
      else if (name == "core_margin_m")
        o.core_margin_m = v;
      else if (name == "contact_skin_m")
        o.contact_skin_m = v;
      else if (name == "max_contacts_per_primitive")
        o.max_contacts_per_primitive = static_cast<int>(v);
      else if (name == "friction_solves")
        o.friction_solves = static_cast<int>(v);
      else if (name == "friction_tolerance")
        o.friction_tolerance = v;
      else if (name == "close_time_s")
        o.close_time_s = v;
      else if (name == "joint_damping_nm_s")
        o.joint_damping_nm_s = v;
      else if (name == "density_kg_m3")
        density_override = v;
      else if (name == "mu")
        o.quality.mu = v;
      else if (name == "quickstep")
        o.solver = v != 0 ? capgrasp::DynamicSolver::kQuickStep : capgrasp::DynamicSolver::kExact;
      else {
        std::cerr << "--set: unknown option '" << name << "'\n";
        return 2;
      }
    }
    dynamic_options.Validate();
    Tally stored, shifted;
    nlohmann::ordered_json rescued = nlohmann::ordered_json::array();
    nlohmann::ordered_json rows = nlohmann::ordered_json::array();
    int models = 0, skipped = 0;
    // Written after every model, so a run cut short keeps what it measured.
    auto write = [&] {
      nlohmann::ordered_json out;
      out["db"] = db_path;
      out["hand"] = hand_name;
      out["mu"] = mu;
      out["shift_mm"] = shift_mm;
      out["models"] = models;
      out["stored"] = stored.Json();
      out["shifted"] = shifted.Json();
      out["static_rejects_dynamic_closes"] = rescued;
      out["rows"] = rows;
      std::ofstream(out_path) << out.dump(1) << "\n";
    };
    for (const auto& model : store.Models()) {
      if (limit > 0 && models >= limit) break;
      if (!only_model.empty() && model.name != only_model) continue;
      auto grasps = capgrasp::store::LoadModelGrasps(store.db(), model.model_id);
      if (only_rank >= 0) std::erase_if(grasps, [&](const auto& g) { return g.rank != only_rank; });
      if (grasps.empty()) continue;
      if (skipped < skip_models) {
        ++skipped;
        continue;
      }
      if (sample_seed && per_model > 0) {
        std::mt19937_64 rng(*sample_seed * 1000003ULL + static_cast<std::uint64_t>(model.model_id));
        std::shuffle(grasps.begin(), grasps.end(), rng);
      }
      ++models;
      const capgrasp::Mesh base = store.LoadMesh(model.model_id);
      std::map<std::int64_t, double> scale_of;
      for (const auto& inst : store.Instances(model.model_id))
        scale_of[inst.instance_id] = inst.scale;
      int done = 0;
      for (const auto& g : grasps) {
        if (per_model > 0 && done >= per_model) break;
        ++done;
        capgrasp::Mesh mesh = base;
        const double scale = scale_of.count(g.instance_id) ? scale_of[g.instance_id] : 1.0;
        if (scale != 1.0) mesh.Scale(scale);
        const capgrasp::GraspObject object(mesh);
        capgrasp::MassOptions mass_options;
        if (model.mass_kg && scale == 1.0) mass_options.mass_kg = model.mass_kg;
        if (density_override > 0) {
          mass_options.mass_kg.reset();
          mass_options.density_kg_m3 = density_override;
        }
        const capgrasp::MassProperties mass = capgrasp::ComputeMassProperties(mesh, mass_options);
        const capgrasp::GraspSimulator sim(hand, object, static_options);
        for (int variant = 0; variant < (shifted_set ? 2 : 1); ++variant) {
          Eigen::Isometry3d palm = g.grasp.palm_pose;
          if (variant == 1)
            palm.translation() += palm.linear() * Eigen::Vector3d(0, shift_mm * 1e-3, 0);
          const capgrasp::AutoGraspResult s = sim.Run(palm, g.grasp.pregrasp_dofs);
          const bool s_closed =
              !s.pregrasp_collides && s.quality.state == capgrasp::ClosureState::kClosed;
          const double t0 = ThreadCpuSeconds();
          const capgrasp::DynamicGraspResult d = capgrasp::RunDynamicGrasp(
              hand, object, mass, palm, g.grasp.pregrasp_dofs, dynamic_options);
          const double cpu = ThreadCpuSeconds() - t0;
          (variant ? shifted : stored).Add(s_closed, d, cpu, s.quality.epsilon);
          nlohmann::ordered_json row = {
              {"model", model.name},
              {"instance_id", g.instance_id},
              {"rank", g.rank},
              {"set", variant ? "shifted" : "stored"},
              {"static_closed", s_closed},
              {"static_collides", s.pregrasp_collides},
              {"static_epsilon", s.quality.epsilon},
              {"dynamic_outcome", std::string(capgrasp::DynamicOutcomeName(d.outcome))},
              {"dynamic_epsilon", d.quality.epsilon},
              {"displacement_m", d.displacement_m},
              {"steps", d.steps},
              {"cpu_s", cpu},
              {"error", d.error},
              {"palm_pose", capgrasp::PoseJson(palm)},
              {"pregrasp_dofs",
               std::vector<double>(g.grasp.pregrasp_dofs.data(),
                                   g.grasp.pregrasp_dofs.data() + g.grasp.pregrasp_dofs.size())}};
          if (!s_closed && !s.pregrasp_collides && DynamicCloses(d.outcome)) rescued.push_back(row);
          rows.push_back(row);
        }
      }
      std::fprintf(stderr,
                   "%3d %-28s %zu grasps, stored %d/%d dyn closed, median CPU %.3f s\n",
                   models,
                   model.name.c_str(),
                   grasps.size(),
                   stored.matrix[1][1] + stored.matrix[0][1],
                   stored.n,
                   Median(stored.cpu));
      write();
    }
    stored.Print("stored grasps (the planner kept them: static force closure)");
    shifted.Print("stored pre-grasps shifted " + std::to_string(shift_mm) + " mm along palm y");
    std::printf("\nstatic rejects (no collision), dynamic closes: %zu\n", rescued.size());
    for (std::size_t i = 0; i < rescued.size() && i < 10; ++i)
      std::printf(
          "  %s rank %d (%s): static epsilon %.4f, dynamic %s epsilon %.4f, moved %.1f mm\n",
          rescued[i]["model"].get<std::string>().c_str(),
          rescued[i]["rank"].get<int>(),
          rescued[i]["set"].get<std::string>().c_str(),
          rescued[i]["static_epsilon"].get<double>(),
          rescued[i]["dynamic_outcome"].get<std::string>().c_str(),
          rescued[i]["dynamic_epsilon"].get<double>(),
          1e3 * rescued[i]["displacement_m"].get<double>());
    write();
    std::printf("wrote %s\n", out_path.c_str());
  } catch (const std::exception& e) {
    std::cerr << "capgrasp_dynamics_bench: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
