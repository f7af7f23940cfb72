// Seating a carried grasp on the seen surface: the palm slid along its approach axis to where
// the open hand first touches the scan points, so a robot that moves to the returned grasp pose
// and closes (MoveIt's pick, no contact sensing) closes on the surface it saw, not on where the
// neighbour's surface was. The paper's grasps are found by approach-to-contact (GraspIt!'s
// "approach until contact"); this is that approach run against the scan instead of a mesh.
//
// Exact sweep: each link primitive (box, capsule, sphere) of the open hand is swept along the
// approach and each scan point's entry distance found in closed form (a ray against the
// primitive), so the cost is one pass over the points per primitive, not a march.
//
// Pure functions of their inputs; thread-safe.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>

#include "capgrasp/hand/hand_model.h"

namespace capgrasp::plan {

struct SeatOptions {
  double search_back_m = 0.10;   // travel searched before the carried pose (the pre-grasp)
  double search_ahead_m = 0.03;  // and past it (the neighbour was smaller than the object)
  double gap_m = 0.0;            // stop this short of the touching point (1 mm measured worse)
  int touch_points = 3;          // this many points touched make a contact (one is noise)
  // Approaches from behind the scan (the hand moving toward the cameras, against the view
  // direction, more than this cosine) are not seated: the first seen points they would reach
  // lie beyond the unseen back of the object.
  double max_from_behind_cos = 0.0;
  void Validate() const;  // throws Error(kInvalidInput) naming the field
};

struct SeatResult {
  bool seated = false;  // a contact was found within the searched travel
  double travel_m = 0;  // along the approach from the carried pose (negative: backed off)
  int points_inside_at_start = 0;  // scan points inside the open hand at the search's start
};

// The travel of the palm along `approach_world` (unit) from `palm_world` at which the hand at
// `joint_values` touches `touch_points` of `points` (world), less the gap; not seated (travel 0)
// when fewer points are touched within [-search_back_m, search_ahead_m], or the approach comes
// from behind the scan (`toward_cameras`: unit, from the object toward the cameras).
SeatResult SeatOnScan(const HandModel& hand,
                      const Eigen::Isometry3d& palm_world,
                      const Eigen::Vector3d& approach_world,
                      const Eigen::VectorXd& joint_values,
                      std::span<const Eigen::Vector3d> points,
                      const Eigen::Vector3d& toward_cameras,
                      const SeatOptions& options);

}  // namespace capgrasp::plan
