// Dynamic grasp tests with known outcomes (issue acceptance): the Barrett's centred power grasp
// on a cylinder closes with an epsilon near the static one and does not close at mu = 0; the
// parallel jaw holds a wedge when tan(half-angle) <= mu and ejects it otherwise (mu 0.3 to 0.8); no
// object gives no contact; an object offset toward one finger is pushed and still grasped; a 1 mm
// initial overlap does not eject while a deep one fails the approach; the same test twice and on
// two threads gives identical results; a spinning free body keeps its energy within 1%; errors are
// detected (deep penetration from a too-large step, a speed limit) and bad inputs rejected.
#include "capgrasp/dynamics/dynamic_grasp.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <thread>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/grasp/autograsp.h"
#include "capgrasp/hand/hand_model.h"
#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

using Eigen::Isometry3d;
using Eigen::Vector3d;

constexpr double kRadius = 0.03;
constexpr double kHeight = 0.2;

// The palm approaching the z-axis cylinder from +x, fingers closing in the palm's y-z plane
// (across the axis), the palm face `gap` from the surface (as the static tests).
Isometry3d PalmFacingCylinder(double gap) {
  Isometry3d palm = Isometry3d::Identity();
  palm.linear().col(0) = Vector3d::UnitZ();
  palm.linear().col(1) = Vector3d::UnitY();
  palm.linear().col(2) = -Vector3d::UnitX();
  palm.translation() = Vector3d(kRadius + gap, 0, 0);
  return palm;
}

// A wedge extruded along y (40 mm), symmetric about x = 0: half-width w_bottom at z = z0,
// narrowing with z at tan(half_angle) per unit height up to z1.
Mesh MakeWedge(double half_angle, double w_narrow, double z_narrow, double z_wide) {
  const double t = std::tan(half_angle);
  const double w_wide = w_narrow + t * (z_wide - z_narrow);
  const Vector3d corner[8] = {{-w_narrow, -0.02, z_narrow},
                              {w_narrow, -0.02, z_narrow},
                              {w_wide, -0.02, z_wide},
                              {-w_wide, -0.02, z_wide},
                              {-w_narrow, 0.02, z_narrow},
                              {w_narrow, 0.02, z_narrow},
                              {w_wide, 0.02, z_wide},
                              {-w_wide, 0.02, z_wide}};
  Mesh m;
  // Each face a grid of kSplit x kSplit quads (about 2-4 mm), as a scanned mesh would be.
  constexpr int kSplit = 12;
  auto face = [&](int a, int b, int c, int d) {  // counter-clockwise seen from outside
    const int base = static_cast<int>(m.vertices.size());
    for (int i = 0; i <= kSplit; ++i)
      for (int j = 0; j <= kSplit; ++j) {
        const double u = double(i) / kSplit, v = double(j) / kSplit;
        const Vector3d p = (1 - u) * (1 - v) * corner[a] + u * (1 - v) * corner[b] +
                           u * v * corner[c] + (1 - u) * v * corner[d];
        m.vertices.push_back(p.cast<float>());
      }
    auto at = [&](int i, int j) { return base + i * (kSplit + 1) + j; };
    for (int i = 0; i < kSplit; ++i)
      for (int j = 0; j < kSplit; ++j) {
        m.triangles.emplace_back(at(i, j), at(i + 1, j), at(i + 1, j + 1));
        m.triangles.emplace_back(at(i, j), at(i + 1, j + 1), at(i, j + 1));
      }
  };
  face(0, 1, 2, 3);
  face(4, 7, 6, 5);
  face(0, 4, 5, 1);
  face(1, 5, 6, 2);
  face(2, 6, 7, 3);
  face(3, 7, 4, 0);
  return m;
}

class BarrettCylinder : public ::testing::Test {
 protected:
  BarrettCylinder() : hand_(LoadHand("barrett")), object_(MakeCylinder(kRadius, kHeight, 96)) {}
  HandModel hand_;
  GraspObject object_;
  Eigen::VectorXd open_ = Eigen::VectorXd::Zero(4);
};

TEST_F(BarrettCylinder, CentredPowerGraspClosesWithEpsilonNearTheStaticOne) {
  const Isometry3d palm = PalmFacingCylinder(1e-4);
  const AutoGraspResult s = GraspSimulator(hand_, object_, {}).Run(palm, open_);
  ASSERT_EQ(s.quality.state, ClosureState::kClosed);
  const DynamicGraspResult d = RunDynamicGrasp(hand_, object_, palm, open_);
  EXPECT_EQ(d.outcome, DynamicOutcome::kForceClosure) << d.error;
  EXPECT_NEAR(d.quality.epsilon, s.quality.epsilon, 0.3 * s.quality.epsilon)
      << "static " << s.quality.epsilon;
  EXPECT_LT(d.displacement_m, 0.005);
  EXPECT_TRUE(d.still);
  // Every finger's distal link on the cylinder's side, pressing toward its axis.
  int distal = 0;
  for (const auto& c : d.contacts) {
    const Vector3d& p = c.contact.point;
    EXPECT_NEAR(std::hypot(p.x(), p.y()), kRadius, 5e-4) << hand_.links()[c.link].name;
    if (hand_.links()[c.link].name.find("distal") != std::string::npos) ++distal;
  }
  EXPECT_GE(distal, 3);
}

TEST_F(BarrettCylinder, FrictionlessPowerGraspDoesNotClose) {
  DynamicGraspOptions options;
  options.quality.mu = 0.0;
  const DynamicGraspResult d =
      RunDynamicGrasp(hand_, object_, PalmFacingCylinder(1e-4), open_, options);
  EXPECT_NE(d.outcome, DynamicOutcome::kForceClosure) << d.error;
  EXPECT_NE(d.outcome, DynamicOutcome::kWeak);
  EXPECT_NE(d.quality.state, ClosureState::kClosed);
  EXPECT_NE(d.outcome, DynamicOutcome::kSimulationError) << d.error;
}

TEST_F(BarrettCylinder, NoObjectGivesNoContact) {
  Isometry3d far = PalmFacingCylinder(1e-4);
  far.translation() += Vector3d(0, 0, 1.0);
  const DynamicGraspResult d = RunDynamicGrasp(hand_, object_, far, open_);
  EXPECT_EQ(d.outcome, DynamicOutcome::kNoContact) << d.error;
  EXPECT_TRUE(d.contacts.empty());
  EXPECT_EQ(d.displacement_m, 0.0);
  // Every flex DOF ran to its limit.
  for (int k = 1; k <= 3; ++k) EXPECT_NEAR(d.final_dofs(k), hand_.dofs()[k].max, 0.02);
}

TEST_F(BarrettCylinder, ObjectOffsetTowardTheThumbIsPushedAndStillGrasped) {
  // The palm moved 12 mm along its -y (toward the thumb side): the cylinder sits off centre
  // and the fingers must push it.
  Isometry3d palm = PalmFacingCylinder(1e-4);
  palm.translation() += palm.linear() * Vector3d(0, 0.012, 0);
  const DynamicGraspResult d = RunDynamicGrasp(hand_, object_, palm, open_);
  EXPECT_EQ(d.outcome, DynamicOutcome::kForceClosure) << d.error;
  EXPECT_GT(d.displacement_m, 0.003);
}

TEST_F(BarrettCylinder, OneMillimetreInitialOverlapDoesNotEject) {
  const DynamicGraspResult d = RunDynamicGrasp(hand_, object_, PalmFacingCylinder(-0.001), open_);
  EXPECT_NEAR(d.initial_overlap_m, 0.001, 2e-4);
  EXPECT_EQ(d.outcome, DynamicOutcome::kForceClosure) << d.error;
  EXPECT_LT(d.displacement_m, 0.005);
}

TEST_F(BarrettCylinder, DeepPregraspOverlapFailsTheApproach) {
  const DynamicGraspResult d = RunDynamicGrasp(hand_, object_, PalmFacingCylinder(-0.005), open_);
  EXPECT_EQ(d.outcome, DynamicOutcome::kApproachFailed);
  EXPECT_FALSE(d.error.empty());
}

TEST_F(BarrettCylinder, SameTestTwiceAndOnTwoThreadsGivesIdenticalResults) {
  Isometry3d palm = PalmFacingCylinder(1e-4);
  palm.translation() += palm.linear() * Vector3d(0, 0.008, 0);
  const DynamicGraspResult a = RunDynamicGrasp(hand_, object_, palm, open_);
  const DynamicGraspResult b = RunDynamicGrasp(hand_, object_, palm, open_);
  DynamicGraspResult c, e;
  std::thread t1([&] { c = RunDynamicGrasp(hand_, object_, palm, open_); });
  std::thread t2([&] { e = RunDynamicGrasp(hand_, object_, palm, open_); });
  t1.join();
  t2.join();
  for (const DynamicGraspResult* r : {&b,
                                      static_cast<const DynamicGraspResult*>(&c),
                                      static_cast<const DynamicGraspResult*>(&e)}) {
    EXPECT_EQ(r->outcome, a.outcome);
    EXPECT_EQ(r->steps, a.steps);
    EXPECT_EQ(r->quality.epsilon, a.quality.epsilon);
    EXPECT_EQ(r->contacts.size(), a.contacts.size());
    EXPECT_TRUE(r->object_pose.matrix() == a.object_pose.matrix());
    EXPECT_TRUE(r->final_joints == a.final_joints);
  }
  // Quick-step: the same seed twice on two threads at once gives identical results (its
  // global random generator is handled), another seed another row order, another result.
  DynamicGraspOptions quick;
  quick.solver = DynamicSolver::kQuickStep;
  DynamicGraspResult q1, q2;
  std::thread t3([&] { q1 = RunDynamicGrasp(hand_, object_, palm, open_, quick); });
  std::thread t4([&] { q2 = RunDynamicGrasp(hand_, object_, palm, open_, quick); });
  t3.join();
  t4.join();
  EXPECT_EQ(q1.steps, q2.steps);
  EXPECT_TRUE(q1.object_pose.matrix() == q2.object_pose.matrix());
  EXPECT_TRUE(q1.final_joints == q2.final_joints);
  quick.seed = 7;
  const DynamicGraspResult f = RunDynamicGrasp(hand_, object_, palm, open_, quick);
  EXPECT_FALSE(f.object_pose.matrix() == q1.object_pose.matrix());
}

TEST_F(BarrettCylinder, SpinningFreeBodyKeepsItsEnergy) {
  // An asymmetric box spinning about a non-principal axis, far from the hand.
  const GraspObject box(MakeBox(Vector3d(0.04, 0.06, 0.1)));
  Isometry3d far = PalmFacingCylinder(0.0);
  far.translation() += Vector3d(0, 0, 2.0);
  DynamicGraspOptions options;
  options.object_angular_velocity = Vector3d(3, 5, 7);
  const DynamicGraspResult d = RunDynamicGrasp(hand_, box, far, open_, options);
  EXPECT_EQ(d.outcome, DynamicOutcome::kNoContact);
  EXPECT_GT(d.time_s, 2.0);
  ASSERT_GT(d.initial_energy_j, 0.0);
  EXPECT_NEAR(d.final_energy_j / d.initial_energy_j, 1.0, 0.01);
}

TEST_F(BarrettCylinder, TooLargeAStepIsDetectedAsASimulationError) {
  DynamicGraspOptions options;
  options.time_step_s = 0.03;  // the fingertips move ~4 mm a step, past the 2 mm cores
  options.max_correcting_speed_m_s = 1.0;
  const DynamicGraspResult d =
      RunDynamicGrasp(hand_, object_, PalmFacingCylinder(1e-4), open_, options);
  EXPECT_EQ(d.outcome, DynamicOutcome::kSimulationError);
  // The fingers cross the cores (deep penetration) or the solver throws the bodies apart.
  EXPECT_TRUE(d.error.find("deep penetration") != std::string::npos ||
              d.error.find("m/s") != std::string::npos)
      << d.error;
  DynamicGraspOptions slow;
  slow.max_speed_m_s = 0.01;  // the fingertips close at ~0.12 m/s
  const DynamicGraspResult e =
      RunDynamicGrasp(hand_, object_, PalmFacingCylinder(1e-4), open_, slow);
  EXPECT_EQ(e.outcome, DynamicOutcome::kSimulationError);
  EXPECT_NE(e.error.find("m/s"), std::string::npos) << e.error;
}

TEST_F(BarrettCylinder, BadInputsAreRejected) {
  EXPECT_THROW(RunDynamicGrasp(hand_, object_, PalmFacingCylinder(1e-4), Eigen::VectorXd::Zero(3)),
               Error);
  DynamicGraspOptions options;
  options.time_step_s = 0;
  EXPECT_THROW(RunDynamicGrasp(hand_, object_, PalmFacingCylinder(1e-4), open_, options), Error);
  options = {};
  options.quality.mu = -1;
  EXPECT_THROW(RunDynamicGrasp(hand_, object_, PalmFacingCylinder(1e-4), open_, options), Error);
}

// The parallel jaw closing on a wedge whose faces lean by `half_angle`: the pads' lower edges
// press on the slopes, so the squeeze pushes the wedge out of the hand (+z, away from the palm)
// unless friction holds it: tan(half_angle) <= mu.
DynamicGraspResult JawOnWedge(double half_angle, double mu, DynamicGraspOptions options = {}) {
  const HandModel hand = LoadHand("parallel_jaw");
  // Palm frame = object frame; pads reach from z = 15 to 55 mm.
  const GraspObject wedge(MakeWedge(half_angle, 0.008, 0.02, 0.065));
  options.quality.mu = mu;
  return RunDynamicGrasp(hand, wedge, Isometry3d::Identity(), Eigen::VectorXd::Zero(1), options);
}

TEST(DynamicWedge, HoldsWhenTanHalfAngleIsAtMostMu) {
  for (const auto& [tan_half, mu] : {std::pair{0.2, 0.5}, {0.45, 0.5}, {0.2, 0.3}, {0.7, 0.8}}) {
    const DynamicGraspResult d = JawOnWedge(std::atan(tan_half), mu);
    EXPECT_EQ(d.outcome, DynamicOutcome::kForceClosure)
        << "tan " << tan_half << " mu " << mu << ": " << DynamicOutcomeName(d.outcome) << " "
        << d.error;
    EXPECT_LT(d.displacement_m, 0.003) << "tan " << tan_half << " mu " << mu;
  }
  const DynamicGraspResult slick = JawOnWedge(std::atan(0.2), 0.0);
  EXPECT_EQ(slick.outcome, DynamicOutcome::kEjected);
}

TEST(DynamicWedge, EjectsWhenTanHalfAngleIsAboveMu) {
  for (const auto& [tan_half, mu] : {std::pair{0.55, 0.5}, {0.6, 0.5}, {0.4, 0.3}, {0.9, 0.8}}) {
    const DynamicGraspResult d = JawOnWedge(std::atan(tan_half), mu);
    EXPECT_EQ(d.outcome, DynamicOutcome::kEjected)
        << "tan " << tan_half << " mu " << mu << ": " << DynamicOutcomeName(d.outcome) << " "
        << d.error;
    EXPECT_GT(d.object_pose.translation().z(), 0.01);
  }
}

// The cause of the old failure, kept measurable: ODE's own friction bound (dContactApprox1 in
// its Dantzig LCP: mu times the normal force of the frictionless sub-problem) lets the jaw
// squeeze out a wedge that friction holds.
TEST(DynamicWedge, OdesOwnFrictionBoundLetsAHeldWedgeSlipOut) {
  DynamicGraspOptions ode_bound;
  ode_bound.friction_solves = 0;
  EXPECT_EQ(JawOnWedge(std::atan(0.2), 0.5, ode_bound).outcome, DynamicOutcome::kEjected);
}

}  // namespace
}  // namespace capgrasp
