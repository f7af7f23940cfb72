#include "capgrasp/grasp/transfer.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp {

void TransferOptions::Validate() const {
  auto fail = [](const std::string& field, double value, const std::string& rule) {
    ThrowInvalid("TransferOptions." + field + " = " + std::to_string(value) + ": " + rule);
  };
  if (!(backoff_m >= 0) || !std::isfinite(backoff_m)) fail("backoff_m", backoff_m, "must be >= 0");
  if (!(max_travel_m > 0) || !std::isfinite(max_travel_m))
    fail("max_travel_m", max_travel_m, "must be > 0");
  if (!(approach_gap_m > 0)) fail("approach_gap_m", approach_gap_m, "must be > 0");
}

TransferResult ApproachToContact(const GraspSimulator& simulator,
                                 const Eigen::Isometry3d& palm_pose,
                                 const Eigen::VectorXd& pregrasp_dofs,
                                 const TransferOptions& options) {
  options.Validate();
  const Eigen::Vector3d axis = palm_pose.linear().col(2);
  const Eigen::Vector3d start = palm_pose.translation() - axis * options.backoff_m;
  const double gap = options.approach_gap_m;
  TransferResult r;
  Eigen::Isometry3d pose = palm_pose;
  pose.translation() = start;
  // Conservative advancement along the axis: Clearance is a lower bound on the hand's distance,
  // and a translation moves every point of the hand by exactly its length, so advancing by it
  // never crosses the surface.
  double t = 0;
  for (int step = 0; step < 200; ++step) {
    const double left = options.max_travel_m - t;
    const double near = simulator.Clearance(pose, pregrasp_dofs, left + gap);
    if (near <= gap) {
      r.touched = true;
      break;
    }
    if (!std::isfinite(near)) {  // nothing within the travel left: go all the way
      t = options.max_travel_m;
      pose.translation() = start + axis * t;
      break;
    }
    t += std::min(std::max(near - 0.5 * gap, 0.25 * gap), left);
    pose.translation() = start + axis * t;
    if (t >= options.max_travel_m) break;
  }
  r.travel_m = t;
  r.closing_pose = pose;
  r.result = simulator.Run(pose, pregrasp_dofs);
  r.start_collides = r.result.pregrasp_collides;
  return r;
}

TransferResult DirectTest(const GraspSimulator& simulator,
                          const Eigen::Isometry3d& palm_pose,
                          const Eigen::VectorXd& pregrasp_dofs) {
  TransferResult r;
  r.closing_pose = palm_pose;
  r.result = simulator.Run(palm_pose, pregrasp_dofs);
  r.start_collides = r.result.pregrasp_collides;
  return r;
}

}  // namespace capgrasp
