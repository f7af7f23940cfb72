// The JSON form of a dynamic grasp test's outcome, as capgrasp-dynamics writes it:
//
//   {"outcome": "force_closure" | "weak" | "not_closed" | "ejected" | "approach_failed" |
//               "no_contact" | "simulation_error",
//    "error": "...",                      (empty unless approach_failed / simulation_error)
//    "state": "closed", "epsilon": e,     (the final contacts' quality, as the static test)
//    "contacts": [{"point_m": [x, y, z], "normal": [x, y, z], "link": "f1_distal"}, ...],
//    "object_pose": {"translation_m", "quaternion_wxyz"},   (object frame at the end -> start)
//    "displacement_m", "rotation_rad", "object_radius_m", "final_dofs", "final_joints",
//    "steps", "time_s", "still", "initial_overlap_m", "max_depth_m",
//    "mass": {"mass_kg", "volume_m3", "source", "center_of_mass_m"}}
//
// Contacts are in the object's own frame (as at the end of the test), normals into the
// object. Pure function.
#pragma once

#include <nlohmann/json.hpp>

#include "capgrasp/dynamics/dynamic_grasp.h"
#include "capgrasp/hand/hand_model.h"

namespace capgrasp {

nlohmann::ordered_json DynamicGraspResultJson(const HandModel& hand,
                                              const DynamicGraspResult& result);

}  // namespace capgrasp
