#include "capgrasp/views/depth_render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <thread>

#include "capgrasp/util/error.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/embree_scene.h"

namespace capgrasp {
namespace {

// A small square camera whose centre pixel (32, 32) lies on the optical axis.
PinholeIntrinsics SmallCamera(double f = 60.0) {
  return {.width = 65, .height = 65, .fx = f, .fy = f, .cx = 32.0, .cy = 32.0};
}

// Analytic linear depth of pixel (u, v) on a sphere (centre c, radius r); 0 on a miss.
double SphereDepth(const PinholeIntrinsics& k,
                   const Eigen::Isometry3d& pose,
                   double u,
                   double v,
                   const Eigen::Vector3d& c,
                   double r) {
  const Eigen::Vector3d d = pose.linear() * k.PixelRay(u, v);  // camera z = 1
  const Eigen::Vector3d oc = pose.translation() - c;
  const double a = d.squaredNorm(), b = 2 * oc.dot(d), cc = oc.squaredNorm() - r * r;
  const double disc = b * b - 4 * a * cc;
  if (disc < 0) return 0;
  return (-b - std::sqrt(disc)) / (2 * a);
}

TEST(RenderDepth, SphereCentreAndOffAxisPixelsMatchAnalyticDepth) {
  const double r = 0.1;
  const EmbreeScene scene(MakeSphere(r, 256, 128));
  const PinholeIntrinsics k = SmallCamera();
  const Eigen::Isometry3d pose = LookAt({0.5, 0, 0}, Eigen::Vector3d::Zero());
  const DepthImage image = RenderDepth(scene, k, pose, 1);
  ASSERT_EQ(image.width, 65);
  ASSERT_EQ(image.height, 65);
  // Flat facets sit at most r (1 - cos(pi/128)) ~ 3e-5 m inside the sphere.
  EXPECT_NEAR(image.at(32, 32), 0.4, 5e-5);
  int checked = 0;
  for (int v = 0; v < 65; v += 4) {
    for (int u = 0; u < 65; u += 4) {
      const double expected = SphereDepth(k, pose, u, v, Eigen::Vector3d::Zero(), r);
      // Skip the silhouette rim, where facets and the true sphere disagree on hit/miss.
      if (expected > 0 && expected < 0.47) {
        EXPECT_NEAR(image.at(u, v), expected, 2e-4) << u << "," << v;
        ++checked;
      } else if (expected == 0 &&
                 SphereDepth(k, pose, u, v, Eigen::Vector3d::Zero(), 1.02 * r) == 0) {
        EXPECT_EQ(image.at(u, v), 0.0f) << u << "," << v;
      }
    }
  }
  EXPECT_GT(checked, 20);
}

TEST(RenderDepth, BoxFaceDepthIsLinearAndConstant) {
  // Box top face at z = 0.2, camera 1 m above the origin looking down: depth 0.8 everywhere on
  // the face (a ray length would grow towards the image border). The centre ray hits the face's
  // diagonal edge.
  const EmbreeScene scene(MakeBox({0.2, 0.3, 0.4}));
  const PinholeIntrinsics k = SmallCamera();
  const Eigen::Isometry3d pose =
      LookAt({0, 0, 1}, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  const DepthImage image =
      RenderDepth(scene, k, pose, RenderOptions{.jobs = 2, .cos_incidence = true});
  EXPECT_NEAR(image.at(32, 32), 0.8, 1e-6);
  int hits = 0;
  double max_ray_excess = 0;
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const float z = image.at(u, v);
      if (z == 0) continue;
      ++hits;
      EXPECT_NEAR(z, 0.8, 1e-5) << u << "," << v;
      EXPECT_NEAR(image.cos_incidence[v * k.width + u], 1.0 / k.PixelRay(u, v).norm(), 1e-5);
      max_ray_excess = std::max(max_ray_excess, 0.8 * k.PixelRay(u, v).norm() - 0.8);
    }
  }
  // Face 0.2 x 0.3 m at 0.8 m with f = 60 px: 15 x 22.5 pixels.
  EXPECT_GT(hits, 14 * 21);
  EXPECT_LT(hits, 17 * 24);
  EXPECT_EQ(hits, image.CountHits());
  EXPECT_GT(max_ray_excess, 1e-3) << "the test must distinguish depth from ray length";
}

TEST(RenderDepth, CosIncidenceOfATiltedPlane) {
  const EmbreeScene scene(MakeBox({4, 4, 0.01}));
  const double a = 60.0 * std::numbers::pi / 180.0;
  const Eigen::Vector3d eye =
      Eigen::Vector3d(std::sin(a), 0, std::cos(a)) + Eigen::Vector3d(0, 0, 0.005);
  const Eigen::Isometry3d pose = LookAt(eye, {0, 0, 0.005});
  const DepthImage image =
      RenderDepth(scene, SmallCamera(2000), pose, RenderOptions{.cos_incidence = true});
  EXPECT_NEAR(image.at(32, 32), 1.0, 1e-5);
  EXPECT_NEAR(image.cos_incidence[32 * 65 + 32], 0.5, 1e-4);
}

TEST(RenderDepth, SamePixelsForEveryPacketWidthAndJobCount) {
  Mesh mesh = MakeSphere(0.05, 48, 24);
  Mesh box = MakeBox({0.06, 0.02, 0.15});
  box.Transform(Eigen::Affine3d(Eigen::Translation3d(0.03, 0.01, 0.0)));
  mesh.Append(box);
  const EmbreeScene scene(mesh);
  const PinholeIntrinsics k{.width = 101, .height = 77, .fx = 90, .fy = 90, .cx = 50, .cy = 38};
  const Eigen::Isometry3d pose = LookAt({0.2, -0.25, 0.1}, {0.01, 0, 0});
  const DepthImage reference =
      RenderDepth(scene, k, pose, RenderOptions{.jobs = 1, .packet_width = 1});
  EXPECT_GT(reference.CountHits(), 500);
  for (int width : {0, 4, 8, 16}) {
    for (int jobs : {1, 2, 3}) {
      const DepthImage image =
          RenderDepth(scene, k, pose, RenderOptions{.jobs = jobs, .packet_width = width});
      int mismatched = 0;
      for (std::size_t i = 0; i < image.depth.size(); ++i) {
        if ((image.depth[i] > 0) != (reference.depth[i] > 0) ||
            std::abs(image.depth[i] - reference.depth[i]) > 1e-6f) {
          ++mismatched;
        }
      }
      EXPECT_EQ(mismatched, 0) << "packet width " << width << ", jobs " << jobs;
    }
  }
}

TEST(RenderDepth, NothingBehindOrBesideTheCamera) {
  const EmbreeScene scene(MakeBox({0.1, 0.1, 0.1}));
  // Looking away from the box.
  const DepthImage away = RenderDepth(scene, SmallCamera(), LookAt({0, 0, 1}, {0, 0, 2}), 1);
  EXPECT_EQ(away.CountHits(), 0);
}

TEST(RenderDepth, ConcurrentQueriesOnOneSceneAgree) {
  const EmbreeScene scene(MakeSphere(0.1, 64, 32));
  const PinholeIntrinsics k = SmallCamera();
  const Eigen::Isometry3d pose = LookAt({0.3, 0.2, 0.1}, Eigen::Vector3d::Zero());
  const DepthImage reference = RenderDepth(scene, k, pose, 1);
  std::vector<DepthImage> results(4);
  {
    std::vector<std::jthread> threads;
    for (int t = 0; t < 4; ++t) {
      threads.emplace_back([&, t] {
        for (int rep = 0; rep < 5; ++rep) results[t] = RenderDepth(scene, k, pose, 2);
      });
    }
  }
  for (const auto& r : results) EXPECT_EQ(r.depth, reference.depth);
}

TEST(RenderDepth, RejectsBadInputs) {
  const EmbreeScene scene(MakeBox({0.1, 0.1, 0.1}));
  const Eigen::Isometry3d pose =
      LookAt({0, 0, 1}, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  try {
    RenderDepth(scene, {.width = 0}, pose, 1);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("width"), std::string::npos) << e.what();
  }
  Eigen::Isometry3d scaled = pose;
  scaled.linear() *= 2.0;
  EXPECT_THROW(RenderDepth(scene, SmallCamera(), scaled, 1), Error);
  try {
    RenderDepth(scene, SmallCamera(), pose, RenderOptions{.packet_width = 3});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("packet_width"), std::string::npos) << e.what();
  }
}

TEST(EmbreeScene, RejectsBadMeshes) {
  EXPECT_THROW(EmbreeScene(Mesh{}), Error);
  Mesh bad_index = MakeBox({1, 1, 1});
  bad_index.triangles[3] = {0, 1, 99};
  try {
    EmbreeScene scene(bad_index);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("triangle 3"), std::string::npos) << e.what();
  }
  Mesh nan_vertex = MakeBox({1, 1, 1});
  nan_vertex.vertices[2].x() = std::nanf("");
  EXPECT_THROW(EmbreeScene scene(nan_vertex), Error);
}

TEST(EmbreeScene, MoveKeepsTheSceneUsable) {
  EmbreeDevice device;
  EmbreeScene a(device, MakeBox({0.2, 0.3, 0.4}));
  EXPECT_EQ(a.num_triangles(), 12u);
  EXPECT_NEAR(a.bounds().max().z(), 0.2, 1e-7);
  EmbreeScene b(std::move(a));
  EXPECT_EQ(a.get(), nullptr);
  EmbreeScene c(device, MakeSphere(0.1));
  c = std::move(b);
  {
    EmbreeDevice gone = std::move(device);  // the scene shares the device state
  }
  const DepthImage image = RenderDepth(
      c, SmallCamera(), LookAt({0, 0, 1}, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY()), 1);
  EXPECT_NEAR(image.at(32, 32), 0.8, 1e-6);
  EXPECT_TRUE(c.native_packet_width() == 1 || c.native_packet_width() == 4 ||
              c.native_packet_width() == 8 || c.native_packet_width() == 16);
}

TEST(EmbreeDevice, ErrorsBecomeDeviceErrors) {
  EmbreeDevice device;
  const std::uint64_t before = device.error_count();
  RTCGeometry g = rtcNewGeometry(device.get(), static_cast<RTCGeometryType>(12345));
  EXPECT_EQ(g, nullptr);
  EXPECT_GT(device.error_count(), before);
  try {
    device.ThrowIfErrorSince(before, "test call");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kDevice);
    EXPECT_NE(std::string(e.what()).find("test call"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("RTC_ERROR"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(device.ThrowIfErrorSince(device.error_count(), "nothing new"));
}

}  // namespace
}  // namespace capgrasp
