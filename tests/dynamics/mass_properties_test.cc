// Mass properties against closed-form answers: a box (mass, centre, inertia), the same box
// wound inward, a sphere (converging to 2/5 m r^2), an open box (a face missing) falling back
// to its convex hull (the full box), a given mass overriding the density, and bad input.
#include "capgrasp/dynamics/mass_properties.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <numbers>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

using Eigen::Vector3d;

constexpr double kA = 0.04, kB = 0.06, kC = 0.1;

Mesh ShiftedBox() {
  Mesh box = MakeBox(Vector3d(kA, kB, kC));
  box.Transform(Eigen::Affine3d(Eigen::Translation3d(0.01, -0.02, 0.03)));
  return box;
}

void ExpectBox(const MassProperties& m, double mass) {
  EXPECT_NEAR(m.volume_m3 / (kA * kB * kC), 1.0, 1e-6);  // float vertices
  EXPECT_NEAR(m.mass_kg / mass, 1.0, 1e-6);
  EXPECT_LT((m.center_of_mass - Vector3d(0.01, -0.02, 0.03)).norm(), 1e-7);
  const Vector3d expected =
      mass / 12.0 * Vector3d(kB * kB + kC * kC, kA * kA + kC * kC, kA * kA + kB * kB);
  EXPECT_LT((m.inertia.diagonal() - expected).norm(), 1e-6 * expected.norm());
  EXPECT_LT((m.inertia - Eigen::Matrix3d(m.inertia.diagonal().asDiagonal())).norm(),
            1e-6 * expected.norm());
}

TEST(MassProperties, BoxMatchesTheClosedForm) {
  const MassProperties m = ComputeMassProperties(ShiftedBox());
  EXPECT_EQ(m.source, MassSource::kClosedMesh);
  ExpectBox(m, 1000.0 * kA * kB * kC);
}

TEST(MassProperties, InwardWoundBoxGivesTheSameAnswer) {
  Mesh box = ShiftedBox();
  for (auto& t : box.triangles) std::swap(t(1), t(2));
  ExpectBox(ComputeMassProperties(box), 1000.0 * kA * kB * kC);
}

TEST(MassProperties, SphereInertiaIsTwoFifthsMR2) {
  const double r = 0.05;
  const MassProperties m = ComputeMassProperties(MakeSphere(r, 128, 64),
                                                 {.density_kg_m3 = 500.0, .mass_kg = std::nullopt});
  EXPECT_NEAR(m.volume_m3 / (4.0 / 3.0 * std::numbers::pi * r * r * r), 1.0, 2e-3);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(m.inertia(i, i) / (0.4 * m.mass_kg * r * r), 1.0, 4e-3);
}

TEST(MassProperties, OpenMeshFallsBackToItsConvexHull) {
  Mesh open = ShiftedBox();
  open.triangles.pop_back();  // one triangle of a face removed: open
  open.triangles.pop_back();
  const MassProperties m = ComputeMassProperties(open, {.mass_kg = 0.3});
  EXPECT_EQ(m.source, MassSource::kConvexHull);
  ExpectBox(m, 0.3);
}

TEST(MassProperties, BadInputIsRejected) {
  EXPECT_THROW(ComputeMassProperties(Mesh{}), Error);
  EXPECT_THROW(ComputeMassProperties(ShiftedBox(), {.density_kg_m3 = 0.0, .mass_kg = std::nullopt}),
               Error);
  EXPECT_THROW(ComputeMassProperties(ShiftedBox(), {.mass_kg = -1.0}), Error);
  Mesh flat;  // one triangle: open, and its hull is flat
  flat.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  flat.triangles = {{0, 1, 2}};
  EXPECT_THROW(ComputeMassProperties(flat), Error);
}

}  // namespace
}  // namespace capgrasp
