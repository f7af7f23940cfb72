// Seating a grasp on the scan: the closed-form sweep against a brute-force march of the hand
// along its approach (the scan check's own point-in-link test), on a wall and on a ball of
// points; approaches from behind the scan, too few points, points inside at the start.
#include "capgrasp/plan/scan_seat.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "capgrasp/hand/hand_model.h"
#include "capgrasp/plan/pipeline.h"

namespace capgrasp::plan {
namespace {

// The first travel (in 0.1 mm steps from -back) at which `need` points are inside the hand.
double MarchToContact(const HandModel& hand,
                      const Eigen::Isometry3d& palm,
                      const Eigen::Vector3d& approach,
                      const Eigen::VectorXd& joints,
                      const std::vector<Eigen::Vector3d>& points,
                      double back,
                      double ahead,
                      int need) {
  for (double t = -back; t <= ahead; t += 1e-4) {
    Eigen::Isometry3d moved = palm;
    moved.translation() += t * approach;
    if (ScanPointsInsideHand(hand, moved, joints, points, 0.0) >= need) return t;
  }
  return NAN;
}

struct HandAhead {
  HandModel hand = LoadHand("barrett");
  Eigen::VectorXd open = hand.JointValues(hand.DofMin());
  Eigen::Isometry3d palm = Eigen::Isometry3d::Identity();
  Eigen::Vector3d approach;
  HandAhead() {
    palm.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
    palm.translation() = Eigen::Vector3d(0.2, -0.1, 0.6);
    approach = palm.linear() * hand.approach().direction.normalized();
  }
  // A grid of points on the plane across the approach, `ahead` metres in front of the palm.
  std::vector<Eigen::Vector3d> Wall(double ahead, double half = 0.15, double step = 0.004) const {
    const Eigen::Vector3d u = approach.unitOrthogonal(), v = approach.cross(u);
    std::vector<Eigen::Vector3d> points;
    for (double a = -half; a <= half; a += step)
      for (double b = -half; b <= half; b += step)
        points.push_back(palm.translation() + ahead * approach + a * u + b * v);
    return points;
  }
};

TEST(SeatOnScan, WallAheadMatchesTheMarch) {
  const HandAhead s;
  SeatOptions o;
  o.gap_m = 0;
  // The open hand's front is about 5 cm ahead of the palm frame: walls the search reaches.
  for (double ahead : {0.02, 0.05, 0.07}) {
    const std::vector<Eigen::Vector3d> wall = s.Wall(ahead);
    const SeatResult r = SeatOnScan(s.hand, s.palm, s.approach, s.open, wall, -s.approach, o);
    const double march =
        MarchToContact(s.hand, s.palm, s.approach, s.open, wall, 0.10, 0.03, o.touch_points);
    ASSERT_TRUE(std::isfinite(march)) << ahead;
    EXPECT_TRUE(r.seated) << ahead;
    EXPECT_NEAR(r.travel_m, march, 2e-4) << ahead;
    EXPECT_EQ(r.points_inside_at_start, 0);
  }
}

TEST(SeatOnScan, BallOfPointsMatchesTheMarchAndTheGapIsKept) {
  const HandAhead s;
  std::vector<Eigen::Vector3d> ball;
  const Eigen::Vector3d c =
      s.palm.translation() + 0.03 * s.approach + 0.01 * s.approach.unitOrthogonal();
  for (int i = 0; i < 400; ++i) {
    const double z = -1 + 2 * (i + 0.5) / 400, phi = i * 2.399963;
    ball.push_back(c + 0.03 * Eigen::Vector3d(std::sqrt(1 - z * z) * std::cos(phi),
                                              std::sqrt(1 - z * z) * std::sin(phi),
                                              z));
  }
  SeatOptions o;
  const SeatResult r = SeatOnScan(s.hand, s.palm, s.approach, s.open, ball, -s.approach, o);
  const double march = MarchToContact(s.hand, s.palm, s.approach, s.open, ball, 0.10, 0.03, 3);
  ASSERT_TRUE(r.seated);
  EXPECT_NEAR(r.travel_m, march - o.gap_m, 2e-4);
}

TEST(SeatOnScan, NotSeatedFromBehindWithTooFewPointsOrOutOfReach) {
  const HandAhead s;
  const SeatOptions o;
  const std::vector<Eigen::Vector3d> wall = s.Wall(0.05);
  // The hand moving toward the cameras: the seen points lie beyond the object's unseen back.
  EXPECT_FALSE(SeatOnScan(s.hand, s.palm, s.approach, s.open, wall, s.approach, o).seated);
  // Two points are noise, not a surface.
  const std::vector<Eigen::Vector3d> two = {wall[wall.size() / 2], wall[wall.size() / 2 + 1]};
  EXPECT_FALSE(SeatOnScan(s.hand, s.palm, s.approach, s.open, two, -s.approach, o).seated);
  // A wall further than the search reaches.
  const SeatResult far =
      SeatOnScan(s.hand, s.palm, s.approach, s.open, s.Wall(0.5), -s.approach, o);
  EXPECT_FALSE(far.seated);
  EXPECT_EQ(far.travel_m, 0);
}

TEST(SeatOnScan, PointsInsideAtTheStartAreCountedNotContacts) {
  const HandAhead s;
  SeatOptions o;
  o.search_back_m = 0;
  // A wall through the hand at the carried pose: inside at the start of the search.
  const std::vector<Eigen::Vector3d> wall = s.Wall(0.0);
  const SeatResult r = SeatOnScan(s.hand, s.palm, s.approach, s.open, wall, -s.approach, o);
  EXPECT_GT(r.points_inside_at_start, 0);
}

TEST(SeatOptions, RejectsBadFields) {
  SeatOptions o;
  o.gap_m = -1;
  EXPECT_THROW(o.Validate(), Error);
  o = {};
  o.touch_points = 0;
  EXPECT_THROW(o.Validate(), Error);
  o = {};
  o.search_ahead_m = NAN;
  EXPECT_THROW(o.Validate(), Error);
  o = {};
  o.max_from_behind_cos = 2;
  EXPECT_THROW(o.Validate(), Error);
}

}  // namespace
}  // namespace capgrasp::plan
