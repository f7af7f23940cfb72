// Static analysis (auto-grasp) on primitives of known size and the planner on a real mesh:
// the Barrett closes around a 6 cm cylinder with every finger on the cylinder's side and none
// inside it, breaks away (proximal stops, distal keeps closing), runs every flex DOF to its
// limit when nothing is there, rejects a pre-grasp in collision; the parallel jaw stops on the
// two faces of a 4 cm box; the planner finds >= 5 distinct force-closure grasps of the YCB mug,
// the same ones for the same seed.
#include "capgrasp/grasp/autograsp.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <set>
#include <string>

#include "capgrasp/geometry/load.h"
#include "capgrasp/geometry/mesh.h"
#include "capgrasp/grasp/expanding_polytope.h"
#include "capgrasp/grasp/planner.h"
#include "capgrasp/hand/hand_model.h"
#include "capgrasp/util/error.h"
#include "test_support.h"

namespace capgrasp {
namespace {

using Eigen::Vector3d;

constexpr double kRadius = 0.03;
constexpr double kHeight = 0.2;

// Palm approaching the z-axis cylinder from +x, the fingers closing in the palm's y-z plane
// (perpendicular to the cylinder axis), the palm face `gap` from the surface.
Eigen::Isometry3d PalmFacingCylinder(double gap) {
  Eigen::Isometry3d palm = Eigen::Isometry3d::Identity();
  palm.linear().col(0) = Vector3d::UnitZ();
  palm.linear().col(1) = Vector3d::UnitY();
  palm.linear().col(2) = -Vector3d::UnitX();
  palm.translation() = Vector3d(kRadius + gap, 0, 0);
  return palm;
}

// Every corner of every collision box of the closed hand, pulled 0.3 mm into its box, lies
// outside the solid cylinder: no link penetrates by more than that.
void ExpectNoLinkInside(const HandModel& hand,
                        const Eigen::Isometry3d& palm,
                        const Eigen::VectorXd& joints) {
  const auto poses = hand.LinkPosesFromJoints(joints);
  for (std::size_t l = 0; l < poses.size(); ++l)
    for (const auto& shape : hand.links()[l].collision) {
      const Vector3d half = 0.5 * shape.size - Vector3d::Constant(3e-4);
      for (int i = 0; i < 8; ++i) {
        const Vector3d corner(i & 1 ? half.x() : -half.x(),
                              i & 2 ? half.y() : -half.y(),
                              i & 4 ? half.z() : -half.z());
        const Vector3d p = palm * poses[l] * shape.pose * corner;
        const bool inside = std::hypot(p.x(), p.y()) < kRadius && std::abs(p.z()) < kHeight / 2;
        EXPECT_FALSE(inside) << hand.links()[l].name << "/" << shape.name << " corner " << i
                             << " at " << p.transpose();
      }
    }
}

class BarrettOnCylinder : public ::testing::Test {
 protected:
  BarrettOnCylinder() : hand_(LoadHand("barrett")), object_(MakeCylinder(kRadius, kHeight, 96)) {}
  HandModel hand_;
  GraspObject object_;
  Eigen::VectorXd open_ = Eigen::VectorXd::Zero(4);
};

TEST_F(BarrettOnCylinder, ClosesOnTheSideWithBreakawayAndForceClosure) {
  const GraspSimulator sim(hand_, object_, {});
  const Eigen::Isometry3d palm = PalmFacingCylinder(1e-4);
  const AutoGraspResult r = sim.Run(palm, open_);
  ASSERT_FALSE(r.pregrasp_collides);
  EXPECT_EQ(r.quality.state, ClosureState::kClosed);
  EXPECT_GT(r.quality.epsilon, 0.05);
  // Contacts on the cylinder's side, normals pointing to its axis, every finger touching.
  std::set<std::string> links;
  for (const auto& c : r.contacts) {
    links.insert(hand_.links()[c.link].name);
    const Vector3d& p = c.contact.point;
    EXPECT_NEAR(std::hypot(p.x(), p.y()), kRadius, 2e-4) << hand_.links()[c.link].name;
    EXPECT_LT(std::abs(p.z()), kHeight / 2);
    const Vector3d radial_in = -Vector3d(p.x(), p.y(), 0).normalized();
    EXPECT_GT(c.contact.normal.dot(radial_in), 0.99) << hand_.links()[c.link].name;
  }
  for (const char* finger : {"f1", "f2", "f3"})
    EXPECT_TRUE(links.count(std::string(finger) + "_distal")) << finger;
  // The palm 0.1 mm away is a contact too.
  EXPECT_TRUE(links.count("palm"));
  // Breakaway: each proximal link stopped, the distal kept closing beyond that DOF value.
  for (int d = 1; d <= 3; ++d) {
    ASSERT_TRUE(r.breakaway_at[d].has_value()) << hand_.dofs()[d].name;
    EXPECT_GT(r.final_dofs(d), *r.breakaway_at[d] + 0.05);
    EXPECT_LT(r.final_dofs(d), hand_.dofs()[d].max);
  }
  const Eigen::VectorXd replay = hand_.JointValues(r.final_dofs, r.breakaway_at);
  EXPECT_LT((replay - r.final_joints).cwiseAbs().maxCoeff(), 1e-9);
  // Every finger stopped at contact, not inside: a gap of 0.05 .. 0.1 mm.
  std::vector<Primitive> prims;
  sim.Primitives(palm, r.final_joints, &prims, nullptr);
  const double gap = object_.collider().Closest(prims).distance;
  EXPECT_LE(gap, 1e-4);
  EXPECT_GT(gap, 0.0);
  ExpectNoLinkInside(hand_, palm, r.final_joints);
}

TEST_F(BarrettOnCylinder, FingersRunToTheirLimitWhenNothingIsThere) {
  const GraspSimulator sim(hand_, object_, {});
  Eigen::Isometry3d far = PalmFacingCylinder(1e-4);
  far.translation() += Vector3d(0, 0, 1.0);  // a metre above the cylinder
  const AutoGraspResult r = sim.Run(far, open_);
  ASSERT_FALSE(r.pregrasp_collides);
  EXPECT_TRUE(r.contacts.empty());
  EXPECT_EQ(r.quality.state, ClosureState::kNoContacts);
  for (int d = 1; d <= 3; ++d) {
    EXPECT_NEAR(r.final_dofs(d), hand_.dofs()[d].max, 1e-9);
    EXPECT_FALSE(r.breakaway_at[d].has_value());
  }
  EXPECT_EQ(r.final_dofs(0), 0.0);  // the spread does not close
}

TEST_F(BarrettOnCylinder, FingersBeyondTheEndCloseOnAirToTheirLimit) {
  // Palm x is the cylinder's axis: moved 2 cm past the top cap, finger 1 (palm x = +25 mm) and
  // the thumb (x = 0, 24.8 mm wide) are beyond the cap, finger 2 (x = -25 mm) beside the side.
  const GraspSimulator sim(hand_, object_, {});
  Eigen::Isometry3d palm = PalmFacingCylinder(1e-4);
  palm.translation().z() = kHeight / 2 + 0.02;
  const AutoGraspResult r = sim.Run(palm, open_);
  ASSERT_FALSE(r.pregrasp_collides);
  std::set<std::string> links;
  for (const auto& c : r.contacts) links.insert(hand_.links()[c.link].name);
  EXPECT_TRUE(links.count("f2_distal") || links.count("f2_proximal"));
  for (const char* other : {"f1_proximal", "f1_distal", "f3_proximal", "f3_distal"})
    EXPECT_FALSE(links.count(other)) << other;
  EXPECT_NEAR(r.final_dofs(1), hand_.dofs()[1].max, 1e-9);
  EXPECT_NEAR(r.final_dofs(3), hand_.dofs()[3].max, 1e-9);
  EXPECT_LT(r.final_dofs(2), hand_.dofs()[2].max - 0.05);
  ExpectNoLinkInside(hand_, palm, r.final_joints);
}

TEST_F(BarrettOnCylinder, PregraspInCollisionIsRejected) {
  const GraspSimulator sim(hand_, object_, {});
  const AutoGraspResult r = sim.Run(PalmFacingCylinder(-0.005), open_);
  EXPECT_TRUE(r.pregrasp_collides);
  EXPECT_TRUE(r.contacts.empty());
}

TEST(AutoGrasp, ParallelJawStopsOnTheTwoFacesOfABox) {
  const HandModel hand = LoadHand("parallel_jaw");
  const GraspObject box(MakeBox(Vector3d(0.04, 0.06, 0.06)));
  AutoGraspOptions options;
  options.quality.mu = 1.0;
  const GraspSimulator sim(hand, box, options);
  // Palm 5 mm above the top face, approaching down (-z), jaws along x.
  Eigen::Isometry3d palm = Eigen::Isometry3d::Identity();
  palm.linear() = Eigen::AngleAxisd(std::numbers::pi, Vector3d::UnitX()).toRotationMatrix();
  palm.translation() = Vector3d(0, 0, 0.03 + 0.045);  // pads (15..55 mm) reach 1 cm down the sides
  const AutoGraspResult r = sim.Run(palm, Eigen::VectorXd::Zero(1));
  ASSERT_FALSE(r.pregrasp_collides);
  // Each finger travels (85 - 40) / 2 mm; the DOF is the gap closed, 45 mm.
  EXPECT_NEAR(r.final_dofs(0), 0.045, 2e-4);
  ASSERT_GE(r.contacts.size(), 2u);
  bool plus = false, minus = false;
  for (const auto& c : r.contacts) {
    EXPECT_NEAR(std::abs(c.contact.point.x()), 0.02, 1e-6);
    EXPECT_NEAR(std::abs(c.contact.normal.x()), 1.0, 1e-3);
    // Inward: the +x face's normal points to -x.
    EXPECT_LT(c.contact.normal.x() * c.contact.point.x(), 0);
    plus |= c.contact.point.x() > 0;
    minus |= c.contact.point.x() < 0;
  }
  EXPECT_TRUE(plus && minus);
}

TEST(Planner, FindsDistinctForceClosureGraspsOfTheMugDeterministically) {
  CAPGRASP_REQUIRE_SHARED_DATA("ycb/025_mug/model.obj");
  const HandModel hand = LoadHand("barrett");
  const GraspObject mug(LoadMesh(testing::SharedData() / "ycb/025_mug/model.obj"));
  PlannerOptions options;
  options.max_grasps = 6;
  options.max_trials = 120;
  options.max_evaluations = 24;
  options.seed = 7;
  const PlanResult a = PlanGrasps(hand, mug, options);
  const PlanResult b = PlanGrasps(hand, mug, options);
  ASSERT_GE(a.grasps.size(), 5u) << a.trials << " trials, " << a.candidates << " candidates";
  ASSERT_EQ(a.grasps.size(), b.grasps.size());
  for (std::size_t i = 0; i < a.grasps.size(); ++i) {
    EXPECT_EQ(a.grasps[i].result.quality.state, ClosureState::kClosed);
    EXPECT_GT(a.grasps[i].result.quality.epsilon, 0);
    if (i > 0) {
      EXPECT_GE(a.grasps[i - 1].result.quality.epsilon, a.grasps[i].result.quality.epsilon);
    }
    // The stored epsilon is qhull's (with the volume); the expanding polytope, which the static
    // analysis uses by default, gives the same on these real contacts without falling back.
    std::vector<GraspContact> contacts;
    for (const auto& hc : a.grasps[i].result.contacts) contacts.push_back(hc.contact);
    const auto fast = ExpandingPolytopeEpsilon(
        ContactWrenches(contacts, mug.center_of_mass(), mug.torque_radius()));
    EXPECT_EQ(fast.status, ExpandingPolytopeResult::Status::kClosed) << "grasp " << i;
    EXPECT_NEAR(fast.epsilon, a.grasps[i].result.quality.epsilon, 1e-9) << "grasp " << i;
    EXPECT_TRUE(a.grasps[i].palm_pose.isApprox(b.grasps[i].palm_pose, 0));
    EXPECT_EQ(a.grasps[i].result.quality.epsilon, b.grasps[i].result.quality.epsilon);
    EXPECT_EQ(a.grasps[i].result.final_dofs, b.grasps[i].result.final_dofs);
    for (std::size_t j = 0; j < i; ++j) {
      const bool distinct =
          (a.grasps[i].palm_pose.translation() - a.grasps[j].palm_pose.translation()).norm() >=
              options.min_translation ||
          RotationDistance(a.grasps[i].palm_pose, a.grasps[j].palm_pose) >= options.min_rotation;
      EXPECT_TRUE(distinct) << i << " vs " << j;
    }
  }
  // Another seed, other grasps.
  options.seed = 8;
  const PlanResult c = PlanGrasps(hand, mug, options);
  ASSERT_FALSE(c.grasps.empty());
  EXPECT_FALSE(c.grasps[0].palm_pose.isApprox(a.grasps[0].palm_pose, 1e-6));
}

TEST(Planner, EnoughCandidatesStopsTheTrialsOnAPrefixOfTheFullRun) {
  CAPGRASP_REQUIRE_SHARED_DATA("ycb/025_mug/model.obj");
  const HandModel hand = LoadHand("barrett");
  const GraspObject mug(LoadMesh(testing::SharedData() / "ycb/025_mug/model.obj"));
  PlannerOptions options;
  options.max_grasps = 4;
  options.max_trials = 120;
  options.max_evaluations = 16;
  options.seed = 7;
  const PlanResult full = PlanGrasps(hand, mug, options);
  ASSERT_GT(full.candidates, 10) << full.trials << " trials";
  options.enough_candidates = 10;
  const PlanResult early = PlanGrasps(hand, mug, options);
  // Each trial adds at most one candidate: the run stops on the 10th, after fewer trials.
  EXPECT_EQ(early.candidates, 10);
  EXPECT_LT(early.trials, full.trials);
  EXPECT_LE(early.misses, full.misses);
  ASSERT_FALSE(early.grasps.empty());
  for (const auto& g : early.grasps) EXPECT_EQ(g.result.quality.state, ClosureState::kClosed);
  // Its candidates are the full run's first ones: stopping at the full run's own count changes
  // nothing.
  options.enough_candidates = full.candidates;
  const PlanResult same = PlanGrasps(hand, mug, options);
  ASSERT_EQ(same.grasps.size(), full.grasps.size());
  for (std::size_t i = 0; i < same.grasps.size(); ++i)
    EXPECT_EQ(same.grasps[i].result.quality.epsilon, full.grasps[i].result.quality.epsilon);
  options.enough_candidates = 3;  // fewer than max_grasps
  EXPECT_THROW(PlanGrasps(hand, mug, options), Error);
}

TEST(Planner, EpsilonUpperBoundIsAnUpperBound) {
  // Sphere with 4 tetrahedral contacts, mu 0.5: epsilon 0.3430275 (grasp-quality.md).
  std::vector<GraspContact> contacts;
  for (const Vector3d& d :
       {Vector3d(1, 1, 1), Vector3d(1, -1, -1), Vector3d(-1, 1, -1), Vector3d(-1, -1, 1)})
    contacts.push_back({d.normalized(), -d.normalized()});
  const auto w = ContactWrenches(contacts, Vector3d::Zero(), 1.0);
  const double bound = EpsilonUpperBound(w);
  EXPECT_GE(bound, 0.3430275 - 1e-9);
  EXPECT_LT(bound, 0.3430275 * 1.25);
  // Two antipodal contacts are not in closure: the bound proves it (<= 0).
  const std::vector<GraspContact> two = {{Vector3d(1, 0, 0), Vector3d(-1, 0, 0)},
                                         {Vector3d(-1, 0, 0), Vector3d(1, 0, 0)}};
  EXPECT_LE(EpsilonUpperBound(ContactWrenches(two, Vector3d::Zero(), 1.0)), 1e-9);
}

}  // namespace
}  // namespace capgrasp
