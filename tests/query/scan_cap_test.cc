#include "capgrasp/query/scan_cap.h"

#include <gtest/gtest.h>

#include <random>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/thread_pool.h"
#include "capgrasp/views/depth_render.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/sensor.h"

namespace capgrasp {
namespace {

Quantiser RandomQuantiser() {
  Codebook cb;  // 64 random words: any codebook gives words
  cb.words = FloatRows(64, 128);
  std::mt19937 rng(3);
  for (float& x : cb.words.data) x = static_cast<float>(rng() % 60);
  return Quantiser(cb);
}

TEST(BuildQueryCap, TheCapIsTheOrOfItsFramesBags) {
  const Mesh box = MakeBox({0.2, 0.12, 0.08});
  const EmbreeDevice device("threads=1");
  const EmbreeScene scene(device, box);
  const PinholeIntrinsics k;
  std::vector<DepthFrame> frames;
  for (const Eigen::Vector3d& eye :
       {Eigen::Vector3d(0.5, 0.3, 0.4), Eigen::Vector3d(-0.3, 0.5, 0.45)}) {
    const Eigen::Isometry3d pose = LookAt(eye, Eigen::Vector3d::Zero());
    SensorNoise noise;
    noise.enabled = true;
    frames.push_back({RenderSensorView(scene, k, pose, noise, 1), k, pose});
  }
  const Quantiser q = RandomQuantiser();
  for (Framing framing : {Framing::kSphere, Framing::kSilhouette}) {
    QueryCapOptions o;
    o.framing = framing;
    const QueryCap cap = BuildQueryCap(frames, q, o);
    ASSERT_EQ(cap.frame_bags.size(), 2u);
    Bag both = cap.frame_bags[0];
    both |= cap.frame_bags[1];
    EXPECT_EQ(cap.cap, both);
    EXPECT_GT(cap.features, 0);
    EXPECT_FALSE(cap.frame_bags[0].Empty());
  }
}

TEST(ObjectMask, KeepsAnObjectCutByASensorsBandAndDropsADistantSpeck) {
  // A 40 x 30 px object at 0.7 m cut in two by a 2 px column without depth (a sensor loses the
  // band along a depth jump), and a 3 x 3 px speck 20 px away: the object's two parts are one
  // object, the speck is not, and no missing pixel becomes an object pixel.
  DepthImage d;
  d.width = 100;
  d.height = 60;
  d.depth.assign(100 * 60, 0.0f);
  for (int v = 10; v < 40; ++v)
    for (int u = 10; u < 50; ++u)
      if (u != 29 && u != 30) d.depth[v * 100 + u] = u < 29 ? 0.70f : 0.65f;
  for (int v = 20; v < 23; ++v)
    for (int u = 70; u < 73; ++u) d.depth[v * 100 + u] = 0.7f;
  const cv::Mat mask = ObjectMask(d);
  EXPECT_EQ(cv::countNonZero(mask), 38 * 30);
  EXPECT_EQ(mask.at<std::uint8_t>(20, 15), 255);
  EXPECT_EQ(mask.at<std::uint8_t>(20, 45), 255);
  EXPECT_EQ(mask.at<std::uint8_t>(20, 29), 0);
  EXPECT_EQ(mask.at<std::uint8_t>(21, 71), 0);
  DepthImage empty;
  empty.width = empty.height = 4;
  empty.depth.assign(16, 0.0f);
  EXPECT_EQ(cv::countNonZero(ObjectMask(empty)), 0);
}

// Frames prepared once, on a pool of 2 or on this thread, give the query cap the per-call path
// gives, for each way a cap is made (sphere and silhouette framing); the debug payloads only
// when asked.
TEST(BuildQueryCap, PreparedFramesOnAnyPoolGiveTheSameCapDebugOnlyWhenAsked) {
  const Mesh box = MakeBox({0.12, 0.09, 0.06});
  const EmbreeDevice device("threads=1");
  const EmbreeScene scene(device, box);
  const PinholeIntrinsics k;
  std::vector<DepthFrame> frames;
  int seed = 11;
  for (const Eigen::Vector3d& dir :
       RingCameraDirections(Eigen::Vector3d(0.4, -0.3, 0.8), SolidAngle::kPi)) {
    const Eigen::Isometry3d pose = LookAt(0.6 * dir, Eigen::Vector3d::Zero());
    SensorNoise noise;
    noise.enabled = true;
    noise.seed = static_cast<std::uint64_t>(seed++);
    frames.push_back({RenderSensorView(scene, k, pose, noise, 1), k, pose});
  }
  const ScanFrames scan = PrepareScanFrames(frames);
  ASSERT_EQ(scan.size(), frames.size());
  std::vector<Eigen::Vector3d> all;
  for (const DepthFrame& f : frames) {
    const auto pts = BackProject(f, 2);
    all.insert(all.end(), pts.begin(), pts.end());
  }
  EXPECT_EQ(scan.AllPoints(), all);
  const Quantiser q = RandomQuantiser();
  std::vector<QueryCapOptions> variants(3);
  variants[0].framing = Framing::kSphere;
  variants[1].framing = Framing::kSphere;
  variants[2].framing = Framing::kSilhouette;
  ThreadPool pool(2);
  for (std::size_t v = 0; v < variants.size(); ++v) {
    QueryCapOptions o = variants[v];
    const QueryCap lean = BuildQueryCap(scan, q, o, v % 2 ? &pool : nullptr);
    o.keep_debug = true;
    const QueryCap pooled = BuildQueryCap(scan, q, o, &pool);
    const QueryCap full = BuildQueryCap(frames, q, o);
    EXPECT_GT(full.features, 0) << v;
    EXPECT_EQ(lean.cap, full.cap) << v;
    EXPECT_EQ(lean.frame_bags, full.frame_bags) << v;
    EXPECT_EQ(lean.features, full.features) << v;
    EXPECT_EQ(lean.centroid, full.centroid) << v;
    EXPECT_EQ(lean.center_direction, full.center_direction) << v;
    EXPECT_EQ(lean.omega, full.omega) << v;
    EXPECT_TRUE(lean.canonical_views.empty() && lean.points.empty()) << v;
    EXPECT_EQ(full.canonical_views.size(), full.frame_bags.size()) << v;
    EXPECT_EQ(full.points, all) << v;
    EXPECT_EQ(pooled.cap, full.cap) << v;
    EXPECT_EQ(pooled.frame_bags, full.frame_bags) << v;
    EXPECT_EQ(pooled.features, full.features) << v;
    ASSERT_EQ(pooled.canonical_views.size(), full.canonical_views.size()) << v;
    for (std::size_t f = 0; f < full.canonical_views.size(); ++f)
      EXPECT_EQ(cv::countNonZero(pooled.canonical_views[f] != full.canonical_views[f]), 0) << v;
  }
  std::vector<DepthFrame> bad = frames;
  bad[1].depth_mm = cv::Mat::zeros(10, 10, CV_16UC1);
  EXPECT_THROW(PrepareScanFrames(bad), Error);
}

}  // namespace
}  // namespace capgrasp
