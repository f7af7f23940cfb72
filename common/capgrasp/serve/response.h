// JSON shapes of the query server's answers. Units SI, named in the keys; poses as
// {"position_m": [x, y, z], "orientation_xyzw": [x, y, z, w]} in the request's world frame.
// Each grasp also carries "moveit": the moveit_msgs/Grasp message with its own field names
// (grasp_pose, pre_grasp_posture, grasp_posture, pre_grasp_approach, post_grasp_retreat,
// grasp_quality, ...), so a ROS user passes it on unchanged. Pure functions: thread-safe.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "capgrasp/plan/grasp_release.h"
#include "capgrasp/plan/pipeline.h"

namespace capgrasp::serve {

nlohmann::json PoseJson(const Eigen::Isometry3d& pose);
nlohmann::json PlanResultJson(const plan::PlanResult& result,
                              const plan::GraspRelease& release,
                              const std::string& frame_id);
// The moveit_msgs/Grasp of one ranked grasp.
nlohmann::json MoveItGraspJson(const plan::RankedGrasp& grasp,
                               const plan::PlanResult& result,
                               const HandModel& hand,
                               const std::string& frame_id);
nlohmann::json ModelJson(const plan::ModelInfo& model);
nlohmann::json ReleaseJson(const plan::GraspRelease& release);
// A stored grasp in its instance's frame.
nlohmann::json StoredGraspJson(const store::StoredGrasp& grasp,
                               const plan::InstanceInfo& instance,
                               const HandModel& hand);

}  // namespace capgrasp::serve
