#include "capgrasp/dynamics/dynamic_json.h"

#include <string>

#include "capgrasp/grasp/grasp_json.h"

namespace capgrasp {
namespace {

nlohmann::json Array(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

}  // namespace

nlohmann::ordered_json DynamicGraspResultJson(const HandModel& hand, const DynamicGraspResult& r) {
  nlohmann::json contacts = nlohmann::json::array();
  for (const auto& c : r.contacts) {
    const Eigen::Vector3d& p = c.contact.point;
    const Eigen::Vector3d& n = c.contact.normal;
    contacts.push_back({{"point_m", {p.x(), p.y(), p.z()}},
                        {"normal", {n.x(), n.y(), n.z()}},
                        {"link", hand.links()[c.link].name}});
  }
  const Eigen::Vector3d& com = r.mass.center_of_mass;
  nlohmann::ordered_json mass = {{"mass_kg", r.mass.mass_kg},
                                 {"volume_m3", r.mass.volume_m3},
                                 {"source", std::string(MassSourceName(r.mass.source))},
                                 {"center_of_mass_m", {com.x(), com.y(), com.z()}}};
  nlohmann::ordered_json out;
  out["outcome"] = std::string(DynamicOutcomeName(r.outcome));
  out["error"] = r.error;
  out["state"] = std::string(ClosureStateName(r.quality.state));
  out["epsilon"] = r.quality.epsilon;
  out["contacts"] = contacts;
  out["object_pose"] = PoseJson(r.object_pose);
  out["displacement_m"] = r.displacement_m;
  out["rotation_rad"] = r.rotation_rad;
  out["object_radius_m"] = r.object_radius_m;
  out["final_dofs"] = Array(r.final_dofs);
  out["final_joints"] = Array(r.final_joints);
  out["steps"] = r.steps;
  out["time_s"] = r.time_s;
  out["still"] = r.still;
  out["initial_overlap_m"] = r.initial_overlap_m;
  out["max_depth_m"] = r.max_depth_m;
  out["mass"] = mass;
  return out;
}

}  // namespace capgrasp
