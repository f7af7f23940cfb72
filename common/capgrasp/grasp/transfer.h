// Testing a pre-grasp on an object it was not planned on (a neighbour's grasp carried over by an
// alignment): GraspIt!'s approach-to-contact, then the static analysis (autograsp.h).
//
// A stored pre-grasp touches its own model's surface or stands off it by the planner's back-off
// (0 to 5 cm), so carried onto a similar but different shape it often starts inside it, and a
// hand that starts in collision fails. Approach-to-contact: back the palm off `backoff_m` along
// its approach axis (the palm frame's +z, the direction the planner moved the hand in), then move
// it in along that axis by conservative advancement until some link is within `approach_gap_m`
// of the surface or it has travelled `max_travel_m`, then close the fingers there. Only a hand
// that still collides after backing off fails for collision.
// The direct test (no approach) is the static analysis at the carried pose as it is.
//
// Pure functions of their inputs; safe on many threads with one simulator shared (autograsp.h).
// Units: SI.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "capgrasp/grasp/autograsp.h"

namespace capgrasp {

struct TransferOptions {
  // Back-off along the approach axis before moving in (m), >= 0: the 3 cm GraspIt!'s transfer
  // used; 0 is the direct test.
  double backoff_m = 0.03;
  // Moving in stops after this much travel from the backed-off pose (m), > 0: the back-off plus
  // the planner's largest stand-off (5 cm), so a fingertip pre-grasp carried onto a smaller
  // neighbour still reaches it.
  double max_travel_m = 0.08;
  // Touching: the hand this close to the surface (m); the planner's approach gap.
  double approach_gap_m = 1.5e-4;

  // Throws Error(kInvalidInput) naming the first bad field and its value.
  void Validate() const;
};

struct TransferResult {
  // The backed-off start (or, for the direct test, the pose itself) collides: nothing closed.
  bool start_collides = false;
  bool touched = false;  // the approach stopped at a contact (false: it ran out of travel)
  double travel_m = 0;   // how far the palm moved in from the backed-off start
  Eigen::Isometry3d closing_pose = Eigen::Isometry3d::Identity();  // where the fingers closed
  AutoGraspResult result;  // the static analysis there (quality evaluated when the simulator does)
};

// Approach-to-contact from `palm_pose` (palm frame -> object frame) with `pregrasp_dofs`, then
// the static analysis. options.backoff_m == 0 with the pose in collision fails like the direct
// test; a pose clear of the object still moves in until touching.
TransferResult ApproachToContact(const GraspSimulator& simulator,
                                 const Eigen::Isometry3d& palm_pose,
                                 const Eigen::VectorXd& pregrasp_dofs,
                                 const TransferOptions& options = {});

// The static analysis at the pose as it is (the transfer test without approach).
TransferResult DirectTest(const GraspSimulator& simulator,
                          const Eigen::Isometry3d& palm_pose,
                          const Eigen::VectorXd& pregrasp_dofs);

}  // namespace capgrasp
