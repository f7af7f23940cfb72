#include "capgrasp/views/viewpoints.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>

#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180.0 / std::numbers::pi;
}

TEST(ViewDirections, SixtyUnitDirectionsDistinctAndCentrallySymmetric) {
  const auto& dirs = ViewDirections();
  ASSERT_EQ(dirs.size(), 60u);
  for (int i = 0; i < kNumViews; ++i) {
    EXPECT_NEAR(dirs[i].norm(), 1.0, 1e-12) << "view " << i;
    int antipodes = 0;
    for (int j = 0; j < kNumViews; ++j) {
      if (j != i) {
        EXPECT_GT(AngleDeg(dirs[i], dirs[j]), 20.0) << i << " vs " << j;
      }
      if ((dirs[i] + dirs[j]).norm() < 1e-9) ++antipodes;
    }
    EXPECT_EQ(antipodes, 1) << "view " << i;
  }
}

TEST(ViewDirections, FixedOrderStartsAtDocumentedVertex) {
  const double phi = std::numbers::phi;
  const Eigen::Vector3d v0 = Eigen::Vector3d(0, 1, 3 * phi).normalized();
  const Eigen::Vector3d v1 = Eigen::Vector3d(0, 1, -3 * phi).normalized();
  const Eigen::Vector3d v4 = Eigen::Vector3d(3 * phi, 0, 1).normalized();  // shift 1: (c, a, b)
  EXPECT_LT((ViewDirections()[0] - v0).norm(), 1e-12);
  EXPECT_LT((ViewDirections()[1] - v1).norm(), 1e-12);
  EXPECT_LT((ViewDirections()[4] - v4).norm(), 1e-12);
  EXPECT_LT((ViewDirections()[12] - Eigen::Vector3d(1, 2 + phi, 2 * phi).normalized()).norm(),
            1e-12);
}

TEST(ViewDirections, NearestNeighbourSpacingIs23Point28Degrees) {
  const auto& dirs = ViewDirections();
  for (int i = 0; i < kNumViews; ++i) {
    double nearest = 180;
    int at_nearest = 0;
    for (int j = 0; j < kNumViews; ++j) {
      if (j == i) continue;
      nearest = std::min(nearest, AngleDeg(dirs[i], dirs[j]));
    }
    for (int j = 0; j < kNumViews; ++j) {
      if (j != i && std::abs(AngleDeg(dirs[i], dirs[j]) - nearest) < 1e-6) ++at_nearest;
    }
    EXPECT_NEAR(nearest, 23.281, 0.005) << "view " << i;
    EXPECT_EQ(at_nearest, 3) << "view " << i;  // every vertex has 3 edges
  }
}

TEST(ViewDirections, NoViewParallelToZ) {
  for (const auto& d : ViewDirections()) EXPECT_LT(std::abs(d.z()), 0.98);
}

struct CapCase {
  double omega;
  const char* name;
  int count;
};

class CapCounts : public ::testing::TestWithParam<CapCase> {};

TEST_P(CapCounts, EveryCentreViewHasTheTableCount) {
  const CapCase c = GetParam();
  for (int v = 0; v < kNumViews; ++v) {
    const std::vector<int> members = CapMembers(v, c.omega);
    EXPECT_EQ(static_cast<int>(members.size()), c.count) << "centre " << v << " omega " << c.name;
    EXPECT_TRUE(std::is_sorted(members.begin(), members.end()));
    EXPECT_TRUE(std::find(members.begin(), members.end(), v) != members.end());
    EXPECT_EQ(members, CapMembers(v, c.omega)) << "deterministic";
  }
}

INSTANTIATE_TEST_SUITE_P(Table,
                         CapCounts,
                         ::testing::Values(CapCase{0, "0", 1},
                                           CapCase{std::numbers::pi / 3, "pi/3", 4},
                                           CapCase{std::numbers::pi / 2, "pi/2", 10},
                                           CapCase{std::numbers::pi, "pi", 12},
                                           CapCase{2 * std::numbers::pi, "2pi", 30},
                                           CapCase{4 * std::numbers::pi, "4pi", 60}),
                         [](const auto& info) {
                           std::string s = info.param.name;
                           for (char& ch : s)
                             if (ch == '/') ch = '_';
                           return "omega_" + s;
                         });

TEST(Caps, HalfAngles) {
  EXPECT_NEAR(CapHalfAngle(0), 0, 1e-12);
  EXPECT_NEAR(CapHalfAngle(std::numbers::pi / 3) * 180 / std::numbers::pi, 33.557, 1e-3);
  EXPECT_NEAR(CapHalfAngle(std::numbers::pi / 2) * 180 / std::numbers::pi, 41.410, 1e-3);
  EXPECT_NEAR(CapHalfAngle(std::numbers::pi) * 180 / std::numbers::pi, 60.0, 1e-9);
  EXPECT_NEAR(CapHalfAngle(2 * std::numbers::pi) * 180 / std::numbers::pi, 90.0, 1e-9);
  EXPECT_NEAR(CapHalfAngle(4 * std::numbers::pi) * 180 / std::numbers::pi, 180.0, 1e-9);
  EXPECT_THROW(CapHalfAngle(-0.1), Error);
  EXPECT_THROW(CapHalfAngle(13.0), Error);
  EXPECT_THROW(CapHalfAngle(std::nan("")), Error);
}

TEST(Caps, BadCentreRejected) {
  EXPECT_THROW(CapMembers(-1, 0.0), Error);
  EXPECT_THROW(CapMembers(60, 0.0), Error);
}

TEST(Caps, StandardSolidAnglesMatchSteradians) {
  for (SolidAngle omega : kStandardSolidAngles) {
    EXPECT_EQ(CapMembers(7, omega), CapMembers(7, Steradians(omega)));
  }
  EXPECT_EQ(CapMembers(7, SolidAngle::kPi).size(), 12u);
}

TEST(SolidAngleNames, RoundTripAndRejectUnknown) {
  const char* names[] = {"0", "pi/3", "pi", "2pi", "4pi"};
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(SolidAngleName(kStandardSolidAngles[i]), names[i]);
    EXPECT_EQ(ParseSolidAngle(names[i]), kStandardSolidAngles[i]);
  }
  try {
    ParseSolidAngle("pi/2");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("pi/2"), std::string::npos) << e.what();
  }
}

TEST(NearestView, FindsEachViewAndPerturbations) {
  const auto& dirs = ViewDirections();
  for (int i = 0; i < kNumViews; ++i) {
    EXPECT_EQ(NearestView(dirs[i] * 2.5), i);
    const Eigen::Vector3d nudged = dirs[i] + 0.1 * dirs[i].unitOrthogonal();  // ~5.7 deg off
    EXPECT_EQ(NearestView(nudged), i);
  }
  EXPECT_THROW(NearestView(Eigen::Vector3d::Zero()), Error);
  EXPECT_THROW(NearestView(Eigen::Vector3d(std::nan(""), 0, 1)), Error);
}

}  // namespace
}  // namespace capgrasp
