#include "capgrasp/geometry/convex_hull.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "capgrasp/geometry/stats.h"
#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

TEST(ConvexHullMesh, ACubeWithInnerPointsIsItsEightCornersClosedAndOutward) {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 8; ++i)
    points.emplace_back(i & 1 ? 0.1 : -0.1, i & 2 ? 0.1 : -0.1, i & 4 ? 0.1 : -0.1);
  points.emplace_back(0, 0, 0);
  points.emplace_back(0.05, -0.02, 0.03);
  points.emplace_back(0, 0, 0.1);  // on a face: not a corner
  const Mesh hull = ConvexHullMesh(points);
  EXPECT_EQ(hull.num_vertices(), 8u);
  EXPECT_EQ(hull.num_triangles(), 12u);
  double area = 0;
  for (std::size_t t = 0; t < hull.num_triangles(); ++t) {
    const Eigen::Vector3d centre =
        (hull.vertices[hull.triangles[t](0)] + hull.vertices[hull.triangles[t](1)] +
         hull.vertices[hull.triangles[t](2)])
            .cast<double>() /
        3.0;
    EXPECT_GT(hull.TriangleNormal(t).dot(centre), 0.0) << "triangle " << t << " faces inward";
    area += hull.TriangleArea(t);
  }
  EXPECT_NEAR(area, 6 * 0.2 * 0.2, 1e-6);
  const MeshStats stats = ComputeMeshStats(hull);
  EXPECT_TRUE(stats.closed);
  EXPECT_EQ(OutwardNormalSign(hull), 1);
  EXPECT_NEAR(stats.volume_m3, 0.2 * 0.2 * 0.2, 1e-7);
}

TEST(ConvexHullMesh, RejectsTooFewFlatOrNonFinitePoints) {
  std::vector<Eigen::Vector3d> three = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  EXPECT_THROW(ConvexHullMesh(three), Error);
  std::vector<Eigen::Vector3d> flat;
  for (int i = 0; i < 10; ++i) flat.emplace_back(std::cos(i), std::sin(i), 0.5);
  try {
    ConvexHullMesh(flat);
    FAIL() << "points on a plane span no volume";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("qhull"), std::string::npos) << e.what();
  }
  std::vector<Eigen::Vector3d> bad = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, std::nan("")}};
  EXPECT_THROW(ConvexHullMesh(bad), Error);
}

}  // namespace
}  // namespace capgrasp
