// The JSON form of planned grasps, as capgrasp-plan writes it and views/grasp_file.h reads it:
//
//   {"rank": 0, "palm_pose": {"translation_m": [x, y, z], "quaternion_wxyz": [w, x, y, z]},
//    "pregrasp_dofs": [...], "final_dofs": [...], "final_joints": [...],
//    "breakaway_at": [null | v, ...],
//    "contacts": [{"point_m": [x, y, z], "normal": [x, y, z], "link": "f1_distal"}, ...],
//    "state": "closed", "epsilon": e, "volume": v}
//
// palm_pose maps the palm frame into the object frame (metres); DOFs (hand DOF order) and joints
// (hand joint order) in SI units; contact normals point into the object. Pure functions.
#pragma once

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "capgrasp/grasp/planner.h"
#include "capgrasp/hand/hand_model.h"

namespace capgrasp {

nlohmann::json PoseJson(const Eigen::Isometry3d& pose);
nlohmann::json PlannedGraspJson(const HandModel& hand, const PlannedGrasp& grasp, int rank);

}  // namespace capgrasp
