#include "capgrasp/grasp/planner.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp {

namespace {

// A unit vector perpendicular to `a`.
Eigen::Vector3d Perpendicular(const Eigen::Vector3d& a) {
  const Eigen::Vector3d helper =
      std::abs(a.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return a.cross(helper).normalized();
}

// Area-weighted surface samples: cumulative triangle areas.
class SurfaceSampler {
 public:
  explicit SurfaceSampler(const Mesh& mesh) : mesh_(mesh) {
    cumulative_.reserve(mesh.num_triangles());
    double total = 0;
    for (std::size_t t = 0; t < mesh.num_triangles(); ++t) {
      total += mesh.TriangleArea(t);
      cumulative_.push_back(total);
    }
  }
  // A point and its triangle's outward normal.
  std::pair<Eigen::Vector3d, Eigen::Vector3d> Sample(std::mt19937_64& rng) const {
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const double x = unit(rng) * cumulative_.back();
    const std::size_t t = std::min<std::size_t>(
        std::lower_bound(cumulative_.begin(), cumulative_.end(), x) - cumulative_.begin(),
        cumulative_.size() - 1);
    double u = unit(rng), v = unit(rng);
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    const auto& tri = mesh_.triangles[t];
    const Eigen::Vector3d a = mesh_.vertices[tri(0)].cast<double>();
    const Eigen::Vector3d b = mesh_.vertices[tri(1)].cast<double>();
    const Eigen::Vector3d c = mesh_.vertices[tri(2)].cast<double>();
    return {a + u * (b - a) + v * (c - a), mesh_.TriangleNormal(t)};
  }

 private:
  const Mesh& mesh_;
  std::vector<double> cumulative_;
};

struct Candidate {
  Eigen::Isometry3d palm_pose;
  Eigen::VectorXd pregrasp_dofs;
  AutoGraspResult result;
  double bound = 0;  // EpsilonUpperBound of its contacts
};

}  // namespace

void PlannerOptions::Validate() const {
  auto fail = [](const std::string& field, double value, const std::string& rule) {
    ThrowInvalid("PlannerOptions." + field + " = " + std::to_string(value) + ": " + rule);
  };
  if (max_grasps < 1) fail("max_grasps", max_grasps, "must be >= 1");
  if (max_trials < 1) fail("max_trials", max_trials, "must be >= 1");
  if (enough_candidates < 0 || (enough_candidates > 0 && enough_candidates < max_grasps))
    fail("enough_candidates", enough_candidates, "must be 0 or >= max_grasps");
  if (max_evaluations < max_grasps)
    fail("max_evaluations", max_evaluations, "must be >= max_grasps");
  if (!(min_translation >= 0)) fail("min_translation", min_translation, "must be >= 0");
  if (!(min_rotation >= 0)) fail("min_rotation", min_rotation, "must be >= 0");
  if (!(approach_gap > 0)) fail("approach_gap", approach_gap, "must be > 0");
  if (!(max_backoff >= 0)) fail("max_backoff", max_backoff, "must be >= 0");
  autograsp.Validate();
}

double RotationDistance(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Matrix3d r = a.linear().transpose() * b.linear();
  return std::acos(std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0));
}

double EpsilonUpperBound(std::span<const Wrench> wrenches) {
  if (wrenches.empty()) return 0.0;
  auto support = [&](const Wrench& u, int* arg) {
    double best = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < wrenches.size(); ++i) {
      const double h = wrenches[i].dot(u);
      if (h > best) {
        best = h;
        *arg = static_cast<int>(i);
      }
    }
    return best;
  };
  std::vector<Wrench> starts;
  for (int i = 0; i < 6; ++i) {
    starts.push_back(Wrench::Unit(i));
    starts.push_back(-Wrench::Unit(i));
  }
  Wrench mean = Wrench::Zero();
  for (const auto& w : wrenches) mean += w;
  if (mean.norm() > 1e-12) starts.push_back(-mean.normalized());
  double bound = std::numeric_limits<double>::infinity();
  for (Wrench u : starts) {
    for (int k = 0; k < 40; ++k) {
      int arg = 0;
      const double h = support(u, &arg);
      bound = std::min(bound, h);
      if (bound <= 0) return bound;
      const Wrench next = u - (0.5 / (k + 1)) * wrenches[arg];
      const double n = next.norm();
      if (!(n > 1e-12)) break;
      u = next / n;
    }
  }
  return bound;
}

PlanResult PlanGrasps(const HandModel& hand,
                      const GraspObject& object,
                      const PlannerOptions& options) {
  options.Validate();
  AutoGraspOptions closing = options.autograsp;
  closing.evaluate_quality = false;
  const GraspSimulator simulator(hand, object, closing);
  const SurfaceSampler surface(object.mesh());
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const Eigen::Vector3d com = object.center_of_mass();
  const double rho = object.torque_radius();

  PlanResult plan;
  std::vector<Candidate> candidates;
  std::vector<Primitive> prims;
  for (int trial = 0; trial < options.max_trials; ++trial) {
    if (options.enough_candidates > 0 &&
        static_cast<int>(candidates.size()) >= options.enough_candidates)
      break;
    ++plan.trials;
    // 1. Approach line (target point, direction of travel), roll, DOFs.
    Eigen::Vector3d target, approach;
    if (trial % 2 == 0) {
      const auto [point, normal] = surface.Sample(rng);
      target = point;
      approach = -normal;
      if (normal.dot(point - com) < 0) approach = normal;  // outward by the centre of mass
    } else {
      approach = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
      const Eigen::Vector3d p = Perpendicular(approach);
      const Eigen::Vector3d q = approach.cross(p);
      const double angle = 2 * std::numbers::pi * unit(rng);
      target = com + 0.01 * unit(rng) * (std::cos(angle) * p + std::sin(angle) * q);
    }
    const double roll = 2 * std::numbers::pi * unit(rng);
    Eigen::VectorXd dofs = hand.DofMin();
    for (int d = 0; d < hand.num_dofs(); ++d)
      if (!hand.dofs()[d].closes)
        dofs(d) = hand.dofs()[d].min + 0.5 * (hand.dofs()[d].max - hand.dofs()[d].min) * unit(rng);
    const bool back_off = unit(rng) < 0.5;
    const double backoff = back_off ? options.max_backoff * (1.0 - unit(rng)) : 0.0;
    if (!std::isfinite(approach.norm()) || approach.norm() < 0.5) continue;

    Eigen::Isometry3d palm = Eigen::Isometry3d::Identity();
    const Eigen::Vector3d x0 = Perpendicular(approach);
    const Eigen::Vector3d x = Eigen::AngleAxisd(roll, approach) * x0;
    palm.linear().col(0) = x;
    palm.linear().col(1) = approach.cross(x);
    palm.linear().col(2) = approach;

    // 2. Start clear of the object's ball, move in until near contact.
    palm.translation() = Eigen::Vector3d::Zero();
    simulator.Primitives(palm, hand.JointValues(dofs), &prims, nullptr);
    double reach = 0;
    for (const auto& p : prims) reach = std::max(reach, p.MaxDistanceFrom(Eigen::Vector3d::Zero()));
    const double start = (target - com).norm() + rho + reach + 1e-3;
    const double end = start + rho + reach;
    double t = 0;
    bool touched = false;
    for (int step = 0; step < 60 && t < end; ++step) {
      palm.translation() = target - approach * (start - t);
      const double near = simulator.Clearance(palm, dofs, end - t);
      if (!std::isfinite(near)) break;
      if (near <= options.approach_gap) {
        touched = true;
        break;
      }
      t += std::max(near - 0.5 * options.approach_gap, 0.25 * options.approach_gap);
    }
    if (!touched) {
      ++plan.misses;
      continue;
    }
    palm.translation() -= approach * backoff;

    // 3. Close and screen.
    AutoGraspResult result = simulator.Run(palm, dofs);
    if (result.pregrasp_collides) {
      ++plan.collisions;
      continue;
    }
    if (result.contacts.size() < 2) continue;
    std::vector<GraspContact> contacts;
    for (const auto& c : result.contacts) contacts.push_back(c.contact);
    const auto wrenches = ContactWrenches(contacts, com, rho, options.autograsp.quality);
    const double bound = EpsilonUpperBound(wrenches);
    if (!(bound > 0)) continue;
    candidates.push_back({palm, dofs, std::move(result), bound});
  }
  plan.candidates = static_cast<int>(candidates.size());

  // 4. Exact evaluation, best bound first, distinct poses only.
  std::stable_sort(candidates.begin(),
                   candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.bound > b.bound; });
  auto distinct = [&](const Eigen::Isometry3d& pose) {
    for (const auto& g : plan.grasps)
      if ((g.palm_pose.translation() - pose.translation()).norm() < options.min_translation &&
          RotationDistance(g.palm_pose, pose) < options.min_rotation)
        return false;
    return true;
  };
  // Stored grasps carry the hull volume as well: the whole hull (qhull).
  WrenchSpaceOptions exact = options.autograsp.quality;
  exact.compute_volume = true;
  for (auto& c : candidates) {
    if (static_cast<int>(plan.grasps.size()) >= options.max_grasps) break;
    if (plan.evaluations >= options.max_evaluations) break;
    if (!distinct(c.palm_pose)) continue;
    std::vector<GraspContact> contacts;
    for (const auto& hc : c.result.contacts) contacts.push_back(hc.contact);
    ++plan.evaluations;
    c.result.quality = EvaluateGrasp(contacts, com, rho, exact);
    if (c.result.quality.state != ClosureState::kClosed) continue;
    plan.grasps.push_back({c.palm_pose, c.pregrasp_dofs, std::move(c.result)});
  }
  std::stable_sort(
      plan.grasps.begin(), plan.grasps.end(), [](const PlannedGrasp& a, const PlannedGrasp& b) {
        if (a.result.quality.epsilon != b.result.quality.epsilon)
          return a.result.quality.epsilon > b.result.quality.epsilon;
        return a.result.quality.volume > b.result.quality.volume;
      });
  return plan;
}

}  // namespace capgrasp
