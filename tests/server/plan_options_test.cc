// The pipeline's neighbour extension (PlanOptions::extend_k), the scan check's demotion
// (ScanCheck::kDemote) and the grasps planned on the scan's hull (scan_grasps), run in-process on
// the servers' shared release and a scan of the left-out can.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "capgrasp/plan/pipeline.h"
#include "capgrasp/plan/release_reader.h"
#include "capgrasp/store/sqlite.h"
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
  o.scan_grasps = 0;  // the stored models only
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
  o.scan_grasps = 0;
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

TEST_F(PlanOptionsTest, ScanGraspsJoinAsOneMoreNeighbourWhenTheModelsFitPoorly) {
  plan::PlanOptions o;
  o.top_n = 1000;
  o.scan_grasps = 0;
  const plan::PlanResult stored = Query(o);
  const double best = BestInlier(stored);
  for (const plan::Neighbour& n : stored.neighbours) EXPECT_GE(n.model_id, 0);
  EXPECT_EQ(stored.scan_grasps, 0);

  // At the threshold the models fit well enough: nothing planned, the same answer.
  o.scan_grasps = 5;
  o.scan_grasps_below_inlier = best;
  const plan::PlanResult at = Query(o);
  EXPECT_EQ(at.scan_grasps, 0);
  EXPECT_EQ(at.neighbours.size(), stored.neighbours.size());
  EXPECT_EQ(at.grasps.size(), stored.grasps.size());

  // Above it: the scan's hull is the last neighbour, up to 5 grasps planned on it, ranked with
  // the stored models' by the same key (no cross-tests: (0 + 1) / (0 + 2) times its fit).
  o.scan_grasps_below_inlier = std::nextafter(best, 2.0);
  const plan::PlanResult with = Query(o);
  ASSERT_EQ(with.neighbours.size(), stored.neighbours.size() + 1);
  const plan::Neighbour& hull = with.neighbours.back();
  EXPECT_EQ(hull.model_id, -1);
  EXPECT_EQ(hull.name, "scan hull");
  // Seen from 22 degrees above its side, the can's symmetry plane is not the mirror's (which
  // faces the centre camera): part of the seen top lies inside the completed hull.
  EXPECT_GT(hull.inlier_fraction, 0.2);
  EXPECT_LT(hull.inlier_fraction, 1.0);
  ASSERT_GT(with.scan_grasps, 0) << with.scan_grasps_note;
  EXPECT_LE(with.scan_grasps, 5);
  EXPECT_EQ(with.candidates, stored.candidates + with.scan_grasps);
  int from_hull = 0;
  for (const plan::RankedGrasp& g : with.grasps)
    if (g.neighbour == static_cast<int>(with.neighbours.size()) - 1) {
      ++from_hull;
      EXPECT_EQ(g.crosstest_tested, 0);
      EXPECT_GT(g.own_epsilon, 0.0);
    }
  EXPECT_EQ(from_hull, with.scan_grasps);
  EXPECT_EQ(with.grasps.size(), stored.grasps.size() + static_cast<std::size_t>(from_hull));
  // The order is the ranking's over every candidate, the hull's among them.
  for (std::size_t i = 1; i < with.grasps.size(); ++i) {
    auto key = [&](const plan::RankedGrasp& g) {
      return plan::RankKey{g.crosstest_closed,
                           g.crosstest_tested,
                           with.neighbours[g.neighbour].inlier_fraction,
                           g.mean_epsilon};
    };
    if (with.grasps[i].collides_with_scan != with.grasps[i - 1].collides_with_scan) continue;
    EXPECT_FALSE(plan::RanksBefore(o.ranking, key(with.grasps[i]), key(with.grasps[i - 1]))) << i;
  }

  // More than the planner's default stop (40 candidates): the stop rises with the request.
  o.scan_grasps = 50;
  const plan::PlanResult many = Query(o);
  EXPECT_GT(many.scan_grasps, 0) << many.scan_grasps_note;
  EXPECT_LE(many.scan_grasps, 50);
}

TEST_F(PlanOptionsTest, AnExcludedModelIsNeverANeighbourAndAnUnknownOneIsRefused) {
  plan::PlanOptions o;
  o.scan_grasps = 0;
  const plan::PlanResult all = Query(o);
  ASSERT_FALSE(all.neighbours.empty());
  const std::int64_t first = all.neighbours.front().model_id;
  o.exclude_model_id = first;
  const plan::PlanResult without = Query(o);
  ASSERT_FALSE(without.neighbours.empty());
  for (const plan::Neighbour& n : without.neighbours) EXPECT_NE(n.model_id, first);
  o.exclude_model_id = 1 << 30;
  try {
    Query(o);
    FAIL() << "an unknown exclude_model_id was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("exclude_model_id"), std::string::npos) << e.what();
  }
}

TEST_F(PlanOptionsTest, TheReleasesFitPriorsCorrectTheVerifiedRanking) {
  // The shared release ran its priors stage: the served release holds its priors by model
  // index, answering the stored rows' means, the left-out model's scans taken away.
  const align::FitPriors* priors = release_->Priors(SolidAngle::kPi);
  ASSERT_NE(priors, nullptr);
  store::Database db(SharedRelease(), store::Database::Mode::kReadOnly);
  auto st = db.Prepare(
      "SELECT model_id, SUM(score_sum) / SUM(scans), SUM(scans) FROM fit_priors WHERE omega = "
      "'pi' GROUP BY 1");
  int checked = 0;
  while (st.Step()) {
    const plan::ModelInfo* info = release_->FindModel(st.Int(0));
    ASSERT_NE(info, nullptr);
    const int index = static_cast<int>(info - release_->models().data());
    if (st.Int(2) >= 3) {
      EXPECT_NEAR(priors->Mean(index), st.Double(1), 1e-12) << st.Int(0);
    }
    ++checked;
  }
  EXPECT_EQ(checked, static_cast<int>(release_->models().size()));
  auto own = db.Prepare(
      "SELECT p.model_id, SUM(p.score_sum) / SUM(p.scans), SUM(p.scans) FROM fit_priors p WHERE "
      "p.omega = 'pi' AND p.scan_model_id <> 1 GROUP BY 1 HAVING SUM(p.scans) >= 3");
  const int first = static_cast<int>(release_->FindModel(1) - release_->models().data());
  while (own.Step()) {
    const int index = static_cast<int>(release_->FindModel(own.Int(0)) - release_->models().data());
    EXPECT_NEAR(priors->Mean(index, first), own.Double(1), 1e-12) << own.Int(0);
  }
  // A query is corrected with a weight, not by default or without verification; the models
  // (all 8 kept) are the same, only their order may change.
  plan::PlanOptions o;
  o.scan_grasps = 0;
  o.k = 8;
  const plan::PlanResult plain = Query(o);
  EXPECT_FALSE(plain.hub_corrected);
  o.hub_weight = 0.1;
  const plan::PlanResult corrected = Query(o);
  EXPECT_TRUE(corrected.hub_corrected);
  std::vector<std::int64_t> a = Models(corrected), b = Models(plain);
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  EXPECT_EQ(a, b);
  o.hub_weight = 0.1;
  o.verify.reset();
  EXPECT_FALSE(Query(o).hub_corrected);
  o.hub_weight = -1;
  EXPECT_THROW(o.Validate(), Error);
}

TEST(PlanOptionsValidate, RejectsBadScanGrasps) {
  plan::PlanOptions o;
  o.scan_grasps = -1;
  EXPECT_THROW(o.Validate(), Error);
  o.scan_grasps = 101;
  EXPECT_THROW(o.Validate(), Error);
  o.scan_grasps = 5;
  o.scan_grasps_below_inlier = std::nan("");
  EXPECT_THROW(o.Validate(), Error);
  o.scan_grasps_below_inlier = 0.5;
  o.scan_hull.offsets = 1;
  EXPECT_THROW(o.Validate(), Error);
  o.scan_hull.offsets = 32;
  EXPECT_NO_THROW(o.Validate());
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
