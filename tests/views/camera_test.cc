#include "capgrasp/views/camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

void ExpectRejectedNaming(const PinholeIntrinsics& k, const std::string& field) {
  try {
    k.Validate();
    FAIL() << "accepted bad " << field;
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find(field + " ="), std::string::npos) << e.what();
  }
}

TEST(PinholeIntrinsics, DefaultsAreValid) { EXPECT_NO_THROW(PinholeIntrinsics{}.Validate()); }

TEST(PinholeIntrinsics, BadFieldsNamed) {
  ExpectRejectedNaming({.width = 0}, "width");
  ExpectRejectedNaming({.width = 100000}, "width");
  ExpectRejectedNaming({.height = -3}, "height");
  ExpectRejectedNaming({.fx = 0}, "fx");
  ExpectRejectedNaming({.fy = -525}, "fy");
  ExpectRejectedNaming({.fx = std::nan("")}, "fx");
  ExpectRejectedNaming({.cx = INFINITY}, "cx");
  ExpectRejectedNaming({.cy = std::nan("")}, "cy");
}

TEST(PinholeIntrinsics, PixelRayAndProjectAreInverse) {
  const PinholeIntrinsics k;
  const Eigen::Vector3d ray = k.PixelRay(100.0, 400.0);
  EXPECT_DOUBLE_EQ(ray.z(), 1.0);
  const Eigen::Vector2d uv = k.Project(ray * 1.7);
  EXPECT_NEAR(uv.x(), 100.0, 1e-9);
  EXPECT_NEAR(uv.y(), 400.0, 1e-9);
  EXPECT_NEAR(k.PixelRay(k.cx, k.cy).head<2>().norm(), 0.0, 1e-12);
}

void ExpectRotation(const Eigen::Isometry3d& pose) {
  const Eigen::Matrix3d r = pose.linear();
  EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
}

TEST(LookAt, OpenCvAxes) {
  const Eigen::Vector3d eye(2, 0, 0);
  const Eigen::Isometry3d pose = LookAt(eye, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
  ExpectRotation(pose);
  EXPECT_LT((pose.translation() - eye).norm(), 1e-12);
  EXPECT_LT((pose.linear().col(2) - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-12);  // forward
  EXPECT_LT((pose.linear().col(1) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);  // down = -up
  EXPECT_LT((pose.linear().col(0) - Eigen::Vector3d(0, 1, 0)).norm(), 1e-12);   // right
  // The target projects to the principal point, a point above it to smaller v.
  const PinholeIntrinsics k;
  const Eigen::Vector3d target_cam = pose.inverse() * Eigen::Vector3d::Zero();
  EXPECT_NEAR(k.Project(target_cam).x(), k.cx, 1e-9);
  EXPECT_LT(k.Project(pose.inverse() * Eigen::Vector3d(0, 0, 0.1)).y(), k.cy);
}

TEST(LookAt, ParallelUpFallsBackDeterministically) {
  const Eigen::Isometry3d a = LookAt({0, 0, 2}, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
  const Eigen::Isometry3d b = LookAt({0, 0, 2}, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
  ExpectRotation(a);
  EXPECT_EQ(a.matrix(), b.matrix());
  EXPECT_LT((a.linear().col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
  // Fallback: world x (least aligned with the view; ties go to x) becomes image up.
  EXPECT_LT((a.linear().col(1) + Eigen::Vector3d::UnitX()).norm(), 1e-12);
  const Eigen::Isometry3d zero_up =
      LookAt({0, 0, 2}, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_EQ(zero_up.matrix(), a.matrix());
}

TEST(LookAt, RejectsDegenerateInput) {
  EXPECT_THROW(LookAt({1, 1, 1}, {1, 1, 1}), Error);
  EXPECT_THROW(LookAt({std::nan(""), 0, 0}, {0, 0, 0}), Error);
}

}  // namespace
}  // namespace capgrasp
