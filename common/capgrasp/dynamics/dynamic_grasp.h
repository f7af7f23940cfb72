// Dynamic grasp analysis (shared/reference/grasp-quality.md, "Dynamic grasp analysis"): from a
// pre-grasp, the hand's motors close on an object that is free to move, so it can settle into
// the hand, and the final contacts are judged by the same Ferrari-Canny epsilon as the static
// test (autograsp.h). Rigid-body dynamics by ODE 0.16 (double precision, dWorldStep by default);
// the contact geometry is the project's own (grasp/collision.h), not ODE's colliders.
//
// The model:
//  - World frame: the object's frame at the start. No gravity, no table (intrinsic quality, as
//    in the paper). The palm is fixed where the pre-grasp puts it (held by the arm).
//  - Object: one free rigid body with the mesh's mass properties (mass_properties.h).
//  - Hand: each link moved by a closing DOF is an ODE body (mass from the hand file, centre of
//    mass and inertia of its collision boxes as a uniform solid) on a hinge (revolute joint) or
//    slider (prismatic) at the joint's axis in the pre-grasp pose, with the joint's limits as
//    stops. Links behind DOFs that do not close (the Barrett spread, whose 50 N m worm drive is
//    never back-driven) stay rigid with the palm at their pre-grasp value.
//  - Motors: each closing DOF moves at closing_speed_rad_s (or _m_s) with its joint
//    efforts capped at HandDof::max_effort: a velocity motor that stalls at its cap against
//    the object (contact_speed_factor > 1 drives a touching joint faster). The Barrett's
//    values, 2.5 N m per finger flex, 5 N m thumb flex, 50 N m spread, are GraspIt!'s
//    (models/robots/Barrett/Barrett.xml: maxEffort 2.5e+9 / 5.0e+9 / 5.0e+10 in its units of 1e-9 N
//    m, i.e. g mm^2 s^-2; defaultVelocity 1.0 rad/s; breakAwayTorque 0.5 N m), copied in
//    hands/barrett.json. The DOF's first joint (the leader: the Barrett proximal) is a velocity
//    motor; every other joint of the DOF is servoed to its coupling (value = ratio * dof + offset,
//    the DOF read from the leader) by a velocity motor with the same effort cap, which holds the
//    ratio unless that effort is exceeded.
//  - Breakaway (Barrett TorqueSwitch): when the leader's link touches the object and the
//    leader has stalled (its speed below a fifth of its command for breakaway_stall_s; the
//    motor is then at its effort cap, above the 0.5 N m clutch torque), the leader is held
//    where it is and the DOF keeps turning at its closing speed, driving only the breakaway joints
//    (the distal) at their ratio, until they stall too or reach their stops.
//  - Contacts: each link's collision primitives are shrunk by a core margin c (min(core_margin,
//    90% of the primitive's smallest half-size)); the exact distance d from a core to the mesh
//    (MeshCollider::Within) gives a contact wherever d < c + contact_skin, with depth c - d
//    and normal along the closest pair (link core to object). The contact surface is the
//    primitive with its edges rounded by c, and penetration up to c has a defined normal and
//    depth. A core that meets the mesh (penetration > c) is a simulation error ("deep
//    penetration"), detected, never hidden. Up to max_contacts_per_primitive deepest contacts
//    at least contact_spacing apart are kept per primitive each step.
//  - Friction: Coulomb at mu, a friction pyramid (|f_t1| <= mu N and |f_t2| <= mu N along two
//    tangents). The cone error is that of a square pyramid: exact along the two tangents, up
//    to sqrt(2) mu (+41%) along their diagonals. The first tangent is aligned each step with
//    the contact's sliding velocity, or when it is not sliding with the friction force it
//    carried at the previous step, so the force that decides between sticking and sliding
//    lies along an exact edge. ODE's own bound (dContactApprox1) is mu times the normal force
//    of the LCP solved without friction, near 0 wherever the normal force exists only because
//    friction holds the object (a squeeze on slopes): a parallel jaw let every wedge slip out
//    at mu 0.3 to 0.8. So the bounds are forces, mu N with N from the previous solve of the
//    same step, solved again until they agree (friction_solves); measured: a wedge holds
//    while tan(half-angle) <= mu (docs/dynamics.md).
//  - Stepping: dWorldStep by default (DynamicSolver below).
//  - Phases: close until the hand is still (every moving joint and the object below the
//    stillness speeds for still_time_s) or close_time_s has passed, then settle for
//    settle_time_s with the motors still pushing; the outcome is judged at the end.
//
// Outcomes: force closure (epsilon >= weak_epsilon), weak (closed, epsilon below it), not
// closed (>= 2 contacts, the object still in the hand, epsilon 0), ejected (fewer than 2
// contacts at the end after touching, or the object moved more than its radius), approach
// failed (the pre-grasp penetrates the object more than max_initial_overlap_m), no contact
// (nothing touched the object during the test), simulation error (a non-finite state,
// velocities beyond max_speed_m_s, deep penetration).
//
// Determinism and threads: a test is a pure function of its inputs (one ODE world per call;
// dWorldStep has no randomness; quick-step gets the world's own seed under a lock, see
// ode_support.h), and tests run safely on many threads at once.
// The hand model and object must outlive the call. Units: SI.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "capgrasp/dynamics/mass_properties.h"
#include "capgrasp/grasp/autograsp.h"
#include "capgrasp/grasp/wrench_space.h"
#include "capgrasp/hand/hand_model.h"

namespace capgrasp {

// Stored values: never renumber.
enum class DynamicOutcome {
  kForceClosure = 0,
  kWeak = 1,
  kNotClosed = 2,
  kEjected = 3,
  kApproachFailed = 4,
  kNoContact = 5,
  kSimulationError = 6,
};
// "force_closure", "weak", "not_closed", "ejected", "approach_failed", "no_contact",
// "simulation_error".
std::string_view DynamicOutcomeName(DynamicOutcome outcome);

// ODE's two steppers. kExact: dWorldStep, the Dantzig LCP over all constraint rows at once
// (deterministic by construction, nothing global). kQuickStep: dWorldQuickStep, iterative
// (successive over-relaxation, solver_iterations sweeps) with its rows reordered by ODE's global
// random generator: stepped under a process-wide lock with the world's own seed (ode_support.h).
// kExact is the default: on the hand's ~10 bodies it is as fast, and quick-step's iterations
// let a 235 N parallel jaw creep more than 2 mm into a squeezed wedge (deep penetration).
enum class DynamicSolver { kExact = 0, kQuickStep = 1 };

struct DynamicGraspOptions {
  double time_step_s = 0.0025;  // the paper's 2.5 ms
  double close_time_s = 3.0;    // closing phase at most (the Barrett's 2.5 rad at 1 rad/s)
  double settle_time_s = 0.25;  // after the hand is still (or close_time_s)
  // DOF speed while closing: revolute DOFs (GraspIt!'s Barrett defaultVelocity), prismatic.
  double closing_speed_rad_s = 1.0;
  double closing_speed_m_s = 0.05;
  // Stillness: every moving joint slower than still_joint_speed (rad/s or m/s) and the object
  // slower than still_object_speed_m_s (its points within its radius), for still_time_s.
  double still_joint_speed = 0.02;
  double still_object_speed_m_s = 0.002;
  double still_time_s = 0.05;
  double breakaway_stall_s = 0.025;
  // A joint whose links touch the object is driven at this many times its closing speed (at
  // most its effort). 1: the motor keeps its speed until it stalls at its effort, as the
  // Barrett's velocity-controlled motors. Measured on 40 stored YCB grasps: 4 (the motor a
  // torque source while touching) flung the object out of the hand, 0.775 closing against 0.850.
  double contact_speed_factor = 1.0;
  // Coupled joints: servo velocity = ratio * DOF speed + error / coupling_time_s.
  double coupling_time_s = 0.01;
  // Viscous joint friction: revolute (GraspIt!'s Barrett viscousFriction, 5.0e+7 in its
  // units, 0.05 N m s / rad) and prismatic joints.
  double joint_damping_nm_s = 0.05;
  double joint_damping_n_s_m = 5.0;
  // Contact geometry (m): see the header comment.
  double core_margin_m = 0.002;
  double contact_skin_m = 2e-4;
  double contact_spacing_m = 0.004;
  int max_contacts_per_primitive = 6;
  // Final contacts of one link closer than this merge into one (as in the static test).
  double merge_distance_m = 3e-3;
  // ODE: error reduction of contacts (penetration removed per step), constraint mixing,
  // the largest speed at which penetration is corrected, quick-step iterations.
  double contact_erp = 0.2;
  double contact_cfm = 1e-7;
  double max_correcting_speed_m_s = 0.01;
  DynamicSolver solver = DynamicSolver::kExact;
  // kExact: solves per step with the friction bounds (forces) set to mu times the previous
  // solve's normal forces, until every bound moves less than friction_tolerance (relative).
  // 0: ODE's own bound (dContactApprox1: mu times the frictionless normal force), measured
  // for comparison.
  int friction_solves = 4;
  double friction_tolerance = 0.05;
  int solver_iterations = 40;  // kQuickStep
  std::uint64_t seed = 1;      // kQuickStep's constraint reordering
  // Outcomes.
  double max_initial_overlap_m = 0.0015;  // deeper at the pre-grasp: approach failed
  double weak_epsilon = 0.01;
  double max_speed_m_s = 50.0;  // any body faster: simulation error
  // Friction and quality (quality.mu is the friction coefficient of the simulation too).
  WrenchSpaceOptions quality{.compute_volume = false};
  // Mass of the object (density or the release's mass).
  MassOptions mass;
  // Initial motion of the object (world frame, about its centre of mass), for tests.
  Eigen::Vector3d object_linear_velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d object_angular_velocity = Eigen::Vector3d::Zero();
  // Frames kept for pictures: every record_every steps (0: none) plus the first and last.
  int record_every = 0;

  // Throws Error(kInvalidInput) naming the first bad field and its value.
  void Validate() const;
};

// The state at one instant, for pictures: the palm in the object's frame at that time.
struct DynamicFrame {
  double time_s = 0.0;
  Eigen::Isometry3d object_pose = Eigen::Isometry3d::Identity();  // object frame -> world
  Eigen::Isometry3d palm_in_object = Eigen::Isometry3d::Identity();
  Eigen::VectorXd joints;             // HandModel::joints() order
  std::vector<HandContact> contacts;  // object frame, unmerged
};

struct DynamicGraspResult {
  DynamicOutcome outcome = DynamicOutcome::kSimulationError;
  std::string error;                  // for kSimulationError and kApproachFailed: what was seen
  GraspQuality quality;               // at the final contacts (object frame)
  std::vector<HandContact> contacts;  // final, merged per link, object frame at the end
  Eigen::Isometry3d object_pose = Eigen::Isometry3d::Identity();  // final, object -> world
  double displacement_m = 0.0;                                    // of the centre of mass
  double rotation_rad = 0.0;
  double object_radius_m = 0.0;  // the torque radius (largest vertex distance from the COM)
  Eigen::VectorXd final_joints;  // HandModel::joints() order
  Eigen::VectorXd final_dofs;    // DOF values the motors reached
  int steps = 0;
  double time_s = 0.0;             // simulated
  bool still = false;              // the closing phase ended because the hand was still
  double initial_overlap_m = 0.0;  // deepest penetration at the pre-grasp
  double max_depth_m = 0.0;        // deepest contact penetration seen during the test
  double initial_energy_j = 0.0;   // object's kinetic energy at the start and the end
  double final_energy_j = 0.0;
  MassProperties mass;
  std::vector<DynamicFrame> frames;  // when record_every > 0
};

// Runs one dynamic test. palm_pose: palm frame -> object frame (as PlannedGrasp); pregrasp_dofs
// checked against the hand's limits. Throws Error(kInvalidInput) for bad options or inputs
// (a hand with mesh collision shapes, DOFs of the wrong size); a failing simulation is an
// outcome, not an exception.
DynamicGraspResult RunDynamicGrasp(const HandModel& hand,
                                   const GraspObject& object,
                                   const Eigen::Isometry3d& palm_pose,
                                   const Eigen::VectorXd& pregrasp_dofs,
                                   const DynamicGraspOptions& options = {});
// The same with the object's mass properties computed once by the caller (options.mass is
// then unused): many tests of one object.
DynamicGraspResult RunDynamicGrasp(const HandModel& hand,
                                   const GraspObject& object,
                                   const MassProperties& mass,
                                   const Eigen::Isometry3d& palm_pose,
                                   const Eigen::VectorXd& pregrasp_dofs,
                                   const DynamicGraspOptions& options = {});

}  // namespace capgrasp
