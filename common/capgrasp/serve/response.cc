#include "capgrasp/serve/response.h"

#include <cmath>

namespace capgrasp::serve {
namespace {

using Json = nlohmann::json;

Json Vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

Json Values(const Eigen::VectorXd& v) {
  Json a = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

// {name: value} in the hand's DOF or joint order.
template <typename Item>
Json Named(const std::vector<Item>& names, const Eigen::VectorXd& v) {
  Json o = Json::object();
  for (std::size_t i = 0; i < names.size() && static_cast<Eigen::Index>(i) < v.size(); ++i)
    o[names[i].name] = v[static_cast<Eigen::Index>(i)];
  return o;
}

Json RosPose(const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.linear());
  const Eigen::Vector3d t = pose.translation();
  return {{"position", {{"x", t.x()}, {"y", t.y()}, {"z", t.z()}}},
          {"orientation", {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}}};
}

Json Header(const std::string& frame_id) {
  return {{"frame_id", frame_id}, {"stamp", {{"sec", 0}, {"nanosec", 0}}}};
}

Json Posture(const HandModel& hand, const Eigen::VectorXd& joints, const std::string& frame_id) {
  Json names = Json::array();
  for (const HandJoint& j : hand.joints()) names.push_back(j.name);
  return {{"header", Header(frame_id)},
          {"joint_names", names},
          {"points",
           Json::array({{{"positions", Values(joints)},
                         {"velocities", Json::array()},
                         {"accelerations", Json::array()},
                         {"effort", Json::array()},
                         {"time_from_start", {{"sec", 0}, {"nanosec", 0}}}}})}};
}

Json Translation(const Eigen::Vector3d& direction,
                 double desired,
                 double min,
                 const std::string& frame_id) {
  return {{"direction",
           {{"header", Header(frame_id)},
            {"vector", {{"x", direction.x()}, {"y", direction.y()}, {"z", direction.z()}}}}},
          {"desired_distance", desired},
          {"min_distance", min}};
}

}  // namespace

Json PoseJson(const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.linear());
  return {{"position_m", Vec(pose.translation())},
          {"orientation_xyzw", Json::array({q.x(), q.y(), q.z(), q.w()})}};
}

Json MoveItGraspJson(const plan::RankedGrasp& g,
                     const plan::PlanResult& result,
                     const HandModel& hand,
                     const std::string& frame_id) {
  const plan::Neighbour& n = result.neighbours.at(g.neighbour);
  const double backoff = (g.palm_world.translation() - g.pregrasp_world.translation()).norm();
  std::string id = "m";  // built by appending: GCC 12 warns falsely on "m" + string
  id += std::to_string(n.model_id);
  id += "-s";
  id += std::to_string(n.scale);
  id += "-g";
  id += std::to_string(g.grasp_rank);
  return {
      {"id", id},
      {"pre_grasp_posture", Posture(hand, g.pregrasp_joints, frame_id)},
      {"grasp_posture", Posture(hand, g.final_joints, frame_id)},
      {"grasp_pose", {{"header", Header(frame_id)}, {"pose", RosPose(g.palm_world)}}},
      {"grasp_quality", g.mean_epsilon},
      {"pre_grasp_approach", Translation(g.approach_world, backoff, backoff / 2, frame_id)},
      {"post_grasp_retreat", Translation(-g.approach_world, backoff, backoff / 2, frame_id)},
      {"post_place_retreat", Translation(-g.approach_world, backoff, backoff / 2, frame_id)},
      {"max_contact_force", 0.0},
      {"allowed_touch_objects", Json::array()},
  };
}

Json PlanResultJson(const plan::PlanResult& r,
                    const plan::GraspRelease& release,
                    const std::string& frame_id) {
  const HandModel& hand = release.hand();
  Json grasps = Json::array();
  for (const plan::RankedGrasp& g : r.grasps) {
    const plan::Neighbour& n = r.neighbours.at(g.neighbour);
    grasps.push_back({
        {"rank", g.rank},
        {"grasp_pose", PoseJson(g.palm_world)},
        {"pregrasp_pose", PoseJson(g.pregrasp_world)},
        {"approach_direction", Vec(g.approach_world)},
        {"seat",
         {{"seated", g.seated},
          {"travel_m", g.seat_travel_m},
          {"carried_grasp_pose", PoseJson(g.carried_palm_world)}}},
        {"dofs",
         {{"pre", Named(hand.dofs(), g.pregrasp_dofs)},
          {"final", Named(hand.dofs(), g.final_dofs)}}},
        {"joints",
         {{"pre", Named(hand.joints(), g.pregrasp_joints)},
          {"final", Named(hand.joints(), g.final_joints)}}},
        {"crosstest",
         {{"closed", g.crosstest_closed},
          {"tested", g.crosstest_tested},
          {"mean_epsilon", g.mean_epsilon},
          {"own_epsilon", g.own_epsilon}}},
        {"source",
         {{"model_id", n.model_id},
          {"model", n.name},
          {"scale", n.scale},
          {"instance_id", n.instance_id},
          {"grasp_id", g.grasp_rank}}},
        {"scan_check",
         {{"points_inside", g.scan_points_inside}, {"collides", g.collides_with_scan}}},
        {"moveit", MoveItGraspJson(g, r, hand, frame_id)},
    });
  }
  Json neighbours = Json::array();
  for (const plan::Neighbour& n : r.neighbours) {
    const Eigen::Isometry3d world_from_instance = n.instance_from_world.inverse();
    neighbours.push_back({{"model_id", n.model_id},
                          {"model", n.name},
                          {"class", n.class_name.empty() ? Json(nullptr) : Json(n.class_name)},
                          {"scale", n.scale},
                          {"instance_id", n.instance_id},
                          {"distance", n.distance},
                          {"fit", std::isnan(n.fit) ? Json(nullptr) : Json(n.fit)},
                          {"alignment", PoseJson(world_from_instance)},
                          {"residual_m", n.residual_m},
                          {"inlier_share", n.inlier_fraction}});
  }
  const plan::StageTimes& t = r.times;
  return {
      {"frame_id", frame_id},
      {"release_id", release.summary().release_id},
      {"hand", release.summary().hand},  // the hand file's name (hands/NAME.json)
      {"outcome", r.outcome},
      {"grasps", grasps},
      {"neighbours", neighbours},
      {"scan",
       {{"omega_sr", r.omega_sr},
        {"omega", std::string(SolidAngleName(r.omega))},
        {"center_direction", Vec(r.center_direction)},
        {"centroid_m", Vec(r.centroid_world)},
        {"size_m", r.size_m},
        {"images_used", r.images_used},
        {"points", r.scan_points.size()}}},
      {"crosstest", std::string(plan::CrossTestSourceName(r.crosstest))},
      {"crosstest_note", r.crosstest_note},
      {"candidates", r.candidates},
      {"dropped_by_scan_check", r.dropped_by_scan_check},
      {"neighbours_extended", r.neighbours_extended},
      {"hub_corrected", r.hub_corrected},
      {"scan_grasps", r.scan_grasps},
      {"scan_grasps_note", r.scan_grasps_note.empty() ? Json(nullptr) : Json(r.scan_grasps_note)},
      {"times_ms",
       {{"segmentation", t.segmentation_ms},
        {"query_cap", t.query_cap_ms},
        {"search", t.search_ms},
        {"verify", t.verify_ms},
        {"prepare", t.prepare_ms},
        {"scan_grasps", t.scan_grasps_ms},
        {"align", t.align_ms},
        {"transfer", t.transfer_ms},
        {"crosstest", t.crosstest_ms},
        {"scan_check", t.scan_check_ms},
        {"total", t.total_ms}}}};
}

Json ModelJson(const plan::ModelInfo& m) {
  Json instances = Json::array();
  for (const plan::InstanceInfo& i : m.instances)
    instances.push_back({{"instance_id", i.instance_id},
                         {"scale", i.scale},
                         {"sphere_radius_m", i.sphere_radius_m}});
  return {{"model_id", m.model_id},
          {"name", m.name},
          {"class", m.class_name.empty() ? Json(nullptr) : Json(m.class_name)},
          {"sphere_radius_m", m.stats.sphere_radius_m},
          {"num_triangles", m.stats.num_triangles},
          {"instances", instances}};
}

Json ReleaseJson(const plan::GraspRelease& release) {
  const plan::ReleaseSummary& s = release.summary();
  return {{"release_id", s.release_id},
          {"builder_version", s.builder_version},
          {"created_at", s.created_at},
          {"models", release.models().size()},
          {"grasps", s.grasps},
          {"stored_crosstests", s.stored_crosstests},
          {"hand", s.hand},
          {"mu", s.mu},
          {"query_options", release.query_options_note()},
          {"parameters", Json::parse(s.parameters_json, nullptr, false)}};
}

Json StoredGraspJson(const store::StoredGrasp& g,
                     const plan::InstanceInfo& instance,
                     const HandModel& hand) {
  const PlannedGrasp& p = g.grasp;
  return {{"instance_id", instance.instance_id},
          {"scale", instance.scale},
          {"grasp_id", g.rank},
          {"palm_pose", PoseJson(p.palm_pose)},
          {"dofs",
           {{"pre", Named(hand.dofs(), p.pregrasp_dofs)},
            {"final", Named(hand.dofs(), p.result.final_dofs)}}},
          {"epsilon", p.result.quality.epsilon},
          {"volume", p.result.quality.volume},
          {"contacts", p.result.contacts.size()}};
}

}  // namespace capgrasp::serve
