#include "capgrasp/dynamics/dynamic_grasp.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "capgrasp/dynamics/core_contacts.h"
#include "capgrasp/dynamics/ode_support.h"
#include "capgrasp/grasp/collision.h"
#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

// RAII owners of an ODE world and of its contact group.
struct WorldDeleter {
  void operator()(dxWorld* world) const {
    std::lock_guard<std::mutex> hold(ode::OdeLock());
    dWorldDestroy(world);
  }
};
// ODE's default step threading is one process-wide self-threaded implementation: two worlds
// stepping at once on two threads trip its job-list assertion. Each world gets its own.
struct ThreadingDeleter {
  void operator()(dxThreadingImplementation* impl) const { dThreadingFreeImplementation(impl); }
};
struct GroupDeleter {
  void operator()(dxJointGroup* group) const { dJointGroupDestroy(group); }
};

void SetBodyPose(dBodyID body, const Isometry3d& pose) {
  const Vector3d& p = pose.translation();
  dBodySetPosition(body, p.x(), p.y(), p.z());
  dMatrix3 r;
  const Matrix3d& m = pose.linear();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r[4 * i + j] = m(i, j);
    r[4 * i + 3] = 0;
  }
  dBodySetRotation(body, r);
}

Isometry3d BodyPose(dBodyID body) {
  const dReal* p = dBodyGetPosition(body);
  const dReal* r = dBodyGetRotation(body);
  Isometry3d pose = Isometry3d::Identity();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) pose.linear()(i, j) = r[4 * i + j];
  pose.translation() = Vector3d(p[0], p[1], p[2]);
  return pose;
}

Vector3d V3(const dReal* v) { return Vector3d(v[0], v[1], v[2]); }

// Joint stops a little beyond the range: a joint resting exactly on a stop while its motor
// drives it away gets one step of the motor's full effort from ODE (the stop's "fudge
// factor"), e.g. a Barrett finger jumps 0.12 rad.
constexpr double kStopSlack = 1e-4;

double ShapeVolume(const CollisionShape& s) {
  switch (s.kind) {
    case CollisionShape::Kind::kBox:
      return s.size.prod();
    case CollisionShape::Kind::kCapsule:
      return std::numbers::pi * s.radius * s.radius * (s.length + 4.0 / 3.0 * s.radius);
    case CollisionShape::Kind::kSphere:
      return 4.0 / 3.0 * std::numbers::pi * std::pow(s.radius, 3);
    case CollisionShape::Kind::kMesh:
      break;
  }
  return 0.0;
}

// Inertia of a uniform solid shape of mass m about its own centre, in its own axes.
Matrix3d ShapeInertia(const CollisionShape& s, double m) {
  Vector3d d = Vector3d::Zero();
  switch (s.kind) {
    case CollisionShape::Kind::kBox: {
      const Vector3d q = s.size.cwiseProduct(s.size);
      d = m / 12.0 * Vector3d(q.y() + q.z(), q.x() + q.z(), q.x() + q.y());
      break;
    }
    case CollisionShape::Kind::kCapsule: {  // as a cylinder of the capsule's full length
      const double h = s.length + 2 * s.radius;
      const double a = m * (3 * s.radius * s.radius + h * h) / 12.0;
      d = Vector3d(a, a, 0.5 * m * s.radius * s.radius);
      break;
    }
    case CollisionShape::Kind::kSphere:
      d.setConstant(0.4 * m * s.radius * s.radius);
      break;
    case CollisionShape::Kind::kMesh:
      break;
  }
  return d.asDiagonal();
}

// A link's centre of mass and inertia (link frame) from its collision shapes as one uniform
// solid of the link's mass; a link without shapes is a small sphere of 1 cm radius.
void LinkMass(const HandLink& link, Vector3d* com, Matrix3d* inertia) {
  double volume = 0;
  Vector3d first = Vector3d::Zero();
  for (const auto& s : link.collision) {
    const double v = ShapeVolume(s);
    volume += v;
    first += v * s.pose.translation();
  }
  const double mass = link.mass;
  if (!(volume > 0)) {
    *com = Vector3d::Zero();
    *inertia = Matrix3d::Identity() * 0.4 * mass * 1e-4;
    return;
  }
  *com = first / volume;
  Matrix3d total = Matrix3d::Zero();
  for (const auto& s : link.collision) {
    const double m = mass * ShapeVolume(s) / volume;
    const Matrix3d r = s.pose.linear();
    const Vector3d o = s.pose.translation() - *com;
    total += r * ShapeInertia(s, m) * r.transpose() +
             m * (o.squaredNorm() * Matrix3d::Identity() - o * o.transpose());
  }
  // A floor keeps thin links from having a near-singular inertia.
  const double floor = 1e-3 * total.trace() + 1e-9;
  *inertia = total + floor * Matrix3d::Identity();
}

void SetMass(dBodyID body, double mass, const Matrix3d& inertia) {
  dMass m;
  dMassSetZero(&m);
  dMassSetParameters(&m,
                     mass,
                     0,
                     0,
                     0,
                     inertia(0, 0),
                     inertia(1, 1),
                     inertia(2, 2),
                     inertia(0, 1),
                     inertia(0, 2),
                     inertia(1, 2));
  dBodySetMass(body, &m);
}

// One collision primitive of a link, shrunk to its core.
struct Core {
  const CollisionShape* shape = nullptr;
  double margin = 0.0;  // c: the core lies c inside the shape's surface
};

struct SimLink {
  dBodyID body = nullptr;                              // null: rigid with the palm (static)
  Isometry3d body_from_link = Isometry3d::Identity();  // link frame in the body's frame
  Isometry3d static_pose = Isometry3d::Identity();     // world pose when static
  std::vector<Core> cores;
  std::vector<double> margins;              // of the cores, in order
  std::optional<Eigen::AlignedBox3d> hull;  // bounds of the shapes, link frame
  double max_margin = 0.0;
};

struct SimJoint {
  dJointID id = nullptr;  // hinge or slider of a closing DOF; null: fixed at q0
  double q0 = 0.0;        // value at the pre-grasp (the ODE joint's zero)
  bool revolute = true;
};

struct DofControl {
  int dof = -1;
  int leader = -1;             // joint index
  std::vector<int> joints;     // every joint of the DOF with a non-zero ratio
  std::vector<int> breakaway;  // its breakaway joints
  bool broke = false;
  double stall_s = 0.0;
  double frozen_value = 0.0;  // the DOF value when it broke away
};

// A contact found this step (object frame).
struct FoundContact {
  int link = -1;
  Vector3d on_mesh;
  Vector3d normal;  // into the object
  double depth = 0.0;
};

class Simulation {
 public:
  Simulation(const HandModel& hand,
             const GraspObject& object,
             const MassProperties& mass,
             const Isometry3d& palm_pose,
             const DynamicGraspOptions& options)
      : hand_(hand),
        object_(object),
        mass_(mass),
        palm_pose_(palm_pose),
        options_(options),
        seed_(static_cast<unsigned long>(options.seed)),
        contact_options_{.skin = options.contact_skin_m,
                         .spacing = options.contact_spacing_m,
                         .max_per_primitive = options.max_contacts_per_primitive} {}

  DynamicGraspResult Run(const Eigen::VectorXd& pregrasp_dofs);

 private:
  void Build(const Eigen::VectorXd& q0);
  Isometry3d ObjectPose() const {
    return BodyPose(object_body_) * Eigen::Translation3d(-mass_.center_of_mass);
  }
  Isometry3d LinkPose(int l) const {
    const SimLink& link = links_[l];
    return link.body ? BodyPose(link.body) * link.body_from_link : link.static_pose;
  }
  Eigen::VectorXd JointValues() const;
  // Contacts at the current state; sets *deep when a core meets the mesh.
  std::vector<FoundContact> FindContacts(std::string* deep) const;
  void Drive(const std::vector<FoundContact>& contacts, const Eigen::VectorXd& q);
  // Contact joints for `contacts`; friction_limit[i]: contact i's friction force bound (N)
  // for the exact solver (ODE's quick-step bounds friction by mu times its own normal force).
  void MakeContactJoints(const std::vector<FoundContact>& contacts,
                         const std::vector<double>& friction_limit);
  // The normal force each contact joint carried in the last step (N, >= 0).
  std::vector<double> NormalForces() const;
  // One step from the current state (see Run).
  void Step(const std::vector<FoundContact>& contacts);
  double ObjectEnergy() const;
  void RotateFreely(const Matrix3d& before, double h);
  DynamicFrame Frame(double t, const std::vector<FoundContact>& contacts) const;

  const HandModel& hand_;
  const GraspObject& object_;
  const MassProperties& mass_;
  Isometry3d palm_pose_;
  const DynamicGraspOptions& options_;
  unsigned long seed_;

  CoreContactOptions contact_options_;
  // Declared before the world: destroyed after it.
  std::unique_ptr<dxThreadingImplementation, ThreadingDeleter> threading_;
  std::unique_ptr<dxWorld, WorldDeleter> world_;
  std::unique_ptr<dxJointGroup, GroupDeleter> contact_group_;
  dBodyID object_body_ = nullptr;
  std::vector<SimLink> links_;
  std::vector<SimJoint> joints_;
  std::vector<DofControl> dofs_;
  std::vector<std::vector<bool>> below_;  // per joint: per link, moved by that joint
  // Friction memory: the previous step's contacts and the tangential force each carried.
  struct Carried {
    int link;
    Vector3d point;       // object frame
    Vector3d tangent;     // object frame, friction force direction (unnormalised)
    double normal_force;  // N
  };
  std::vector<Carried> carried_;
  std::vector<dJointFeedback> feedback_;
  std::vector<std::pair<dJointID, FoundContact>> contact_joints_;
  std::vector<Vector3d> contact_normals_;  // of contact_joints_, world frame, into the object
};

Eigen::VectorXd Simulation::JointValues() const {
  Eigen::VectorXd q(joints_.size());
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    const SimJoint& sj = joints_[j];
    double v = sj.q0;
    if (sj.id) v += sj.revolute ? dJointGetHingeAngle(sj.id) : dJointGetSliderPosition(sj.id);
    q(j) = v;
  }
  return q;
}

void Simulation::Build(const Eigen::VectorXd& q0) {
  {
    std::lock_guard<std::mutex> hold(ode::OdeLock());
    world_.reset(dWorldCreate());
  }
  dWorldID world = world_.get();
  threading_.reset(dThreadingAllocateSelfThreadedImplementation());
  CAPGRASP_CHECK(threading_ != nullptr, "ODE: no threading implementation");
  dWorldSetStepThreadingImplementation(
      world, dThreadingImplementationGetFunctions(threading_.get()), threading_.get());
  dWorldSetGravity(world, 0, 0, 0);
  dWorldSetERP(world, 0.2);
  dWorldSetCFM(world, 1e-9);
  dWorldSetContactMaxCorrectingVel(world, options_.max_correcting_speed_m_s);
  dWorldSetContactSurfaceLayer(world, 0);
  dWorldSetQuickStepNumIterations(world, options_.solver_iterations);
  dWorldSetAutoDisableFlag(world, 0);
  dWorldSetLinearDamping(world, 0);
  dWorldSetAngularDamping(world, 0);
  contact_group_.reset(dJointGroupCreate(0));

  object_body_ = dBodyCreate(world);
  SetMass(object_body_, mass_.mass_kg, mass_.inertia);
  dBodySetGyroscopicMode(object_body_, 0);
  SetBodyPose(object_body_, Isometry3d(Eigen::Translation3d(mass_.center_of_mass)));
  dBodySetLinearVel(object_body_,
                    options_.object_linear_velocity.x(),
                    options_.object_linear_velocity.y(),
                    options_.object_linear_velocity.z());
  dBodySetAngularVel(object_body_,
                     options_.object_angular_velocity.x(),
                     options_.object_angular_velocity.y(),
                     options_.object_angular_velocity.z());

  const auto& hjoints = hand_.joints();
  const auto& hlinks = hand_.links();
  const auto poses = hand_.LinkPosesFromJoints(q0);
  const auto axes = hand_.JointAxes(q0);
  links_.assign(hlinks.size(), {});
  joints_.assign(hjoints.size(), {});
  std::vector<int> parent_joint(hlinks.size(), -1);
  for (std::size_t j = 0; j < hjoints.size(); ++j)
    parent_joint[hjoints[j].child] = static_cast<int>(j);
  // Bodies: a link moves when its joint belongs to a closing DOF or its parent moves.
  std::vector<bool> moves(hlinks.size(), false);
  for (std::size_t j = 0; j < hjoints.size(); ++j) {  // parents before children
    const auto& hj = hjoints[j];
    const bool closing = hand_.dofs()[hj.dof].closes && hj.ratio != 0.0;
    moves[hj.child] = moves[hj.parent] || closing;
  }
  for (std::size_t l = 0; l < hlinks.size(); ++l) {
    SimLink& link = links_[l];
    const Isometry3d world_pose = palm_pose_ * poses[l];
    link.static_pose = world_pose;
    Eigen::AlignedBox3d box;
    box.setEmpty();
    for (const auto& shape : hlinks[l].collision) {
      box.extend(shape.BoundsInLink());
      double smallest = 0;
      switch (shape.kind) {
        case CollisionShape::Kind::kBox:
          smallest = 0.5 * shape.size.minCoeff();
          break;
        default:
          smallest = shape.radius;
      }
      Core core{&shape, std::min(options_.core_margin_m, 0.9 * smallest)};
      link.max_margin = std::max(link.max_margin, core.margin);
      link.cores.push_back(core);
      link.margins.push_back(core.margin);
    }
    if (!box.isEmpty()) link.hull = box;
    if (!moves[l]) continue;
    Vector3d com;
    Matrix3d inertia;
    LinkMass(hlinks[l], &com, &inertia);
    link.body = dBodyCreate(world);
    SetMass(link.body, std::max(hlinks[l].mass, 1e-3), inertia);
    link.body_from_link = Isometry3d(Eigen::Translation3d(-com));
    SetBodyPose(link.body, world_pose * Eigen::Translation3d(com));
  }
  for (std::size_t j = 0; j < hjoints.size(); ++j) {
    const auto& hj = hjoints[j];
    SimJoint& sj = joints_[j];
    sj.q0 = q0(j);
    sj.revolute = hj.type == JointType::kRevolute;
    dBodyID child = links_[hj.child].body;
    if (!child) continue;  // rigid with the palm
    dBodyID parent = links_[hj.parent].body;
    const bool closing = hand_.dofs()[hj.dof].closes && hj.ratio != 0.0;
    if (!closing) {
      dJointID fixed = dJointCreateFixed(world, nullptr);
      dJointAttach(fixed, child, parent);
      dJointSetFixed(fixed);
      continue;
    }
    const Vector3d point = palm_pose_ * axes[j].point;
    const Vector3d dir = palm_pose_.linear() * axes[j].direction;
    // The joint's range: its own limits and its DOF's through the coupling. ODE's stops live
    // in [-pi, pi] around the zero set here (the pre-grasp value).
    const HandDof& spec = hand_.dofs()[hj.dof];
    const double a = hj.ratio * spec.min + hj.offset, b = hj.ratio * spec.max + hj.offset;
    const double lo = std::max({hj.min, std::min(a, b)}) - sj.q0;
    const double hi = std::min({hj.max, std::max(a, b)}) - sj.q0;
    const double bound = sj.revolute ? std::numbers::pi - 1e-3 : 1e9;
    if (sj.revolute) {
      sj.id = dJointCreateHinge(world, nullptr);
      dJointAttach(sj.id, child, parent);
      dJointSetHingeAnchor(sj.id, point.x(), point.y(), point.z());
      dJointSetHingeAxis(sj.id, dir.x(), dir.y(), dir.z());
      dJointSetHingeParam(sj.id, dParamLoStop, std::clamp(lo, -bound, 0.0) - kStopSlack);
      dJointSetHingeParam(sj.id, dParamHiStop, std::clamp(hi, 0.0, bound) + kStopSlack);
    } else {
      sj.id = dJointCreateSlider(world, nullptr);
      dJointAttach(sj.id, child, parent);
      dJointSetSliderAxis(sj.id, dir.x(), dir.y(), dir.z());
      dJointSetSliderParam(sj.id, dParamLoStop, std::clamp(lo, -bound, 0.0) - kStopSlack);
      dJointSetSliderParam(sj.id, dParamHiStop, std::clamp(hi, 0.0, bound) + kStopSlack);
    }
  }
  below_.assign(hjoints.size(), std::vector<bool>(hlinks.size(), false));
  for (std::size_t j = 0; j < hjoints.size(); ++j) {  // parents before children
    below_[j][hjoints[j].child] = true;
    for (std::size_t k = 0; k < j; ++k)
      if (below_[k][hjoints[j].parent]) below_[k][hjoints[j].child] = true;
  }
  for (int d = 0; d < hand_.num_dofs(); ++d) {
    if (!hand_.dofs()[d].closes) continue;
    DofControl control;
    control.dof = d;
    for (std::size_t j = 0; j < hjoints.size(); ++j)
      if (hjoints[j].dof == d && hjoints[j].ratio != 0.0 && joints_[j].id)
        control.joints.push_back(static_cast<int>(j));
    if (control.joints.empty()) continue;
    control.leader = control.joints.front();  // parents first: the Barrett proximal
    if (const auto& b = hand_.dofs()[d].breakaway)
      for (int j : b->joints)
        if (j != control.leader && joints_[j].id) control.breakaway.push_back(j);
    dofs_.push_back(control);
  }
}

std::vector<FoundContact> Simulation::FindContacts(std::string* deep) const {
  const Isometry3d object_pose = ObjectPose();
  const Isometry3d object_from_world = object_pose.inverse();
  const MeshCollider& collider = object_.collider();
  std::vector<FoundContact> found;
  std::vector<Primitive> prims;
  for (std::size_t l = 0; l < links_.size(); ++l) {
    const SimLink& link = links_[l];
    if (!link.hull || link.cores.empty()) continue;
    const Isometry3d link_in_object = object_from_world * LinkPose(static_cast<int>(l));
    const double tolerance = link.max_margin + options_.contact_skin_m;
    Primitive hull;
    hull.half_size = 0.5 * link.hull->sizes();
    hull.pose = link_in_object * Eigen::Translation3d(link.hull->center());
    if (!std::isfinite(collider.LowerBound(std::span<const Primitive>(&hull, 1), tolerance)))
      continue;
    prims.clear();
    for (const Core& core : link.cores) {
      Primitive p = Primitive::FromShape(*core.shape, link_in_object * core.shape->pose);
      p.half_size = (p.half_size.array() - core.margin).max(0.0).matrix();
      p.radius = std::max(p.radius - core.margin, 0.0);
      prims.push_back(p);
    }
    std::vector<CoreContact> touching;
    const int deep_core = FindCoreContacts(
        collider, object_.mesh(), prims, link.margins, contact_options_, &touching);
    if (deep_core >= 0 && deep && deep->empty())
      *deep = "deep penetration: link '" + hand_.links()[l].name + "', shape '" +
              link.cores[deep_core].shape->name + "' more than " +
              std::to_string(link.cores[deep_core].margin * 1e3) + " mm into the object";
    for (const CoreContact& t : touching)
      found.push_back({static_cast<int>(l), t.on_mesh, t.normal, t.depth});
  }
  return found;
}

void Simulation::Drive(const std::vector<FoundContact>& contacts, const Eigen::VectorXd& q) {
  const double h = options_.time_step_s;
  auto set_motor = [&](int j, double velocity, double effort) {
    const SimJoint& sj = joints_[j];
    if (sj.revolute) {
      dJointSetHingeParam(sj.id, dParamVel, velocity);
      dJointSetHingeParam(sj.id, dParamFMax, effort);
    } else {
      dJointSetSliderParam(sj.id, dParamVel, velocity);
      dJointSetSliderParam(sj.id, dParamFMax, effort);
    }
  };
  auto rate = [&](int j) {
    const SimJoint& sj = joints_[j];
    return sj.revolute ? dJointGetHingeAngleRate(sj.id) : dJointGetSliderPositionRate(sj.id);
  };
  const auto& hjoints = hand_.joints();
  for (DofControl& c : dofs_) {
    const HandDof& spec = hand_.dofs()[c.dof];
    const double effort = spec.max_effort;
    const double speed = spec.type == JointType::kRevolute ? options_.closing_speed_rad_s
                                                           : options_.closing_speed_m_s;
    const HandJoint& lead = hjoints[c.leader];
    const double dof_value = (q(c.leader) - lead.offset) / lead.ratio;
    // Joint friction (GraspIt!'s Barrett.xml viscousFriction 5.0e+7, 0.05 N m s / rad): damps
    // the fingers' chatter while the motors stall against the object.
    for (int j : c.joints) {
      const SimJoint& sj = joints_[j];
      if (sj.revolute)
        dJointAddHingeTorque(sj.id, -options_.joint_damping_nm_s * rate(j));
      else
        dJointAddSliderForce(sj.id, -options_.joint_damping_n_s_m * rate(j));
    }
    // A joint whose links touch the object is driven at contact_speed_factor times the closing
    // speed (default 1: the velocity motor keeps its speed and stalls at its effort; more made
    // the first link to touch fling the free object out of the hand, docs/dynamics.md).
    auto touching = [&](int j) {
      for (const auto& fc : contacts)
        if (below_[j][fc.link]) return true;
      return false;
    };
    auto drive = [&](int j, double ratio) {
      const double v = ratio * speed * (touching(j) ? options_.contact_speed_factor : 1.0);
      set_motor(j, v, effort);
    };
    // Followers track the coupling with the leader's actual speed as feed-forward.
    const double dof_rate = rate(c.leader) / lead.ratio;
    if (!c.broke) {
      drive(c.leader, lead.ratio);
      for (int j : c.joints) {
        if (j == c.leader) continue;
        const HandJoint& hj = hjoints[j];
        const double target = std::clamp(hj.ratio * dof_value + hj.offset, hj.min, hj.max);
        set_motor(j, hj.ratio * dof_rate + (target - q(j)) / options_.coupling_time_s, effort);
      }
      if (c.breakaway.empty()) continue;
      bool lead_touching = false;
      for (const auto& fc : contacts) lead_touching = lead_touching || fc.link == lead.child;
      const bool stalled = std::abs(rate(c.leader)) < 0.2 * std::abs(lead.ratio) * speed;
      c.stall_s = lead_touching && stalled ? c.stall_s + h : 0.0;
      if (c.stall_s >= options_.breakaway_stall_s) {
        c.broke = true;
        c.frozen_value = dof_value;
      }
    } else {
      // The leader is held; joints outside the breakaway set keep the frozen coupling; the
      // breakaway joints are driven at their ratio.
      set_motor(c.leader, 0.0, effort);
      for (int j : c.joints) {
        if (j == c.leader) continue;
        const HandJoint& hj = hjoints[j];
        if (std::find(c.breakaway.begin(), c.breakaway.end(), j) != c.breakaway.end()) {
          drive(j, hj.ratio);
        } else {
          const double target = std::clamp(hj.ratio * c.frozen_value + hj.offset, hj.min, hj.max);
          set_motor(j, (target - q(j)) / options_.coupling_time_s, effort);
        }
      }
    }
  }
}

void Simulation::MakeContactJoints(const std::vector<FoundContact>& contacts,
                                   const std::vector<double>& friction_limit) {
  dJointGroupEmpty(contact_group_.get());
  contact_joints_.clear();
  contact_normals_.clear();
  feedback_.assign(contacts.size(), dJointFeedback{});
  const Isometry3d object_pose = ObjectPose();
  const double mu = options_.quality.mu;
  const Vector3d v_object = V3(dBodyGetLinearVel(object_body_));
  const Vector3d w_object = V3(dBodyGetAngularVel(object_body_));
  const Vector3d x_object = V3(dBodyGetPosition(object_body_));
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    const FoundContact& fc = contacts[i];
    const Vector3d p = object_pose * fc.on_mesh;
    const Vector3d n = object_pose.linear() * fc.normal;
    // First friction direction: the sliding velocity, else the friction the nearest contact
    // of this link carried at the previous step, else any tangent.
    dBodyID link_body = links_[fc.link].body;
    Vector3d v_link = Vector3d::Zero();
    if (link_body) {
      dVector3 out;
      dBodyGetPointVel(link_body, p.x(), p.y(), p.z(), out);
      v_link = V3(out);
    }
    Vector3d slide = v_object + w_object.cross(p - x_object) - v_link;
    slide -= slide.dot(n) * n;
    Vector3d t1 = Vector3d::Zero();
    if (slide.norm() > 1e-4) {
      t1 = slide;
    } else {
      double best = options_.contact_spacing_m;
      for (const Carried& c : carried_)
        if (c.link == fc.link && (c.point - fc.on_mesh).norm() < best) {
          best = (c.point - fc.on_mesh).norm();
          t1 = object_pose.linear() * c.tangent;
        }
      t1 -= t1.dot(n) * n;
    }
    if (t1.norm() < 1e-12) t1 = n.unitOrthogonal();
    t1.normalize();
    dContact contact{};
    contact.surface.mode = dContactFDir1 | dContactSoftERP | dContactSoftCFM;
    if (options_.solver == DynamicSolver::kExact && options_.friction_solves > 0) {
      contact.surface.mu = friction_limit[i];  // a force bound (N): see Step
    } else {
      contact.surface.mode |= dContactApprox1;
      contact.surface.mu = mu;
    }
    contact.surface.soft_erp = options_.contact_erp;
    contact.surface.soft_cfm = options_.contact_cfm;
    for (int k = 0; k < 3; ++k) {
      contact.geom.pos[k] = p(k);
      contact.geom.normal[k] = n(k);
      contact.fdir1[k] = t1(k);
    }
    contact.geom.depth = std::max(fc.depth, 0.0);
    dJointID joint = dJointCreateContact(world_.get(), contact_group_.get(), &contact);
    // body1 = the object: the normal (link to object) pushes it out of the link.
    dJointAttach(joint, object_body_, link_body);
    dJointSetFeedback(joint, &feedback_[i]);
    contact_joints_.emplace_back(joint, fc);
    contact_normals_.push_back(n);
  }
}

std::vector<double> Simulation::NormalForces() const {
  std::vector<double> n(contact_joints_.size());
  for (std::size_t i = 0; i < contact_joints_.size(); ++i)
    n[i] = std::max(0.0, V3(feedback_[i].f1).dot(contact_normals_[i]));
  return n;
}

void Simulation::Step(const std::vector<FoundContact>& contacts) {
  const double h = options_.time_step_s;
  const double mu = options_.quality.mu;
  // Each contact's first friction bound: mu times the normal force the nearest contact of its
  // link carried at the previous step (0 for a new contact).
  std::vector<double> limit(contacts.size(), 0.0);
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    double best = options_.contact_spacing_m;
    for (const Carried& c : carried_)
      if (c.link == contacts[i].link && (c.point - contacts[i].on_mesh).norm() < best) {
        best = (c.point - contacts[i].on_mesh).norm();
        limit[i] = mu * c.normal_force;
      }
  }
  // The object's free rotation is integrated by the implicit midpoint rule on its angular
  // momentum (ODE's own, first-order with its implicit gyroscopic term, loses 7% of a
  // spinning box's energy in 3 s): the momentum is the step's new angular velocity times
  // the inertia the solver used (constraint impulses included); the rotation over the step
  // is about the angular velocity at the half-step orientation.
  const Isometry3d before = BodyPose(object_body_);
  if (options_.solver == DynamicSolver::kQuickStep) {
    MakeContactJoints(contacts, limit);
    ode::QuickStep(world_.get(), h, &seed_);
  } else if (options_.friction_solves == 0) {  // ODE's own bound, for comparison
    MakeContactJoints(contacts, limit);
    ode::ExactStep(world_.get(), h);
  } else {
    // ODE's Dantzig LCP bounds a friction row (dContactApprox1) by mu times the normal force
    // of the sub-problem solved without friction (lcp.cpp sets the bounds once, when it
    // reaches the first friction row), so where the normal force exists only because
    // friction holds the object (a squeeze on slopes) the bound is near 0 and the object
    // slides out: a wedge with tan(half-angle) 0.2 left a parallel jaw at mu 0.5. Here the
    // bounds are forces, mu N with N from the previous solve of the same step, and the step
    // is solved again from the same state until they agree (friction_solves at most).
    struct Saved {
      dBodyID body;
      Vector3d x, v, w, f, t;
      dQuaternion q;
    };
    std::vector<Saved> saved;
    auto save = [&](dBodyID b) {
      Saved s{b,
              V3(dBodyGetPosition(b)),
              V3(dBodyGetLinearVel(b)),
              V3(dBodyGetAngularVel(b)),
              V3(dBodyGetForce(b)),
              V3(dBodyGetTorque(b)),
              {}};
      const dReal* q = dBodyGetQuaternion(b);
      for (int k = 0; k < 4; ++k) s.q[k] = q[k];
      saved.push_back(s);
    };
    save(object_body_);
    for (const SimLink& link : links_)
      if (link.body) save(link.body);
    for (int solve = 0;; ++solve) {
      MakeContactJoints(contacts, limit);
      ode::ExactStep(world_.get(), h);
      if (contacts.empty() || solve + 1 >= options_.friction_solves) break;
      const std::vector<double> normal = NormalForces();
      bool agree = true;
      for (std::size_t i = 0; i < limit.size(); ++i) {
        const double want = mu * normal[i];
        if (std::abs(want - limit[i]) >
            options_.friction_tolerance * std::max(want, limit[i]) + 1e-6)
          agree = false;
        limit[i] = want;
      }
      if (agree) break;
      for (const Saved& s : saved) {
        dBodySetPosition(s.body, s.x.x(), s.x.y(), s.x.z());
        dBodySetQuaternion(s.body, s.q);
        dBodySetLinearVel(s.body, s.v.x(), s.v.y(), s.v.z());
        dBodySetAngularVel(s.body, s.w.x(), s.w.y(), s.w.z());
        dBodySetForce(s.body, s.f.x(), s.f.y(), s.f.z());
        dBodySetTorque(s.body, s.t.x(), s.t.y(), s.t.z());
      }
    }
  }
  RotateFreely(before.linear(), h);
  // Friction memory for the next step.
  carried_.clear();
  const std::vector<double> normal = NormalForces();
  const Isometry3d object_from_world = ObjectPose().inverse();
  for (std::size_t i = 0; i < contact_joints_.size(); ++i) {
    const FoundContact& fc = contact_joints_[i].second;
    const Vector3d n = fc.normal;
    Vector3d f = object_from_world.linear() * V3(feedback_[i].f1);
    f -= f.dot(n) * n;
    carried_.push_back({fc.link, fc.on_mesh, f, normal[i]});
  }
}

void Simulation::RotateFreely(const Matrix3d& before, double h) {
  const Matrix3d& inertia = mass_.inertia;
  const Vector3d momentum =
      before * inertia * before.transpose() * V3(dBodyGetAngularVel(object_body_));
  auto turned = [&](const Vector3d& w, double t) -> Matrix3d {
    const double angle = w.norm() * t;
    if (angle < 1e-15) return before;
    return Eigen::AngleAxisd(angle, w.normalized()).toRotationMatrix() * before;
  };
  auto velocity = [&](const Matrix3d& r) -> Vector3d {
    return r * inertia.ldlt().solve(r.transpose() * momentum);
  };
  Vector3d mid = velocity(before);
  for (int i = 0; i < 4; ++i) mid = velocity(turned(mid, 0.5 * h));
  const Matrix3d after = turned(mid, h);
  Isometry3d pose = BodyPose(object_body_);
  pose.linear() = after;
  SetBodyPose(object_body_, pose);
  const Vector3d w = velocity(after);
  dBodySetAngularVel(object_body_, w.x(), w.y(), w.z());
}

double Simulation::ObjectEnergy() const {
  const Vector3d v = V3(dBodyGetLinearVel(object_body_));
  const Vector3d w = V3(dBodyGetAngularVel(object_body_));
  const Matrix3d r = BodyPose(object_body_).linear();
  return 0.5 * mass_.mass_kg * v.squaredNorm() + 0.5 * w.dot(r * mass_.inertia * r.transpose() * w);
}

DynamicFrame Simulation::Frame(double t, const std::vector<FoundContact>& contacts) const {
  DynamicFrame f;
  f.time_s = t;
  f.object_pose = ObjectPose();
  f.palm_in_object = f.object_pose.inverse() * palm_pose_;
  f.joints = JointValues();
  for (const auto& c : contacts) {
    HandContact hc;
    hc.link = c.link;
    hc.contact.point = c.on_mesh;
    hc.contact.normal = c.normal;
    f.contacts.push_back(hc);
  }
  return f;
}

// Merges contacts of one link closer than `distance` (normals averaged), as the static test.
std::vector<HandContact> MergeContacts(std::vector<FoundContact> found, double distance) {
  std::stable_sort(found.begin(), found.end(), [](const FoundContact& a, const FoundContact& b) {
    if (a.link != b.link) return a.link < b.link;
    return a.depth > b.depth;
  });
  struct Cluster {
    int link;
    Vector3d point;
    Vector3d normal_sum;
  };
  std::vector<Cluster> clusters;
  for (const auto& c : found) {
    Cluster* into = nullptr;
    for (auto& k : clusters)
      if (k.link == c.link && (k.point - c.on_mesh).norm() < distance) {
        into = &k;
        break;
      }
    if (into)
      into->normal_sum += c.normal;
    else
      clusters.push_back({c.link, c.on_mesh, c.normal});
  }
  std::vector<HandContact> out;
  for (const auto& k : clusters) {
    if (k.normal_sum.norm() < 1e-9) continue;
    HandContact hc;
    hc.link = k.link;
    hc.contact.point = k.point;
    hc.contact.normal = k.normal_sum.normalized();
    out.push_back(hc);
  }
  return out;
}

bool Finite(dBodyID body) {
  return V3(dBodyGetPosition(body)).allFinite() && V3(dBodyGetLinearVel(body)).allFinite() &&
         V3(dBodyGetAngularVel(body)).allFinite() && V3(dBodyGetQuaternion(body)).allFinite();
}

DynamicGraspResult Simulation::Run(const Eigen::VectorXd& pregrasp_dofs) {
  DynamicGraspResult result;
  result.mass = mass_;
  result.object_radius_m = object_.torque_radius();
  const Eigen::VectorXd q0 = hand_.JointValues(pregrasp_dofs);
  result.final_joints = q0;
  result.final_dofs = pregrasp_dofs;
  Build(q0);
  result.initial_energy_j = ObjectEnergy();
  result.final_energy_j = result.initial_energy_j;

  // The pre-grasp: penetration within max_initial_overlap_m is resolved by the contacts.
  std::string deep;
  std::vector<FoundContact> contacts = FindContacts(&deep);
  for (const auto& c : contacts)
    result.initial_overlap_m = std::max(result.initial_overlap_m, c.depth);
  if (!deep.empty() || result.initial_overlap_m > options_.max_initial_overlap_m) {
    result.outcome = DynamicOutcome::kApproachFailed;
    result.error = !deep.empty() ? "pre-grasp: " + deep
                                 : "pre-grasp penetrates the object by " +
                                       std::to_string(result.initial_overlap_m * 1e3) + " mm";
    return result;
  }
  if (options_.record_every > 0) result.frames.push_back(Frame(0.0, contacts));

  const double h = options_.time_step_s;
  const int close_steps = static_cast<int>(std::ceil(options_.close_time_s / h - 1e-9));
  const int settle_steps = static_cast<int>(std::ceil(options_.settle_time_s / h - 1e-9));
  const int still_steps =
      std::max(1, static_cast<int>(std::ceil(options_.still_time_s / h - 1e-9)));
  const Vector3d com0 = V3(dBodyGetPosition(object_body_));
  bool touched = !contacts.empty();
  int still_run = 0;
  int settle_left = -1;  // < 0 while closing
  int step = 0;
  auto fail = [&](const std::string& why) {
    result.outcome = DynamicOutcome::kSimulationError;
    result.error = "t = " + std::to_string(step * h) + " s: " + why;
  };
  bool failed = false;
  Eigen::VectorXd q = q0;
  while (true) {
    if (settle_left < 0 && (step >= close_steps || still_run >= still_steps)) {
      result.still = still_run >= still_steps;
      settle_left = settle_steps;
    }
    if (settle_left == 0) break;
    Drive(contacts, q);
    Step(contacts);
    ++step;
    if (settle_left > 0) --settle_left;
    bool finite = Finite(object_body_);
    double fastest = V3(dBodyGetLinearVel(object_body_)).norm();
    for (const auto& link : links_)
      if (link.body) {
        finite = finite && Finite(link.body);
        fastest = std::max(fastest, V3(dBodyGetLinearVel(link.body)).norm());
      }
    if (!finite) {
      fail("non-finite state (NaN or infinity)");
      failed = true;
      break;
    }
    if (fastest > options_.max_speed_m_s) {
      fail("a body moves at " + std::to_string(fastest) + " m/s (limit " +
           std::to_string(options_.max_speed_m_s) + ")");
      failed = true;
      break;
    }
    q = JointValues();
    deep.clear();
    contacts = FindContacts(&deep);
    if (!deep.empty()) {
      fail(deep);
      failed = true;
      break;
    }
    touched = touched || !contacts.empty();
    for (const auto& c : contacts) result.max_depth_m = std::max(result.max_depth_m, c.depth);
    if (options_.record_every > 0 && step % options_.record_every == 0)
      result.frames.push_back(Frame(step * h, contacts));
    // Stillness of the hand and the object.
    double joint_speed = 0;
    for (const SimJoint& sj : joints_)
      if (sj.id)
        joint_speed = std::max(joint_speed,
                               std::abs(sj.revolute ? dJointGetHingeAngleRate(sj.id)
                                                    : dJointGetSliderPositionRate(sj.id)));
    const double object_speed =
        V3(dBodyGetLinearVel(object_body_)).norm() +
        V3(dBodyGetAngularVel(object_body_)).norm() * object_.torque_radius();
    const bool still =
        joint_speed < options_.still_joint_speed && object_speed < options_.still_object_speed_m_s;
    still_run = still ? still_run + 1 : 0;
    // Far out of the hand: no need to simulate on.
    if ((V3(dBodyGetPosition(object_body_)) - com0).norm() > 3 * object_.torque_radius()) break;
  }
  result.steps = step;
  result.time_s = step * h;
  result.final_joints = JointValues();
  for (const DofControl& c : dofs_) {
    const HandJoint& lead =
        hand_.joints()[c.broke && !c.breakaway.empty() ? c.breakaway.front() : c.leader];
    const int j = c.broke && !c.breakaway.empty() ? c.breakaway.front() : c.leader;
    const HandDof& spec = hand_.dofs()[c.dof];
    result.final_dofs(c.dof) =
        std::clamp((result.final_joints(j) - lead.offset) / lead.ratio, spec.min, spec.max);
  }
  result.object_pose = ObjectPose();
  result.displacement_m = (V3(dBodyGetPosition(object_body_)) - com0).norm();
  result.rotation_rad = Eigen::AngleAxisd(result.object_pose.linear()).angle();
  result.final_energy_j = ObjectEnergy();
  if (options_.record_every > 0 &&
      (result.frames.empty() || result.frames.back().time_s < step * h))
    result.frames.push_back(Frame(step * h, contacts));
  if (failed) return result;

  result.contacts = MergeContacts(contacts, options_.merge_distance_m);
  std::vector<GraspContact> grasp_contacts;
  for (const auto& c : result.contacts) grasp_contacts.push_back(c.contact);
  result.quality = EvaluateGrasp(
      grasp_contacts, object_.center_of_mass(), object_.torque_radius(), options_.quality);
  if (!touched) {
    result.outcome = DynamicOutcome::kNoContact;
  } else if (result.contacts.size() < 2 || result.displacement_m > object_.torque_radius()) {
    result.outcome = DynamicOutcome::kEjected;
  } else if (result.quality.state == ClosureState::kClosed) {
    result.outcome = result.quality.epsilon >= options_.weak_epsilon ? DynamicOutcome::kForceClosure
                                                                     : DynamicOutcome::kWeak;
  } else {
    result.outcome = DynamicOutcome::kNotClosed;
  }
  return result;
}

}  // namespace

std::string_view DynamicOutcomeName(DynamicOutcome outcome) {
  switch (outcome) {
    case DynamicOutcome::kForceClosure:
      return "force_closure";
    case DynamicOutcome::kWeak:
      return "weak";
    case DynamicOutcome::kNotClosed:
      return "not_closed";
    case DynamicOutcome::kEjected:
      return "ejected";
    case DynamicOutcome::kApproachFailed:
      return "approach_failed";
    case DynamicOutcome::kNoContact:
      return "no_contact";
    case DynamicOutcome::kSimulationError:
      return "simulation_error";
  }
  return "unknown";
}

void DynamicGraspOptions::Validate() const {
  auto fail = [](const std::string& field, double value, const std::string& rule) {
    ThrowInvalid("DynamicGraspOptions." + field + " = " + std::to_string(value) + ": " + rule);
  };
  auto positive = [&](const char* field, double value) {
    if (!(value > 0) || !std::isfinite(value)) fail(field, value, "must be > 0");
  };
  auto non_negative = [&](const char* field, double value) {
    if (!(value >= 0) || !std::isfinite(value)) fail(field, value, "must be >= 0");
  };
  positive("time_step_s", time_step_s);
  non_negative("close_time_s", close_time_s);
  non_negative("settle_time_s", settle_time_s);
  positive("closing_speed_rad_s", closing_speed_rad_s);
  positive("closing_speed_m_s", closing_speed_m_s);
  positive("still_joint_speed", still_joint_speed);
  positive("still_object_speed_m_s", still_object_speed_m_s);
  non_negative("still_time_s", still_time_s);
  non_negative("breakaway_stall_s", breakaway_stall_s);
  positive("coupling_time_s", coupling_time_s);
  non_negative("joint_damping_nm_s", joint_damping_nm_s);
  if (!(contact_speed_factor >= 1) || !std::isfinite(contact_speed_factor))
    fail("contact_speed_factor", contact_speed_factor, "must be >= 1");
  non_negative("joint_damping_n_s_m", joint_damping_n_s_m);
  positive("core_margin_m", core_margin_m);
  non_negative("contact_skin_m", contact_skin_m);
  non_negative("contact_spacing_m", contact_spacing_m);
  if (max_contacts_per_primitive < 1)
    fail("max_contacts_per_primitive", max_contacts_per_primitive, "must be >= 1");
  non_negative("merge_distance_m", merge_distance_m);
  if (!(contact_erp > 0 && contact_erp <= 1)) fail("contact_erp", contact_erp, "must be in (0, 1]");
  non_negative("contact_cfm", contact_cfm);
  positive("max_correcting_speed_m_s", max_correcting_speed_m_s);
  if (solver_iterations < 1) fail("solver_iterations", solver_iterations, "must be >= 1");
  if (friction_solves < 0) fail("friction_solves", friction_solves, "must be >= 0");
  non_negative("friction_tolerance", friction_tolerance);
  non_negative("max_initial_overlap_m", max_initial_overlap_m);
  non_negative("weak_epsilon", weak_epsilon);
  positive("max_speed_m_s", max_speed_m_s);
  if (!object_linear_velocity.allFinite() || !object_angular_velocity.allFinite())
    ThrowInvalid("DynamicGraspOptions.object_*_velocity: must be finite");
  if (record_every < 0) fail("record_every", record_every, "must be >= 0");
  quality.Validate();
  mass.Validate();
}

DynamicGraspResult RunDynamicGrasp(const HandModel& hand,
                                   const GraspObject& object,
                                   const Isometry3d& palm_pose,
                                   const Eigen::VectorXd& pregrasp_dofs,
                                   const DynamicGraspOptions& options) {
  options.Validate();
  const MassProperties mass = ComputeMassProperties(object.mesh(), options.mass);
  return RunDynamicGrasp(hand, object, mass, palm_pose, pregrasp_dofs, options);
}

DynamicGraspResult RunDynamicGrasp(const HandModel& hand,
                                   const GraspObject& object,
                                   const MassProperties& mass,
                                   const Isometry3d& palm_pose,
                                   const Eigen::VectorXd& pregrasp_dofs,
                                   const DynamicGraspOptions& options) {
  options.Validate();
  ode::OdeThreadScope ode_thread;
  hand.CheckDofs(pregrasp_dofs, 1e-9);
  for (const auto& link : hand.links())
    for (const auto& shape : link.collision)
      if (shape.kind == CollisionShape::Kind::kMesh)
        ThrowInvalid("hand '" + hand.name() + "', link '" + link.name + "', shape '" + shape.name +
                     "': mesh collision shapes are not supported by the dynamic test");
  const Eigen::Matrix3d r = palm_pose.linear();
  if (!palm_pose.matrix().allFinite() ||
      (r * r.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6)
    ThrowInvalid("dynamic grasp: palm_pose is not a rigid transform");
  if (!(mass.mass_kg > 0) || !mass.inertia.allFinite())
    ThrowInvalid("dynamic grasp: the object's mass properties are not valid");
  Simulation simulation(hand, object, mass, palm_pose, options);
  return simulation.Run(pregrasp_dofs);
}

}  // namespace capgrasp
