// The crosstests computation with the dynamic analysis (CrossTestOptions::analysis): a grasp of
// one cylinder carried onto an identical cylinder closes by approach-to-contact and the static
// test, and by the dynamic test from the same pose with its own (dynamic) epsilon; the object is
// free to move, so a grasp whose palm is off centre, which the static test cannot close, can
// close dynamically. The release records the analysis only when it is not static.
#include "capgrasp/release/crosstests.h"

#include <gtest/gtest.h>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/release/builder.h"
#include "capgrasp/store/release_parameters.h"
#include "capgrasp/util/error.h"

namespace capgrasp::release {
namespace {

using Eigen::Isometry3d;
using Eigen::Vector3d;

// The palm approaching the z-axis cylinder (radius 3 cm) from +x, `gap` off its side, moved
// `side` along its own y (across the thumb-to-fingers line).
Isometry3d PalmBesideCylinder(double gap, double side) {
  Isometry3d palm = Isometry3d::Identity();
  palm.linear().col(0) = Vector3d::UnitZ();
  palm.linear().col(1) = Vector3d::UnitY();
  palm.linear().col(2) = -Vector3d::UnitX();
  palm.translation() = Vector3d(0.03 + gap, 0, 0) + palm.linear() * Vector3d(0, side, 0);
  return palm;
}

CrossTestInput CylinderOntoCylinder(const std::vector<double>& sides) {
  auto mesh = std::make_shared<const Mesh>(MakeCylinder(0.03, 0.2, 96));
  CrossTestInput in;
  in.model_id = 1;
  in.instances = {{11, 1, 1.0, 0.106}};
  for (std::size_t k = 0; k < sides.size(); ++k) {
    store::StoredGrasp g;
    g.instance_id = 11;
    g.rank = static_cast<int>(k);
    g.grasp.palm_pose = PalmBesideCylinder(0.005, sides[k]);
    g.grasp.pregrasp_dofs = Eigen::VectorXd::Zero(4);
    in.grasps.push_back(g);
  }
  in.targets.push_back({0, Isometry3d::Identity(), mesh, {{21, 2, 1.0, 0.106}}});
  // A flat square where the cylinder's side was: an open mesh whose hull has no volume.
  Mesh flat;
  flat.vertices = {{0.03f, -0.05f, -0.05f},
                   {0.03f, 0.05f, -0.05f},
                   {0.03f, 0.05f, 0.05f},
                   {0.03f, -0.05f, 0.05f}};
  flat.triangles = {{0, 1, 2}, {0, 2, 3}};
  in.targets.push_back(
      {1, Isometry3d::Identity(), std::make_shared<const Mesh>(flat), {{31, 3, 1.0, 0.07}}});
  return in;
}

TEST(CrossTestsDynamic, RecordsTheDynamicOutcomeOfEachCarriedGrasp) {
  const HandModel hand = LoadHand("barrett");
  const CrossTestInput in = CylinderOntoCylinder({0.0, 0.012});
  CrossTestOptions options;
  options.neighbours = 2;
  const auto s = CrossTestModel(hand, in, options);
  options.analysis = GraspAnalysis::kDynamic;
  const auto d = CrossTestModel(hand, in, options);
  ASSERT_EQ(s.size(), 4u);  // sorted by (instance, rank, target): cylinder 21, then flat 31
  ASSERT_EQ(d.size(), 2u);  // the flat target has no mass: not tested dynamically
  EXPECT_EQ(s[1].target_instance_id, 31);
  for (const auto& r : d) EXPECT_EQ(r.target_instance_id, 21);
  // Centred: both close; the dynamic epsilon is the dynamic test's own.
  EXPECT_EQ(s[0].state, static_cast<int>(ClosureState::kClosed));
  EXPECT_EQ(d[0].state, static_cast<int>(ClosureState::kClosed));
  EXPECT_GT(d[0].epsilon, 0.0);
  EXPECT_NE(d[0].epsilon, s[0].epsilon);
  // The direct test stays static; the approach is the same.
  EXPECT_EQ(d[0].direct_state, s[0].direct_state);
  EXPECT_EQ(d[0].approach_m, s[0].approach_m);
  // Off centre by 12 mm: the fingers push the free cylinder into the hand.
  EXPECT_EQ(d[1].state, static_cast<int>(ClosureState::kClosed)) << "static " << s[2].state;
  EXPECT_NE(d[1].epsilon, s[2].epsilon);
}

TEST(CrossTestsDynamic, TheAnalysisIsARecordedReleaseParameter) {
  BuildOptions options;
  const std::string plain = ParametersJson(options);
  EXPECT_EQ(plain.find("analysis"), std::string::npos) << plain;
  options.crosstest_analysis = GraspAnalysis::kDynamic;
  const std::string dynamic = ParametersJson(options);
  EXPECT_NE(dynamic.find("\"analysis\":\"dynamic\""), std::string::npos) << dynamic;
  EXPECT_EQ(store::ReleaseParameters::FromJson(dynamic).crosstests.analysis, "dynamic");
  EXPECT_EQ(store::ReleaseParameters::FromJson(plain).crosstests.analysis, "static");
  std::string bad = dynamic;
  bad.replace(bad.find("\"dynamic\""), 9, "\"wobbly\"");
  EXPECT_THROW(store::ReleaseParameters::FromJson(bad), Error);
  EXPECT_THROW(ParseGraspAnalysis("wobbly", "--crosstest-analysis"), Error);
}

}  // namespace
}  // namespace capgrasp::release
