// The pipeline's neighbour extension (PlanOptions::extend_k) and the scan check's demotion
// (ScanCheck::kDemote), run in-process on the servers' shared release and a scan of the
// left-out can.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "capgrasp/plan/pipeline.h"
#include "capgrasp/plan/release_reader.h"
#include "server_harness.h"

namespace capgrasp::testing {
namespace {

class PlanOptionsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    release_ = new plan::GraspRelease(plan::OpenReleaseFile(SharedRelease()));
    cache_ = new plan::ModelCache(*release_, std::size_t{1} << 30);
    for (DepthFrame& f : RenderFrames(Posed(LeftOutCan(), ObjectPose()),
                                      ObjectPose().linear() * Eigen::Vector3d(1, 0, 0.4)))
      images_.push_back({std::move(f), {}, {}});
  }
  static void TearDownTestSuite() {
    delete cache_;
    delete release_;
  }
  static plan::PlanResult Query(const plan::PlanOptions& o) {
    return plan::QueryGrasps(*release_, *cache_, images_, o);
  }
  static std::vector<std::int64_t> Models(const plan::PlanResult& r) {
    std::vector<std::int64_t> ids;
    for (const plan::Neighbour& n : r.neighbours)
      if (std::find(ids.begin(), ids.end(), n.model_id) == ids.end()) ids.push_back(n.model_id);
    return ids;
  }
  static double BestInlier(const plan::PlanResult& r) {
    double best = 0;
    for (const plan::Neighbour& n : r.neighbours) best = std::max(best, n.inlier_fraction);
    return best;
  }
  static void ExpectSameNeighbour(const plan::Neighbour& a, const plan::Neighbour& b) {
    EXPECT_EQ(a.model_id, b.model_id);
    EXPECT_EQ(a.instance_id, b.instance_id);
    EXPECT_DOUBLE_EQ(a.inlier_fraction, b.inlier_fraction);
    EXPECT_TRUE(a.instance_from_world.isApprox(b.instance_from_world, 1e-12));
  }

  static plan::GraspRelease* release_;
  static plan::ModelCache* cache_;
  static std::vector<plan::ScanImage> images_;
};
plan::GraspRelease* PlanOptionsTest::release_ = nullptr;
plan::ModelCache* PlanOptionsTest::cache_ = nullptr;
std::vector<plan::ScanImage> PlanOptionsTest::images_;

TEST_F(PlanOptionsTest, APoorFitExtendsToTheNextModelsAsAskingForThemWould) {
  plan::PlanOptions o;
  o.top_n = 1000;
  o.extend_k = 0;
  const plan::PlanResult k3 = Query(o);
  ASSERT_EQ(Models(k3).size(), 3u);
  EXPECT_FALSE(k3.neighbours_extended);
  const double best = BestInlier(k3);
  ASSERT_GT(best, 0.0);
  ASSERT_LT(best, 1.0) << "a noisy scan of a can no stored model matches exactly";

  o.k = 5;
  const plan::PlanResult k5 = Query(o);
  ASSERT_EQ(Models(k5).size(), 5u);

  // Below the threshold: the first 3 models' alignments as before, then the next 2 of the
  // search, aligned as a request for 5 aligns them; the ranking draws on all of them.
  o.k = 3;
  o.extend_k = 5;
  o.extend_below_inlier = std::nextafter(best, 2.0);
  const plan::PlanResult extended = Query(o);
  EXPECT_TRUE(extended.neighbours_extended);
  ASSERT_EQ(extended.neighbours.size(), k5.neighbours.size());
  for (std::size_t i = 0; i < k5.neighbours.size(); ++i)
    ExpectSameNeighbour(extended.neighbours[i], k5.neighbours[i]);
  for (std::size_t i = 0; i < k3.neighbours.size(); ++i)
    ExpectSameNeighbour(extended.neighbours[i], k3.neighbours[i]);
  EXPECT_EQ(extended.candidates, k5.candidates);
  EXPECT_GT(extended.candidates, k3.candidates);

  // A fit at the threshold is not poor: nothing added.
  o.extend_below_inlier = best;
  const plan::PlanResult kept = Query(o);
  EXPECT_FALSE(kept.neighbours_extended);
  EXPECT_EQ(Models(kept), Models(k3));
  EXPECT_EQ(kept.candidates, k3.candidates);
}

TEST_F(PlanOptionsTest, DemotedGraspsFollowEveryClearOne) {
  plan::PlanOptions o;
  o.top_n = 1000;
  o.scan_check = plan::ScanCheck::kDrop;
  const plan::PlanResult dropped = Query(o);
  ASSERT_GT(dropped.dropped_by_scan_check, 0) << "the test needs grasps the check passes over";
  for (const plan::RankedGrasp& g : dropped.grasps) EXPECT_FALSE(g.collides_with_scan);

  o.scan_check = plan::ScanCheck::kDemote;
  const plan::PlanResult demoted = Query(o);
  EXPECT_EQ(demoted.dropped_by_scan_check, dropped.dropped_by_scan_check);
  ASSERT_EQ(demoted.grasps.size(),
            dropped.grasps.size() + static_cast<std::size_t>(dropped.dropped_by_scan_check));
  for (std::size_t i = 0; i < demoted.grasps.size(); ++i) {
    const plan::RankedGrasp& g = demoted.grasps[i];
    EXPECT_EQ(g.rank, static_cast<int>(i));
    if (i < dropped.grasps.size()) {  // the clear ones first, as kDrop returns them
      EXPECT_FALSE(g.collides_with_scan);
      EXPECT_EQ(g.neighbour, dropped.grasps[i].neighbour);
      EXPECT_EQ(g.grasp_rank, dropped.grasps[i].grasp_rank);
    } else {
      EXPECT_TRUE(g.collides_with_scan) << i;
    }
  }
  // With room for one more than the clear ones, the first demoted grasp fills it.
  o.top_n = static_cast<int>(dropped.grasps.size()) + 1;
  const plan::PlanResult one_more = Query(o);
  ASSERT_EQ(one_more.grasps.size(), dropped.grasps.size() + 1);
  EXPECT_TRUE(one_more.grasps.back().collides_with_scan);
  EXPECT_EQ(one_more.grasps.back().grasp_rank, demoted.grasps[dropped.grasps.size()].grasp_rank);
  EXPECT_EQ(one_more.grasps.back().neighbour, demoted.grasps[dropped.grasps.size()].neighbour);
}

TEST(PlanOptionsValidate, RejectsABadExtension) {
  plan::PlanOptions o;
  o.extend_k = -1;
  EXPECT_THROW(o.Validate(), Error);
  o.extend_k = 65;
  EXPECT_THROW(o.Validate(), Error);
  o.extend_k = 5;
  o.extend_below_inlier = 1.5;
  EXPECT_THROW(o.Validate(), Error);
  o.extend_below_inlier = std::nan("");
  EXPECT_THROW(o.Validate(), Error);
  o.extend_below_inlier = 0.25;
  EXPECT_NO_THROW(o.Validate());
}

}  // namespace
}  // namespace capgrasp::testing
