// Grasp planner: up to max_grasps distinct force-closure grasps of one object (one model
// instance: mesh x scale) for one hand, deterministic for a seed.
//
// Method (sampled approaches, as GraspIt!'s database planners did before annealing):
//  1. Each trial draws an approach line: half of them through a surface point (area-weighted)
//     along its inward normal, half through the centre of mass (plus up to 1 cm of offset)
//     from a direction uniform on the sphere; a roll about the approach axis uniform in
//     [0, 2 pi); every DOF that does not close (the Barrett spread) uniform in the first half
//     of its range; the closing DOFs open (at their minimum).
//  2. The open hand starts clear of the object on the line and moves in by conservative
//     advancement until some link is within approach_gap of the surface (the trial misses
//     when the line passes the object), then backs off by 0 (half of the trials: the palm
//     touches, a power grasp) or a distance uniform in (0, max_backoff] (fingertip grasps).
//  3. Static analysis (autograsp.h) closes the hand; the contacts are screened by a cheap
//     upper bound on epsilon (the smallest support value min_u max_ij u . w_ij found by
//     projected subgradient descent from 13 starts: <= 0 proves the origin is not inside).
//     With enough_candidates > 0 the trials stop once that many candidates are found.
//  4. Candidates are visited in order of that bound; each one distinct from those already
//     kept gets the exact qhull epsilon (wrench_space.h) and is kept when in closure, until
//     max_grasps are kept or max_evaluations exact evaluations are spent.
// Distinct: two palm poses are distinct when their origins are at least min_translation apart
// or their orientations differ by at least min_rotation (the angle of R1^T R2).
// The kept grasps are ranked by exact epsilon, descending (ties: hull volume).
//
// Pure function of its inputs (one std::mt19937_64 seeded with `seed`); safe to run on many
// threads at once with one call each. Units: SI.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <span>
#include <vector>

#include "capgrasp/grasp/autograsp.h"
#include "capgrasp/grasp/wrench_space.h"
#include "capgrasp/hand/hand_model.h"

namespace capgrasp {

struct PlannerOptions {
  // Grasps to return at most (fewer when not enough are found); >= 1.
  int max_grasps = 15;
  // Approach trials per object; >= 1.
  int max_trials = 800;
  // Stop drawing trials once this many candidates passed the screening (0: every trial is
  // drawn, the seed paper's fixed budget). The first trials are the same either way, so the
  // kept grasps come from a prefix of the full run's candidates; >= 0, >= max_grasps if > 0.
  int enough_candidates = 0;
  // Exact (qhull) epsilon evaluations at most; >= max_grasps.
  int max_evaluations = 60;
  std::uint64_t seed = 1;
  // Distinct grasps: palm origins this far apart (m) or orientations this far apart (rad).
  double min_translation = 0.01;
  double min_rotation = 15.0 * 3.14159265358979323846 / 180.0;
  // The approach stops when the open hand is this close to the surface (m); within the
  // contact tolerance, so a palm that stops there is a contact.
  double approach_gap = 1.5e-4;
  // Largest back-off from the near-contact pose before closing (m); >= 0.
  double max_backoff = 0.05;
  // Closing, contacts and friction (autograsp.quality.mu is the friction coefficient).
  AutoGraspOptions autograsp;

  // Throws Error(kInvalidInput) naming the first bad field and its value.
  void Validate() const;
};

struct PlannedGrasp {
  Eigen::Isometry3d palm_pose = Eigen::Isometry3d::Identity();  // palm frame -> object frame
  Eigen::VectorXd pregrasp_dofs;
  AutoGraspResult result;  // final DOFs and joints, contacts, exact quality (state kClosed)
};

struct PlanResult {
  std::vector<PlannedGrasp> grasps;  // ranked: epsilon descending
  int trials = 0;                    // approach lines drawn
  int misses = 0;                    // lines that passed the object
  int collisions = 0;                // pre-grasps in collision after backing off
  int candidates = 0;                // closed hands that passed the screening
  int evaluations = 0;               // exact epsilon evaluations
};

PlanResult PlanGrasps(const HandModel& hand,
                      const GraspObject& object,
                      const PlannerOptions& options);

// An upper bound on the Ferrari-Canny epsilon of a wrench set: the smallest support value
// max_i u . w_i found over unit directions u (projected subgradient descent from the 12 axis
// directions and the negated mean wrench). <= 0 proves the grasp is not in force closure.
double EpsilonUpperBound(std::span<const Wrench> wrenches);

// Rotation angle between two palm orientations (rad, in [0, pi]).
double RotationDistance(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

}  // namespace capgrasp
