// The neighbours and cross-test computations on known inputs: eq. 2 at 4 pi is the Jaccard
// distance of the ORed view bags, nearest first, ties by model id, the model itself never its
// own neighbour; idf weighs a word every model shares at 0; the nearest instance by radius; a
// grasp carried by an alignment and between scales; a whole model aligned onto itself moved by
// a known pose.
#include "capgrasp/release/neighbours.h"

#include <gtest/gtest.h>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/release/crosstests.h"
#include "capgrasp/util/error.h"

namespace capgrasp::release {
namespace {

// 60 view bags of 8 words whose OR is `words` (view v holds words[v % n]).
std::vector<Bag> ViewBags(const std::vector<int>& words) {
  std::vector<Bag> bags(kNumViews, Bag(8));
  for (int v = 0; v < kNumViews; ++v) bags[v].Set(words[v % words.size()]);
  return bags;
}

TEST(Neighbours, JaccardAtFourPiNearestFirstTiesByModelId) {
  // Caps: 10 {0,1,2,3}, 20 {0,1,2}, 30 {0,1,2,4}, 40 {5,6}.
  const std::vector<std::int64_t> ids = {10, 20, 30, 40};
  const std::vector<std::vector<Bag>> bags = {
      ViewBags({0, 1, 2, 3}), ViewBags({0, 1, 2}), ViewBags({0, 1, 2, 4}), ViewBags({5, 6})};
  NeighbourOptions options;
  options.count = 2;
  const NeighbourIndex index(ids, bags, options);
  // From 10: 20 at 1/4, 30 at 2/5; 40 at 1.
  auto n = index.Nearest(10);
  ASSERT_EQ(n.size(), 2u);
  EXPECT_EQ(n[0].model_id, 20);
  EXPECT_DOUBLE_EQ(n[0].distance, 0.25);
  EXPECT_EQ(n[1].model_id, 30);
  EXPECT_DOUBLE_EQ(n[1].distance, 0.4);
  // From 20: 10 and 30 both at 1/4: the lower id first.
  n = index.Nearest(20);
  ASSERT_EQ(n.size(), 2u);
  EXPECT_EQ(n[0].model_id, 10);
  EXPECT_EQ(n[1].model_id, 30);
  EXPECT_DOUBLE_EQ(n[0].distance, n[1].distance);
  // Fewer models than asked for: all the others.
  options.count = 20;
  const NeighbourIndex all(ids, bags, options);
  n = all.Nearest(40);
  ASSERT_EQ(n.size(), 3u);
  for (const auto& m : n) {
    EXPECT_NE(m.model_id, 40);
    EXPECT_DOUBLE_EQ(m.distance, 1.0);
  }
  EXPECT_EQ(n[0].model_id, 10);
  EXPECT_THROW(index.Nearest(99), Error);
}

TEST(Neighbours, IdfIgnoresAWordEveryModelHas) {
  // Word 7 in every cap weighs log(4/4) = 0: 10 {7, 0} and 20 {7, 1} share nothing that counts.
  const std::vector<std::int64_t> ids = {10, 20, 30, 40};
  const std::vector<std::vector<Bag>> bags = {
      ViewBags({7, 0}), ViewBags({7, 1}), ViewBags({7, 0, 2}), ViewBags({7, 3})};
  NeighbourOptions options;
  options.distance = NeighbourDistance::kIdf;
  const auto n = NeighbourIndex(ids, bags, options).Nearest(10);
  ASSERT_EQ(n.size(), 3u);
  EXPECT_EQ(n[0].model_id, 30);
  EXPECT_LT(n[0].distance, 1.0);
  EXPECT_DOUBLE_EQ(n[1].distance, 1.0);
  // The paper's distance counts word 7: 20 at 2/3 is nearer than with idf.
  options.distance = NeighbourDistance::kPaper;
  const auto p = NeighbourIndex(ids, bags, options).Nearest(10);
  EXPECT_EQ(p[0].model_id, 30);
  EXPECT_DOUBLE_EQ(p[1].distance, 2.0 / 3.0);
  EXPECT_EQ(ParseNeighbourDistance("idf"), NeighbourDistance::kIdf);
  EXPECT_THROW(ParseNeighbourDistance("cosine"), Error);
}

TEST(Neighbours, BadInputsAreRefused) {
  NeighbourOptions options;
  EXPECT_THROW(NeighbourIndex({2, 1}, {ViewBags({0}), ViewBags({1})}, options), Error);
  EXPECT_THROW(NeighbourIndex({1}, {std::vector<Bag>(3, Bag(8))}, options), Error);
  EXPECT_THROW(NeighbourIndex({1, 2}, {ViewBags({0})}, options), Error);
  options.count = 0;
  EXPECT_THROW(options.Validate(), Error);
}

TEST(CrossTests, NearestInstanceAndCarriedPoses) {
  std::vector<store::InstanceRecord> instances = {
      {11, 1, 0.75, 0.075}, {12, 1, 1.0, 0.1}, {13, 1, 1.25, 0.125}, {14, 1, 1.5, 0.15}};
  EXPECT_EQ(NearestInstance(instances, 0.1), 1u);
  EXPECT_EQ(NearestInstance(instances, 0.01), 0u);
  EXPECT_EQ(NearestInstance(instances, 0.1125), 1u);  // a tie: the first
  EXPECT_EQ(NearestInstance(instances, 9.0), 3u);
  EXPECT_THROW(NearestInstance({}, 0.1), Error);

  Eigen::Isometry3d palm = Eigen::Isometry3d::Identity();
  palm.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).toRotationMatrix();
  palm.translation() = Eigen::Vector3d(0.2, 0, 0.1);
  Eigen::Isometry3d j_to_i = Eigen::Isometry3d::Identity();
  j_to_i.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  j_to_i.translation() = Eigen::Vector3d(0.01, 0.02, 0.03);
  // Same scale: the pose in j's frame, mapped back by the alignment, is the pose in i's.
  const Eigen::Isometry3d in_j = CarryPose(palm, 1.0, j_to_i, 1.0);
  EXPECT_TRUE((j_to_i * in_j).isApprox(palm, 1e-12));
  // Scale 2 on i, 1 on j: the palm origin halves in j's unit frame, the orientation is kept.
  const Eigen::Isometry3d half = CarryPose(palm, 2.0, j_to_i, 1.0);
  EXPECT_TRUE(half.linear().isApprox(in_j.linear(), 1e-12));
  EXPECT_TRUE((j_to_i * half.translation()).isApprox(palm.translation() / 2, 1e-12));
  // Both at 1.5: the origin scales through the unit frames and back.
  const Eigen::Isometry3d both = CarryPose(palm, 1.5, j_to_i, 1.5);
  EXPECT_TRUE(
      both.translation().isApprox(1.5 * (j_to_i.inverse() * (palm.translation() / 1.5)), 1e-12));
}

TEST(Neighbours, AWholeModelAlignsOntoItselfMoved) {
  // An L-shaped block (no symmetry), and the same block moved by a known pose.
  Mesh l = MakeBox({0.1, 0.02, 0.02});
  Mesh arm = MakeBox({0.02, 0.06, 0.02});
  arm.Transform(Eigen::Affine3d(Eigen::Translation3d(0.04, 0.02, 0)));
  l.Append(arm);
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  truth.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  truth.translation() = Eigen::Vector3d(0.05, -0.02, 0.01);
  Mesh moved = l;
  moved.Transform(Eigen::Affine3d(truth.matrix()));
  EmbreeDevice device("threads=1");
  std::vector<Eigen::Vector3d> dirs(ViewDirections().begin(), ViewDirections().end());
  const auto a = align::PrepareModel(device, l, ComputeMeshStats(l), dirs, {});
  const auto b = align::PrepareModel(device, moved, ComputeMeshStats(moved), dirs, {});
  // The neighbour (a) onto the model (b): the transform is the known pose.
  const NeighbourAlignment r = AlignNeighbour(b, NeighbourSource(a, 4 * 3.14159265358979));
  EXPECT_TRUE(r.transform.linear().isApprox(truth.linear(), 1e-2));
  EXPECT_LT((r.transform.translation() - truth.translation()).norm(), 1e-3);
  EXPECT_LT(r.residual_m, 5e-4);
  EXPECT_GT(r.inlier_fraction, 0.75);
}

}  // namespace
}  // namespace capgrasp::release
