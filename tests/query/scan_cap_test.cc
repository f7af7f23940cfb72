#include "capgrasp/query/scan_cap.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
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
    // Each frame's direction: from the centroid toward its camera.
    ASSERT_EQ(cap.frame_directions.size(), 2u);
    for (std::size_t f = 0; f < 2; ++f) {
      const Eigen::Vector3d expected =
          (frames[f].camera_to_world.translation() - cap.centroid).normalized();
      EXPECT_NEAR((cap.frame_directions[f] - expected).norm(), 0, 1e-12);
    }
  }
}

// A ring of 5 (the centre and 4 at 60 degrees, 75.5 degrees apart from each other): with no
// angle each frame is a cap of its own, at Omega 0; at 65 degrees each ring frame's cap holds it
// and the centre (the centre's own cap is the whole scan's, kept once); the whole scan first.
TEST(QueryCapParts, CapsAroundEachFrameOfTheFramesNearIt) {
  QueryCap q;
  q.cap = Bag(16);
  for (const Eigen::Vector3d& d : RingCameraDirections(Eigen::Vector3d::UnitZ(), SolidAngle::kPi)) {
    q.frame_directions.push_back(d);
    q.frame_bags.emplace_back(16);
    q.frame_bags.back().Set(static_cast<int>(q.frame_bags.size()) - 1);
    q.frame_bags.back().Set(10);  // a word every frame sees
    q.cap |= q.frame_bags.back();
  }
  q.omega = SolidAngle::kPi;
  auto words = [](const Bag& b) {
    std::vector<int> w;
    for (int i = 0; i < b.num_bits(); ++i)
      if (b.Test(i)) w.push_back(i);
    return w;
  };

  const std::vector<QueryCapPart> singles = QueryCapParts(q, 0);
  ASSERT_EQ(singles.size(), 6u);
  EXPECT_EQ(singles[0].cap, q.cap);
  EXPECT_EQ(singles[0].omega, SolidAngle::kPi);
  EXPECT_EQ(singles[0].frames, 5);
  for (int f = 0; f < 5; ++f) {
    const QueryCapPart& p = singles[static_cast<std::size_t>(f) + 1];
    EXPECT_EQ(p.centre_frame, f);
    EXPECT_EQ(p.frames, 1);
    EXPECT_EQ(p.omega, SolidAngle::k0);
    EXPECT_EQ(words(p.cap), (std::vector<int>{f, 10}));
  }

  const std::vector<QueryCapPart> pairs = QueryCapParts(q, 65 * std::numbers::pi / 180);
  ASSERT_EQ(pairs.size(), 5u);  // the whole scan, then the 4 ring frames with the centre
  EXPECT_EQ(pairs[0].cap, q.cap);
  for (int f = 1; f < 5; ++f) {
    const QueryCapPart& p = pairs[static_cast<std::size_t>(f)];
    EXPECT_EQ(p.centre_frame, f);
    EXPECT_EQ(p.frames, 2);
    EXPECT_EQ(p.omega, SolidAngle::kPi);  // the nearest standard Omega to a 60 degree spread
    EXPECT_EQ(words(p.cap), (std::vector<int>{0, f, 10}));
  }
  // Every frame within the angle: the whole scan alone.
  EXPECT_EQ(QueryCapParts(q, std::numbers::pi).size(), 1u);

  EXPECT_THROW(QueryCapParts(q, -0.1), Error);
  EXPECT_THROW(QueryCapParts(q, std::nan("")), Error);
  q.frame_directions.pop_back();
  EXPECT_THROW(QueryCapParts(q, 0), Error);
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
    EXPECT_EQ(lean.frame_directions, full.frame_directions) << v;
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
