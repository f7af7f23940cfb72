// The pipeline's own pieces: the scan check (points inside the hand's links), option checks,
// and the release options read back from a release's parameters.
#include "capgrasp/plan/pipeline.h"

#include <gtest/gtest.h>

#include "capgrasp/hand/hand_model.h"
#include "capgrasp/plan/release_reader.h"
#include "capgrasp/store/release_parameters.h"

namespace capgrasp::plan {
namespace {

TEST(ScanCheck, CountsPointsDeepInsideALinkOnly) {
  const HandModel hand = LoadHand("barrett");
  const Eigen::VectorXd open = hand.JointValues(hand.DofMin());
  Eigen::Isometry3d palm = Eigen::Isometry3d::Identity();
  palm.translation() = Eigen::Vector3d(0.3, -0.2, 0.5);
  // The palm link's first collision shape, its centre in the world.
  const int p = hand.palm_link();
  ASSERT_FALSE(hand.links()[p].collision.empty());
  const auto& shape = hand.links()[p].collision.front();
  const Eigen::Vector3d inside =
      palm * hand.LinkPosesFromJoints(open)[p] * shape.pose.translation();
  const std::vector<Eigen::Vector3d> points = {
      inside, inside + Eigen::Vector3d(1, 0, 0), inside + Eigen::Vector3d(0, 0, -2)};
  EXPECT_EQ(ScanPointsInsideHand(hand, palm, open, points, 0.0), 1);
  // Deeper than the shape is thick: nothing counts.
  EXPECT_EQ(ScanPointsInsideHand(hand, palm, open, points, 1.0), 0);
  // Moved away with the palm: the points are outside.
  palm.translation() += Eigen::Vector3d(0, 0, 1);
  EXPECT_EQ(ScanPointsInsideHand(hand, palm, open, points, 0.0), 0);
}

TEST(PlanOptions, RejectsBadFields) {
  PlanOptions o;
  EXPECT_NO_THROW(o.Validate());
  o.k = 0;
  EXPECT_THROW(o.Validate(), Error);
  o = {};
  o.top_n = 0;
  EXPECT_THROW(o.Validate(), Error);
  o = {};
  o.workspace = WorkspaceBox{{0, 0, 0}, {1, 0, 1}};
  EXPECT_THROW(o.Validate(), Error);
  o = {};
  o.scan_penetration_m = std::nan("");
  EXPECT_THROW(o.Validate(), Error);
  o = {};
  o.neighbour_ids = {4, 7, 4};
  try {
    o.Validate();
    FAIL() << "a repeated neighbour was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("repeats model 4"), std::string::npos) << e.what();
  }
  o.neighbour_ids.assign(65, 0);
  for (int i = 0; i < 65; ++i) o.neighbour_ids[i] = i;
  EXPECT_THROW(o.Validate(), Error);
  o = {};
  o.transfer.backoff_m = -1;
  EXPECT_THROW(o.Validate(), Error);
  o = {};
  EXPECT_TRUE(o.verify.has_value());  // verification is the default
  o.verify = align::VerifyOptions{};
  o.verify->top_k = 0;
  try {
    o.Validate();
    FAIL() << "verify top_k 0 was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("top_k"), std::string::npos) << e.what();
  }
  o.verify.reset();
  EXPECT_NO_THROW(o.Validate());
}

TEST(QueryOptionsForRelease, ReadsTheRecordedParameters) {
  store::ReleaseParameters p;
  p.framing = Framing::kSilhouette;
  p.distance_factor = 2.5;
  p.canonical.size = 128;
  p.sift.contrast_threshold = 0.02;
  std::string note;
  const QueryCapOptions o = QueryOptionsForRelease(p.ToJson(), &note);
  EXPECT_EQ(o.framing, Framing::kSilhouette);
  EXPECT_DOUBLE_EQ(o.sphere_distance_factor, 2.5);
  EXPECT_EQ(o.canonical.size, 128);
  EXPECT_DOUBLE_EQ(o.sift.contrast_threshold, 0.02);
  EXPECT_NE(note.find("silhouette"), std::string::npos);
}

TEST(QueryOptionsForRelease, RefusesParametersWithoutTheirKeys) {
  // A release that does not record its parameters is not read with defaults.
  try {
    QueryOptionsForRelease("{}", nullptr);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("release parameters.scales"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace capgrasp::plan
