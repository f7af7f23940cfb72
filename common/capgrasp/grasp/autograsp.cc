#include "capgrasp/grasp/autograsp.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "capgrasp/geometry/stats.h"
#include "capgrasp/util/error.h"

namespace capgrasp {

namespace {

bool Contains(const std::vector<int>& list, int x) {
  return std::find(list.begin(), list.end(), x) != list.end();
}

}  // namespace

GraspObject::GraspObject(const Mesh& mesh) : mesh_(mesh), collider_(mesh_) {
  const MeshStats stats = ComputeMeshStats(mesh_);
  normal_sign_ = OutwardNormalSign(mesh_);
  center_of_mass_ = stats.center_of_mass;
  torque_radius_ = stats.max_vertex_distance_m;
  if (!(torque_radius_ > 0)) ThrowInvalid("grasp object: the mesh has no extent");
}

void AutoGraspOptions::Validate() const {
  auto fail = [](const std::string& field, double value, const std::string& rule) {
    ThrowInvalid("AutoGraspOptions." + field + " = " + std::to_string(value) + ": " + rule);
  };
  if (!(stop_distance > 0)) fail("stop_distance", stop_distance, "must be > 0");
  if (!(contact_tolerance >= stop_distance))
    fail("contact_tolerance", contact_tolerance, "must be >= stop_distance");
  if (!(merge_distance >= 0)) fail("merge_distance", merge_distance, "must be >= 0");
  if (max_steps_per_dof < 1) fail("max_steps_per_dof", max_steps_per_dof, "must be >= 1");
  quality.Validate();
}

GraspSimulator::GraspSimulator(const HandModel& hand,
                               const GraspObject& object,
                               const AutoGraspOptions& options)
    : hand_(hand), object_(object), options_(options) {
  options_.Validate();
  const int num_links = static_cast<int>(hand_.links().size());
  for (const auto& link : hand_.links())
    for (const auto& shape : link.collision)
      if (shape.kind == CollisionShape::Kind::kMesh)
        ThrowInvalid("hand '" + hand_.name() + "', link '" + link.name + "', shape '" + shape.name +
                     "': mesh collision shapes are not supported by the grasp simulator");
  parent_joint_.assign(num_links, -1);
  chain_.assign(num_links, {});
  // Joints are ordered parents before children, so chains build in one pass.
  for (int j = 0; j < static_cast<int>(hand_.joints().size()); ++j) {
    const auto& joint = hand_.joints()[j];
    parent_joint_[joint.child] = j;
    chain_[joint.child] = chain_[joint.parent];
    chain_[joint.child].push_back(j);
  }
  hulls_.resize(num_links);
  for (int l = 0; l < num_links; ++l) {
    Eigen::AlignedBox3d box;
    box.setEmpty();
    for (const auto& shape : hand_.links()[l].collision) box.extend(shape.BoundsInLink());
    if (!box.isEmpty()) hulls_[l] = box;
  }
  below_.assign(num_links, {});
  for (int l = 0; l < num_links; ++l) {
    below_[l] = chain_[l];
    if (parent_joint_[l] < 0) continue;
    for (int j = 0; j < static_cast<int>(hand_.joints().size()); ++j)
      if (Contains(chain_[hand_.joints()[j].child], parent_joint_[l]) && !Contains(below_[l], j))
        below_[l].push_back(j);
  }
}

double GraspSimulator::LinkDistance(int link,
                                    const Eigen::Isometry3d& link_to_object,
                                    double max_distance,
                                    std::vector<Primitive>& scratch,
                                    Eigen::Vector3d* closest_on_link) const {
  if (closest_on_link) *closest_on_link = Eigen::Vector3d::Constant(std::nan(""));
  if (!hulls_[link]) return std::numeric_limits<double>::infinity();
  const Eigen::AlignedBox3d& hull = *hulls_[link];
  Primitive box;
  box.half_size = 0.5 * hull.sizes();
  box.pose = link_to_object * Eigen::Translation3d(hull.center());
  const double bound =
      object_.collider().LowerBound(std::span<const Primitive>(&box, 1), max_distance);
  if (bound > kRefineDistance) return bound;
  scratch.clear();
  for (const auto& shape : hand_.links()[link].collision)
    scratch.push_back(Primitive::FromShape(shape, link_to_object * shape.pose));
  const Proximity p = object_.collider().Closest(scratch, max_distance);
  if (closest_on_link && p.found()) *closest_on_link = p.on_primitive;
  return p.distance;
}

void GraspSimulator::Primitives(const Eigen::Isometry3d& palm_pose,
                                const Eigen::VectorXd& joint_values,
                                std::vector<Primitive>* out,
                                std::vector<int>* primitive_link) const {
  const auto poses = hand_.LinkPosesFromJoints(joint_values);
  out->clear();
  if (primitive_link) primitive_link->clear();
  for (std::size_t l = 0; l < poses.size(); ++l) {
    const Eigen::Isometry3d link_to_object = palm_pose * poses[l];
    for (const auto& shape : hand_.links()[l].collision) {
      out->push_back(Primitive::FromShape(shape, link_to_object * shape.pose));
      if (primitive_link) primitive_link->push_back(static_cast<int>(l));
    }
  }
}

double GraspSimulator::Clearance(const Eigen::Isometry3d& palm_pose,
                                 const Eigen::VectorXd& dofs,
                                 double max_distance) const {
  const auto poses = hand_.LinkPosesFromJoints(hand_.JointValues(dofs));
  std::vector<Primitive> scratch;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t l = 0; l < poses.size(); ++l) {
    const double d = LinkDistance(
        static_cast<int>(l), palm_pose * poses[l], std::min(best, max_distance), scratch);
    best = std::min(best, d);
  }
  return best;
}

void GraspSimulator::CloseDof(int dof,
                              const Eigen::Isometry3d& palm_pose,
                              Eigen::VectorXd& dofs,
                              Eigen::VectorXd& joints,
                              std::optional<double>& breakaway_at,
                              int& steps) const {
  const auto& hand_joints = hand_.joints();
  const HandDof& spec = hand_.dofs()[dof];
  std::vector<int> active;
  for (int j = 0; j < static_cast<int>(hand_joints.size()); ++j)
    if (hand_joints[j].dof == dof && hand_joints[j].ratio != 0.0) active.push_back(j);
  const std::vector<int> no_joints;
  const std::vector<int>& breakaway_joints = spec.breakaway ? spec.breakaway->joints : no_joints;
  bool broken_away = false;

  // Stops `stopped` links (touching, or at a joint limit): their joints of this DOF freeze,
  // except the breakaway joints when every stopped link lies above them.
  auto stop_links = [&](const std::vector<int>& stopped) {
    bool above_breakaway = spec.breakaway && !broken_away;
    for (int l : stopped)
      for (int j : breakaway_joints)
        if (Contains(chain_[l], j)) above_breakaway = false;
    std::vector<int> keep;
    for (int j : active) {
      bool freeze = false;
      for (int l : stopped) freeze = freeze || Contains(below_[l], j);
      if (freeze && above_breakaway && Contains(breakaway_joints, j)) freeze = false;
      if (!freeze) keep.push_back(j);
    }
    if (above_breakaway && keep.size() < active.size()) {
      broken_away = true;
      breakaway_at = dofs(dof);
    }
    active = std::move(keep);
  };

  const int num_links = static_cast<int>(hand_.links().size());
  std::vector<Primitive> link_prims;
  for (int iteration = 0; !active.empty(); ++iteration) {
    if (iteration >= options_.max_steps_per_dof) break;
    // Range left: the DOF limit and every active joint's limit.
    double range = spec.max - dofs(dof);
    int limiting_joint = -1;
    for (int j : active) {
      const auto& joint = hand_joints[j];
      const double room = joint.ratio > 0 ? (joint.max - joints(j)) / joint.ratio
                                          : (joint.min - joints(j)) / joint.ratio;
      if (room < range) {
        range = room;
        limiting_joint = j;
      }
    }
    if (range <= 1e-12) {
      if (limiting_joint < 0) break;  // the DOF is at its limit: everything stops
      stop_links({hand_joints[limiting_joint].child});
      continue;
    }
    const auto poses = hand_.LinkPosesFromJoints(joints);
    const auto axes = hand_.JointAxes(joints);
    double step = range;  // safe for every link: conservative advancement
    double fast = range;  // near the surface: from the speed of each link's closest point
    std::vector<int> touching, moving;
    for (int l = 0; l < num_links; ++l) {
      if (!hulls_[l]) continue;
      bool moves = false;
      for (int j : chain_[l]) moves = moves || Contains(active, j);
      if (!moves) continue;
      const Eigen::Isometry3d link_to_object = palm_pose * poses[l];
      // Speed bound: walking up the chain from the link, `reach` is the largest distance from
      // the current joint's axis point to the link's hull box (rigid under every joint below).
      const auto& chain = chain_[l];
      const Eigen::Vector3d last = palm_pose * axes[chain.back()].point;
      Primitive hull;
      hull.half_size = 0.5 * hulls_[l]->sizes();
      hull.pose = link_to_object * Eigen::Translation3d(hulls_[l]->center());
      double reach = hull.MaxDistanceFrom(last);
      double speed = 0;
      double prismatic_travel = 0;
      for (int k = static_cast<int>(chain.size()) - 1; k >= 0; --k) {
        const int j = chain[k];
        if (k + 1 < static_cast<int>(chain.size()))
          reach += (axes[chain[k + 1]].point - axes[j].point).norm();
        if (!Contains(active, j)) continue;
        if (hand_joints[j].type == JointType::kPrismatic) {
          speed += std::abs(hand_joints[j].ratio);
          prismatic_travel += std::abs(hand_joints[j].ratio) * range;
        } else {
          // A moving prismatic joint below stretches the chain by at most its travel.
          speed += std::abs(hand_joints[j].ratio) * (reach + prismatic_travel);
        }
      }
      if (!(speed > 0)) continue;
      const double cutoff = std::max(step * speed, options_.stop_distance);
      moving.push_back(l);
      Eigen::Vector3d closest;
      const double near = LinkDistance(l, link_to_object, cutoff, link_prims, &closest);
      if (!std::isfinite(near)) continue;
      if (near <= options_.stop_distance) {
        touching.push_back(l);
        continue;
      }
      // Aim at half the stop distance: the link stops with a small positive gap, whose
      // direction is the contact normal.
      const double safe = (near - 0.5 * options_.stop_distance) / speed;
      step = std::min(step, safe);
      double guess = safe;
      if (closest.allFinite()) {
        // How fast the closest point itself moves: usually far slower than the bound. A step
        // from it is checked for overlap below; capped at 3x the safe step, so the link moves
        // at most 3x its gap (< its own thickness: no tunnelling through a wall unnoticed).
        double closest_speed = 0;
        for (int j : chain)
          if (Contains(active, j))
            closest_speed += std::abs(hand_joints[j].ratio) *
                             (hand_joints[j].type == JointType::kPrismatic
                                  ? 1.0
                                  : (closest - palm_pose * axes[j].point).norm());
        if (closest_speed > 0)
          guess = std::clamp((near - 0.5 * options_.stop_distance) / closest_speed, safe, 3 * safe);
      }
      fast = std::min(fast, guess);
    }
    if (!touching.empty()) {
      stop_links(touching);
      continue;
    }
    ++steps;
    const double from = dofs(dof);
    auto advance = [&](double by) {
      dofs(dof) = std::min(from + by, spec.max);
      // Active joints have followed the DOF all along: no drift from summing steps.
      for (int j : active) {
        const auto& joint = hand_joints[j];
        joints(j) = std::clamp(joint.ratio * dofs(dof) + joint.offset, joint.min, joint.max);
      }
    };
    if (fast > step) {
      advance(fast);
      const auto moved = hand_.LinkPosesFromJoints(joints);
      link_prims.clear();
      for (int l : moving)
        for (const auto& shape : hand_.links()[l].collision)
          link_prims.push_back(Primitive::FromShape(shape, palm_pose * moved[l] * shape.pose));
      if (!object_.collider().Collides(link_prims)) continue;
    }
    advance(step);
  }
}

std::vector<HandContact> GraspSimulator::Contacts(const Eigen::Isometry3d& palm_pose,
                                                  const Eigen::VectorXd& joints) const {
  std::vector<Primitive> prims;
  std::vector<int> prim_link;
  Primitives(palm_pose, joints, &prims, &prim_link);
  std::vector<Proximity> near;
  object_.collider().Within(prims, options_.contact_tolerance, &near);
  std::stable_sort(near.begin(), near.end(), [&](const Proximity& a, const Proximity& b) {
    if (prim_link[a.primitive] != prim_link[b.primitive])
      return prim_link[a.primitive] < prim_link[b.primitive];
    return a.distance < b.distance;
  });
  struct Cluster {
    int link;
    Eigen::Vector3d point;
    Eigen::Vector3d normal_sum;
  };
  std::vector<Cluster> clusters;
  for (const Proximity& p : near) {
    // The direction of the closest pair (link to object) is normal to the surface that is
    // touched, whether a face meets a face, an object edge meets a link face or a link edge
    // meets an object face; with no gap to measure, the triangle's normal turned inward.
    const Eigen::Vector3d gap = p.on_mesh - p.on_primitive;
    Eigen::Vector3d inward;
    if (gap.norm() > kMinGap) {
      inward = gap.normalized();
    } else {
      inward = -object_.collider().TriangleNormal(p.triangle);
      if (inward.squaredNorm() == 0) continue;
      if (object_.normal_sign() != 0)
        inward *= object_.normal_sign();
      else if (inward.dot(object_.center_of_mass() - p.on_mesh) < 0)
        inward = -inward;
    }
    const int link = prim_link[p.primitive];
    Cluster* into = nullptr;
    for (auto& c : clusters)
      if (c.link == link && (c.point - p.on_mesh).norm() < options_.merge_distance) {
        into = &c;
        break;
      }
    if (into)
      into->normal_sum += inward;
    else
      clusters.push_back({link, p.on_mesh, inward});
  }
  std::vector<HandContact> contacts;
  for (const auto& c : clusters) {
    if (c.normal_sum.norm() < 1e-9) continue;  // opposite normals cancelled: no direction
    HandContact hc;
    hc.link = c.link;
    hc.contact.point = c.point;
    hc.contact.normal = c.normal_sum.normalized();
    contacts.push_back(hc);
  }
  return contacts;
}

AutoGraspResult GraspSimulator::Run(const Eigen::Isometry3d& palm_pose,
                                    const Eigen::VectorXd& pregrasp_dofs) const {
  AutoGraspResult result;
  Eigen::VectorXd joints = hand_.JointValues(pregrasp_dofs);
  std::vector<Primitive> prims;
  Primitives(palm_pose, joints, &prims, nullptr);
  if (object_.collider().Collides(prims)) {
    result.pregrasp_collides = true;
    return result;
  }
  Eigen::VectorXd dofs = pregrasp_dofs;
  result.breakaway_at.assign(hand_.num_dofs(), std::nullopt);
  for (int d = 0; d < hand_.num_dofs(); ++d)
    if (hand_.dofs()[d].closes)
      CloseDof(d, palm_pose, dofs, joints, result.breakaway_at[d], result.steps);
  result.final_dofs = dofs;
  result.final_joints = joints;
  result.contacts = Contacts(palm_pose, joints);
  if (!options_.evaluate_quality) return result;
  std::vector<GraspContact> contacts;
  contacts.reserve(result.contacts.size());
  for (const auto& c : result.contacts) contacts.push_back(c.contact);
  result.quality =
      EvaluateGrasp(contacts, object_.center_of_mass(), object_.torque_radius(), options_.quality);
  return result;
}

}  // namespace capgrasp
