// Approach-to-contact (transfer.h): grasps planned on a cylinder, carried unchanged onto a
// thicker one (they start inside it: the direct test fails for collision) and onto a thinner one
// (they stand off it), close again once the hand backs off and moves in until it touches; the
// model's own grasps still close; a hand aimed past the object runs out of travel; bad options
// are refused.
#include "capgrasp/grasp/transfer.h"

#include <gtest/gtest.h>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/grasp/planner.h"
#include "capgrasp/hand/hand_model.h"
#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

struct Counts {
  int collides = 0, closed = 0, touched = 0;
};

Counts RunAll(const GraspSimulator& sim,
              const std::vector<PlannedGrasp>& grasps,
              bool approach,
              double backoff = 0.03) {
  Counts c;
  TransferOptions options;
  options.backoff_m = backoff;
  for (const auto& g : grasps) {
    const TransferResult r = approach
                                 ? ApproachToContact(sim, g.palm_pose, g.pregrasp_dofs, options)
                                 : DirectTest(sim, g.palm_pose, g.pregrasp_dofs);
    c.collides += r.start_collides;
    c.closed += !r.start_collides && r.result.quality.state == ClosureState::kClosed;
    c.touched += r.touched;
  }
  return c;
}

class TransferTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    hand_ = new HandModel(LoadHand("barrett"));
    own_ = new GraspObject(MakeCylinder(0.03, 0.16, 48));
    PlannerOptions options;
    options.max_grasps = 12;
    options.max_trials = 240;
    options.max_evaluations = 48;
    options.seed = 3;
    grasps_ = new std::vector<PlannedGrasp>(PlanGrasps(*hand_, *own_, options).grasps);
  }
  static void TearDownTestSuite() {
    delete grasps_;
    delete own_;
    delete hand_;
  }
  static AutoGraspOptions Quality() {
    AutoGraspOptions o;
    o.evaluate_quality = true;
    return o;
  }
  static HandModel* hand_;
  static GraspObject* own_;
  static std::vector<PlannedGrasp>* grasps_;
};
HandModel* TransferTest::hand_ = nullptr;
GraspObject* TransferTest::own_ = nullptr;
std::vector<PlannedGrasp>* TransferTest::grasps_ = nullptr;

TEST_F(TransferTest, OwnGraspsStillClose) {
  ASSERT_GE(grasps_->size(), 8u);
  const GraspSimulator sim(*hand_, *own_, Quality());
  const Counts direct = RunAll(sim, *grasps_, false);
  const Counts approach = RunAll(sim, *grasps_, true);
  const int n = static_cast<int>(grasps_->size());
  EXPECT_EQ(direct.closed, n);  // the planner kept closed grasps only
  EXPECT_EQ(approach.collides, 0);
  EXPECT_GE(approach.closed, n - 2) << "of " << n;
  EXPECT_EQ(approach.touched, n);
}

TEST_F(TransferTest, AThickerNeighbourNeedsTheApproach) {
  // 1 cm thicker: grasps whose palm or fingers touched the 3 cm cylinder start inside it.
  const GraspObject thicker(MakeCylinder(0.04, 0.16, 48));
  const GraspSimulator sim(*hand_, thicker, Quality());
  const Counts direct = RunAll(sim, *grasps_, false);
  const Counts approach = RunAll(sim, *grasps_, true);
  const int n = static_cast<int>(grasps_->size());
  EXPECT_GE(direct.collides, n / 2) << "of " << n;
  EXPECT_LE(approach.collides, 1) << "of " << n;
  EXPECT_GE(approach.closed, direct.closed + n / 3) << "direct " << direct.closed << " of " << n;
  // Without a back-off the approach is the direct test for a hand in collision.
  EXPECT_EQ(RunAll(sim, *grasps_, true, 0.0).collides, direct.collides);
}

TEST_F(TransferTest, AThinnerNeighbourIsReachedByMovingIn) {
  const GraspObject thinner(MakeCylinder(0.02, 0.16, 48));
  const GraspSimulator sim(*hand_, thinner, Quality());
  const Counts direct = RunAll(sim, *grasps_, false);
  const Counts approach = RunAll(sim, *grasps_, true);
  EXPECT_EQ(approach.collides, 0);
  EXPECT_GE(approach.touched, static_cast<int>(grasps_->size()) - 1);
  EXPECT_GE(approach.closed, direct.closed);
}

TEST_F(TransferTest, AHandAimedPastTheObjectRunsOutOfTravel) {
  const GraspSimulator sim(*hand_, *own_, Quality());
  // Palm 0.5 m off to the side, approaching along +z: nothing on its way.
  Eigen::Isometry3d palm = Eigen::Isometry3d::Identity();
  palm.translation() = Eigen::Vector3d(0.5, 0, 0);
  const TransferResult r = ApproachToContact(sim, palm, hand_->DofMin());
  EXPECT_FALSE(r.touched);
  EXPECT_FALSE(r.start_collides);
  EXPECT_DOUBLE_EQ(r.travel_m, TransferOptions{}.max_travel_m);
  EXPECT_TRUE(r.result.contacts.empty());
  EXPECT_EQ(r.result.quality.state, ClosureState::kNoContacts);
}

TEST(Transfer, BadOptionsAreRefused) {
  TransferOptions o;
  o.backoff_m = -0.01;
  EXPECT_THROW(o.Validate(), Error);
  o = {};
  o.max_travel_m = 0;
  EXPECT_THROW(o.Validate(), Error);
  o = {};
  o.approach_gap_m = 0;
  EXPECT_THROW(o.Validate(), Error);
}

}  // namespace
}  // namespace capgrasp
