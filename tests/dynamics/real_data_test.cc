// A grasp that static analysis rejects only because the object must shift into the hand, and
// that closes dynamically, found on real data (YCB 006_mustard_bottle, the planner's best grasp
// of the YCB release with its palm shifted 10 mm along the palm's y axis, from
// bench/dynamics_bench.cc): statically the fingers close on the bottle where it stands and
// the contacts are not in force closure; dynamically the fingers push it about 3 mm and turn it
// in the hand, where they close in force closure (epsilon 0.118). Skips without ../shared/data.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "capgrasp/dynamics/dynamic_grasp.h"
#include "capgrasp/geometry/load.h"
#include "capgrasp/grasp/autograsp.h"
#include "capgrasp/hand/hand_model.h"
#include "test_support.h"

namespace capgrasp {
namespace {

TEST(DynamicRealData, MustardBottleRejectedStaticallyClosesDynamically) {
  CAPGRASP_REQUIRE_SHARED_DATA("ycb/006_mustard_bottle/model.obj");
  const HandModel hand = LoadHand("barrett");
  MeshLoadOptions load;
  load.units = LengthUnit::kMetre;
  const GraspObject object(
      LoadMesh(testing::SharedData() / "ycb/006_mustard_bottle/model.obj", load));
  Eigen::Isometry3d palm = Eigen::Isometry3d::Identity();
  palm.linear() =
      Eigen::Quaterniond(
          -0.4167099419837267, -0.5986575612552139, -0.29015483694661937, 0.6194934375765089)
          .normalized()
          .toRotationMatrix();
  palm.translation() =
      Eigen::Vector3d(0.02028078073792008, 0.008291262404002051, 0.07176840321850485);
  Eigen::VectorXd pregrasp(4);
  pregrasp << 0.930564593217615, 0.0, 0.0, 0.0;

  AutoGraspOptions static_options;
  static_options.quality.mu = 0.5;
  const AutoGraspResult s = GraspSimulator(hand, object, static_options).Run(palm, pregrasp);
  ASSERT_FALSE(s.pregrasp_collides);
  EXPECT_NE(s.quality.state, ClosureState::kClosed);

  DynamicGraspOptions options;
  options.quality.mu = 0.5;
  options.mass.mass_kg = 0.603;  // the manifest's mass
  const DynamicGraspResult d = RunDynamicGrasp(hand, object, palm, pregrasp, options);
  EXPECT_EQ(d.outcome, DynamicOutcome::kForceClosure)
      << DynamicOutcomeName(d.outcome) << " " << d.error;
  EXPECT_GT(d.quality.epsilon, 0.05);
  EXPECT_GT(d.displacement_m, 0.002);  // it had to move (measured 3.1 mm)
}

}  // namespace
}  // namespace capgrasp
