#include "capgrasp/plan/scan_hull.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/util/error.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/sensor.h"

namespace capgrasp::plan {
namespace {

// A ring scan (Omega = pi: the centre camera and 4 on the cap's boundary) of `mesh` at the
// origin from 0.7 m, the structured-light sensor's noise on.
ScanFrames RingScan(const Mesh& mesh, const Eigen::Vector3d& centre) {
  const EmbreeDevice device("threads=1");
  const EmbreeScene scene(device, mesh);
  const PinholeIntrinsics k;
  std::vector<DepthFrame> frames;
  int seed = 1;
  for (const Eigen::Vector3d& dir : RingCameraDirections(centre, SolidAngle::kPi)) {
    const Eigen::Isometry3d pose = LookAt(0.7 * dir, Eigen::Vector3d::Zero());
    SensorNoise noise;
    noise.enabled = true;
    frames.push_back({RenderSensorView(scene, k, pose, noise, seed++), k, pose});
  }
  return PrepareScanFrames(frames);
}

// Extent of a mesh's vertices along a unit direction.
double Extent(const Mesh& m, const Eigen::Vector3d& d) {
  double lo = 1e9, hi = -1e9;
  for (const Eigen::Vector3f& v : m.vertices) {
    lo = std::min(lo, v.cast<double>().dot(d));
    hi = std::max(hi, v.cast<double>().dot(d));
  }
  return hi - lo;
}

TEST(CompleteScan, ASphereSeenFromOneSideIsCompletedThroughItsCentre) {
  const double r = 0.05;
  const Eigen::Vector3d centre = Eigen::Vector3d(1, 0.3, 0.5).normalized();
  const ScanFrames scan = RingScan(MakeSphere(r), centre);
  const std::vector<Eigen::Vector3d> points = scan.AllPoints();
  // The seen points reach no deeper than about the sphere's middle from the centre camera.
  double deepest = 1e9;
  for (const Eigen::Vector3d& p : points) deepest = std::min(deepest, p.dot(centre));
  ASSERT_GT(deepest, -0.8 * r);
  const ScanHull hull = CompleteScan(scan, points, centre);
  EXPECT_NEAR(hull.plane_offset_m, 0.0, 0.2 * r);  // the sphere's centre plane
  EXPECT_NEAR(Extent(hull.mesh, centre), 2 * r, 0.15 * r);
  EXPECT_NEAR(hull.radius_m, r, 0.15 * r);
  EXPECT_GT(hull.inlier_fraction, 0.8);
  EXPECT_LT(hull.contradicted_share, 0.12);
  EXPECT_TRUE(ComputeMeshStats(hull.mesh).closed);
  EXPECT_EQ(OutwardNormalSign(hull.mesh), 1);
}

TEST(CompleteScan, ABoxSeenOnItsThinSideGetsItsThicknessNotItsWidth) {
  // 20 x 12 x 4 cm, seen along z: the seen depth is the top face; the ring's cameras at the
  // cap's boundary see the sides, which bound how far back the mirror may go.
  const ScanFrames scan = RingScan(MakeBox({0.2, 0.12, 0.04}), Eigen::Vector3d::UnitZ());
  const ScanHull hull = CompleteScan(scan, scan.AllPoints(), Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(Extent(hull.mesh, Eigen::Vector3d::UnitZ()), 0.04, 0.012);
  EXPECT_NEAR(Extent(hull.mesh, Eigen::Vector3d::UnitX()), 0.2, 0.01);
  EXPECT_GT(hull.inlier_fraction, 0.9);
}

TEST(CompleteScan, AConcaveObjectFitsItsHullPoorly) {
  // An L of two 20 x 4 x 4 cm bars seen into its inner corner: the inner faces the cameras see
  // are far from the hull's face across the corner, so the scan's inlier share on the hull is
  // low; a cylinder seen the same way (across its axis) fits its hull.
  Mesh l = MakeBox({0.2, 0.04, 0.04});
  l.Transform(Eigen::Affine3d(Eigen::Translation3d(0, -0.08, 0)));
  Mesh bar = MakeBox({0.04, 0.2, 0.04});
  bar.Transform(Eigen::Affine3d(Eigen::Translation3d(-0.08, 0, 0)));
  l.Append(bar);
  const Eigen::Vector3d corner = Eigen::Vector3d(1, 1, 0).normalized();
  const ScanFrames scan = RingScan(l, corner);
  const ScanHull hull = CompleteScan(scan, scan.AllPoints(), corner);
  const ScanFrames solid = RingScan(MakeCylinder(0.05, 0.15), corner);
  const ScanHull full = CompleteScan(solid, solid.AllPoints(), corner);
  EXPECT_LT(hull.inlier_fraction, 0.75);
  EXPECT_GT(full.inlier_fraction, 0.9);
}

TEST(CompleteScan, RejectsBadOptionsAndTooFewPoints) {
  const ScanFrames scan = RingScan(MakeSphere(0.05), Eigen::Vector3d::UnitZ());
  const std::vector<Eigen::Vector3d> points = scan.AllPoints();
  ScanHullOptions o;
  o.offsets = 1;
  EXPECT_THROW(CompleteScan(scan, points, Eigen::Vector3d::UnitZ(), o), Error);
  o = {};
  o.inlier_radius_fraction = 0;
  EXPECT_THROW(CompleteScan(scan, points, Eigen::Vector3d::UnitZ(), o), Error);
  const std::vector<Eigen::Vector3d> few(points.begin(), points.begin() + 5);
  EXPECT_THROW(CompleteScan(scan, few, Eigen::Vector3d::UnitZ()), Error);
}

}  // namespace
}  // namespace capgrasp::plan
