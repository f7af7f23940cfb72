#include "capgrasp/query/scan_cap.h"

#include <gtest/gtest.h>

#include <random>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/util/error.h"
#include "capgrasp/views/depth_render.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/model_views.h"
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

TEST(MedianFilterDepth, FillsHolesRemovesSpikesAndKeepsTheSilhouette) {
  // A 20 x 20 plateau at 800 mm in a 40 x 40 image, one dropout hole and one spike inside.
  cv::Mat d = cv::Mat::zeros(40, 40, CV_16UC1);
  d(cv::Rect(10, 10, 20, 20)).setTo(800);
  d.at<std::uint16_t>(20, 20) = 0;    // hole
  d.at<std::uint16_t>(15, 25) = 900;  // spike
  const cv::Mat f = MedianFilterDepth(d, 5);
  EXPECT_EQ(f.at<std::uint16_t>(20, 20), 800);  // filled
  EXPECT_EQ(f.at<std::uint16_t>(15, 25), 800);  // removed
  // Object pixels stay object pixels (corners too), background next to an edge stays empty.
  EXPECT_EQ(f.at<std::uint16_t>(10, 10), 800);
  EXPECT_EQ(f.at<std::uint16_t>(29, 29), 800);
  EXPECT_EQ(f.at<std::uint16_t>(20, 9), 0);
  EXPECT_EQ(f.at<std::uint16_t>(9, 9), 0);
  EXPECT_EQ(cv::countNonZero(f), 400);
  EXPECT_THROW(MedianFilterDepth(d, 4), Error);
  EXPECT_THROW(MedianFilterDepth(cv::Mat::zeros(4, 4, CV_32F), 3), Error);
  QueryCapOptions o;
  o.depth_median_px = 4;
  EXPECT_THROW(o.Validate(), Error);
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
  for (int median : {0, 5}) {
    QueryCapOptions o;
    o.framing = Framing::kSphere;
    o.depth_median_px = median;
    const QueryCap cap = BuildQueryCap(frames, q, o);
    ASSERT_EQ(cap.frame_bags.size(), 2u);
    Bag both = cap.frame_bags[0];
    both |= cap.frame_bags[1];
    EXPECT_EQ(cap.cap, both);
    EXPECT_GT(cap.features, 0) << "median " << median;
    EXPECT_FALSE(cap.frame_bags[0].Empty());
  }
}

TEST(BuildQueryCap, MoreWordsPerFeatureKeepTheNearestWords) {
  const Mesh box = MakeBox({0.2, 0.12, 0.08});
  const EmbreeDevice device("threads=1");
  const EmbreeScene scene(device, box);
  const PinholeIntrinsics k;
  const Eigen::Isometry3d pose = LookAt(Eigen::Vector3d(0.5, 0.3, 0.4), Eigen::Vector3d::Zero());
  const std::vector<DepthFrame> frames = {
      {RenderSensorView(scene, k, pose, SensorNoise{}, 1), k, pose}};
  const Quantiser q = RandomQuantiser();
  QueryCapOptions o;
  o.framing = Framing::kSphere;
  const QueryCap one = BuildQueryCap(frames, q, o);
  o.words_per_feature = 2;
  const QueryCap two = BuildQueryCap(frames, q, o);
  ASSERT_GT(one.features, 0);
  EXPECT_EQ(one.features, two.features);  // the same SIFT features, more words each
  Bag both = one.cap;
  both &= two.cap;
  EXPECT_EQ(both, one.cap);  // every nearest word is still there
  EXPECT_GT(two.cap.Count(), one.cap.Count());
  for (int bad : {0, 17}) {
    o.words_per_feature = bad;
    EXPECT_THROW(o.Validate(), Error) << bad;
  }
}

TEST(BuildQueryCap, TsdfFusionGivesViewsNearerTheNoiseFreeOnes) {
  // A box seen by the benchmark's ring (pi) with and without sensor noise: the fused sensor
  // frames' canonical views (sphere framing) differ less from the noise-free paper's views than
  // the noisy paper's do; with rerender the fusion gives the database cap's 12 views.
  const Mesh box = MakeBox({0.12, 0.09, 0.06});
  const EmbreeDevice device("threads=1");
  const EmbreeScene scene(device, box);
  const PinholeIntrinsics k;
  auto frames_of = [&](bool noise_on) {
    std::vector<DepthFrame> frames;
    int seed = 7;
    for (const Eigen::Vector3d& dir :
         RingCameraDirections(Eigen::Vector3d(0.5, 0.4, 0.75), SolidAngle::kPi)) {
      const Eigen::Isometry3d pose = LookAt(0.6 * dir, Eigen::Vector3d::Zero());
      SensorNoise noise;
      noise.enabled = noise_on;
      noise.seed = static_cast<std::uint64_t>(seed++);
      frames.push_back({RenderSensorView(scene, k, pose, noise, 1), k, pose});
    }
    return frames;
  };
  const Quantiser q = RandomQuantiser();
  QueryCapOptions paper;
  paper.framing = Framing::kSphere;
  paper.keep_debug = true;  // the test compares the canonical views
  QueryCapOptions fused = paper;
  fused.fusion = QueryFusion::kTsdf;
  const QueryCap clean = BuildQueryCap(frames_of(false), q, paper);
  const std::vector<DepthFrame> noisy = frames_of(true);
  const QueryCap noisy_paper = BuildQueryCap(noisy, q, paper);
  const QueryCap noisy_fused = BuildQueryCap(noisy, q, fused);
  ASSERT_EQ(noisy_fused.canonical_views.size(), 5u);
  auto difference = [&](const QueryCap& a) {  // mean |8-bit difference| where both see the box
    double sum = 0;
    int n = 0;
    for (std::size_t f = 0; f < 5; ++f) {
      const cv::Mat& x = a.canonical_views[f];
      const cv::Mat& y = clean.canonical_views[f];
      for (int v = 0; v < x.rows; ++v)
        for (int u = 0; u < x.cols; ++u)
          if (x.at<std::uint8_t>(v, u) && y.at<std::uint8_t>(v, u))
            sum += std::abs(x.at<std::uint8_t>(v, u) - y.at<std::uint8_t>(v, u)), ++n;
    }
    return sum / n;
  };
  EXPECT_LT(difference(noisy_fused), 0.8 * difference(noisy_paper))
      << "fused " << difference(noisy_fused) << ", paper " << difference(noisy_paper);
  fused.views = QueryViews::kRerendered;
  const QueryCap rerendered = BuildQueryCap(noisy, q, fused);
  EXPECT_EQ(rerendered.canonical_views.size(), 12u);
  EXPECT_GT(rerendered.features, 0);
  fused.tsdf.resolution = 4;
  EXPECT_THROW(BuildQueryCap(noisy, q, fused), Error);
}

TEST(SmoothDepth, AveragesNoiseAndStepsButKeepsJumpsAndTheSilhouette) {
  // Left half a plane at 0.70 m with 1 mm steps of noise, right half a plane 5 cm nearer,
  // background around: smoothing shrinks the noise, keeps both levels up to the jump and
  // leaves the background empty.
  const PinholeIntrinsics k;
  DepthImage d;
  d.width = k.width;
  d.height = k.height;
  d.depth.assign(static_cast<std::size_t>(d.width) * d.height, 0.0f);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.0011);
  for (int v = 100; v < 300; ++v)
    for (int u = 100; u < 400; ++u)
      d.depth[v * d.width + u] =
          static_cast<float>(std::round(((u < 250 ? 0.70 : 0.65) + noise(rng)) * 1000) / 1000);
  const DepthImage s = SmoothDepth(d, 2.0, 8.0, k);
  auto spread = [&](const DepthImage& img) {
    double sum = 0, sq = 0;
    int n = 0;
    for (int v = 120; v < 280; ++v)
      for (int u = 120; u < 230; ++u) sum += img.at(u, v), sq += img.at(u, v) * img.at(u, v), ++n;
    return std::sqrt(sq / n - (sum / n) * (sum / n));
  };
  EXPECT_GT(spread(d), 0.0009);
  EXPECT_LT(spread(s), 0.0004);
  EXPECT_NEAR(s.at(249, 200), 0.70, 0.002);  // next to the jump: not pulled toward 0.65
  EXPECT_NEAR(s.at(250, 200), 0.65, 0.002);
  EXPECT_EQ(s.at(99, 200), 0.0f);
  EXPECT_EQ(s.CountHits(), d.CountHits());
  EXPECT_THROW(SmoothDepth(d, 0, 8, k), Error);
}

TEST(RangeImageMesh, ReRendersItsFrameAndDoesNotBridgeDepthJumps) {
  // A box with a smaller box floating 10 cm in front of it: the range mesh seen from the
  // same camera gives back the frame's depth; no triangle spans the 10 cm gap.
  Mesh scene_mesh = MakeBox({0.2, 0.2, 0.02});
  Mesh front = MakeBox({0.05, 0.05, 0.02});
  front.Transform(Eigen::Affine3d(Eigen::Translation3d(0, 0, 0.1)));
  scene_mesh.Append(front);
  const EmbreeScene scene(scene_mesh);
  const PinholeIntrinsics k;
  const Eigen::Isometry3d pose = LookAt({0, 0.001, 0.7}, Eigen::Vector3d::Zero());
  const DepthFrame frame{RenderSensorView(scene, k, pose, {}, 1), k, pose};
  const Mesh mesh = RangeImageMesh(frame);
  EXPECT_EQ(static_cast<int>(mesh.num_vertices()), cv::countNonZero(frame.depth_mm));
  for (const auto& t : mesh.triangles) {
    float lo = 1e9f, hi = -1e9f;
    for (int c = 0; c < 3; ++c)
      lo = std::min(lo, mesh.vertices[t[c]].z()), hi = std::max(hi, mesh.vertices[t[c]].z());
    ASSERT_LT(hi - lo, 0.02f) << "a triangle bridges the gap between the boxes";
  }
  const EmbreeScene again(mesh);
  const DepthImage d = RenderDepth(again, k, pose, 1);
  int compared = 0, off = 0;
  for (int v = 1; v + 1 < k.height; ++v) {
    for (int u = 1; u + 1 < k.width; ++u) {
      const int mm = frame.depth_mm.at<std::uint16_t>(v, u);
      if (mm == 0) continue;
      ++compared;
      if (!(std::abs(d.at(u, v) * 1000.0 - mm) < 1.0)) ++off;
    }
  }
  EXPECT_GT(compared, 10000);
  EXPECT_LT(off, compared / 50)
      << "only silhouette pixels may miss";  // the mesh ends half a pixel inside
}

TEST(BuildQueryCap, RerenderedViewsAreTheDatabaseCapsViewsOfTheScan) {
  // A box scanned by the benchmark's ring at Omega = pi (640 x 480, 0.7 m, noise on): the
  // re-rendered query has the 12 views of a database pi cap around the scan's centre
  // direction, and its centre view matches the builder's view of the true box from there.
  const Mesh box = MakeBox({0.16, 0.10, 0.07});
  const EmbreeDevice device("threads=1");
  const EmbreeScene scene(device, box);
  const PinholeIntrinsics k;
  const Eigen::Vector3d centre = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  std::vector<DepthFrame> frames;
  int seed = 1;
  for (const Eigen::Vector3d& d : RingCameraDirections(centre, SolidAngle::kPi)) {
    const Eigen::Isometry3d pose = LookAt(0.7 * d, Eigen::Vector3d::Zero());
    SensorNoise noise;
    noise.enabled = true;
    noise.seed = seed++;
    frames.push_back({RenderSensorView(scene, k, pose, noise, 1), k, pose});
  }
  const Quantiser q = RandomQuantiser();
  QueryCapOptions o;
  o.framing = Framing::kSphere;
  o.views = QueryViews::kRerendered;
  o.keep_debug = true;  // the views and their directions are checked
  const QueryCap cap = BuildQueryCap(frames, q, o);
  EXPECT_EQ(cap.omega, SolidAngle::kPi);
  ASSERT_EQ(cap.frame_bags.size(), 12u);
  ASSERT_EQ(cap.view_directions.size(), 12u);
  EXPECT_LT((cap.view_directions[0] - cap.center_direction).norm(), 1e-6);
  Bag all(q.size());
  for (std::size_t i = 0; i < cap.frame_bags.size(); ++i) {
    EXPECT_LE(std::acos(std::min(1.0, cap.view_directions[i].dot(cap.center_direction))),
              CapHalfAngle(Steradians(SolidAngle::kPi)) + 1e-6);
    all |= cap.frame_bags[i];
  }
  EXPECT_EQ(all, cap.cap);
  EXPECT_GT(cap.features, 0);
  // The builder's view of the true box from the centre direction, its framing on the true
  // bounding sphere: the re-rendered silhouette overlaps it (the sphere is estimated from the
  // scan's points, so scale and centre differ a little).
  const ModelView truth = RenderModelView(scene,
                                          Eigen::Vector3d::Zero(),
                                          0.5 * Eigen::Vector3d(0.16, 0.10, 0.07).norm(),
                                          cap.view_directions[0]);
  const cv::Mat a = cap.canonical_views[0] > 0, b = truth.image8 > 0;
  const double iou = static_cast<double>(cv::countNonZero(a & b)) / cv::countNonZero(a | b);
  EXPECT_GT(iou, 0.85);
}

// Frames prepared once and the caller's device give the query cap the per-call path gives, for
// each way a cap is made (sensor frames with the median, whose mask is recomputed, and the
// smoothing, whose mask is shared; re-rendered; fused); the debug payloads only when asked.
TEST(BuildQueryCap, PreparedFramesAndTheCallersDeviceGiveTheSameCapDebugOnlyWhenAsked) {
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
  std::vector<QueryCapOptions> variants(5);
  variants[0].framing = Framing::kSphere;
  variants[1].depth_median_px = 5;
  variants[2].depth_smooth_px = 1.5;
  variants[3].views = QueryViews::kRerendered;
  variants[4].fusion = QueryFusion::kTsdf;
  for (std::size_t v = 0; v < variants.size(); ++v) {
    QueryCapOptions o = variants[v];
    const QueryCap lean = BuildQueryCap(scan, q, o, &device);
    o.keep_debug = true;
    const QueryCap full = BuildQueryCap(frames, q, o);
    EXPECT_GT(full.features, 0) << v;
    EXPECT_EQ(lean.cap, full.cap) << v;
    EXPECT_EQ(lean.frame_bags, full.frame_bags) << v;
    EXPECT_EQ(lean.features, full.features) << v;
    EXPECT_EQ(lean.centroid, full.centroid) << v;
    EXPECT_EQ(lean.center_direction, full.center_direction) << v;
    EXPECT_EQ(lean.omega, full.omega) << v;
    EXPECT_TRUE(lean.canonical_views.empty() && lean.points.empty() && lean.view_directions.empty())
        << v;
    EXPECT_EQ(full.canonical_views.size(), full.frame_bags.size()) << v;
    EXPECT_EQ(full.points, all) << v;
  }
  std::vector<DepthFrame> bad = frames;
  bad[1].depth_mm = cv::Mat::zeros(10, 10, CV_16UC1);
  EXPECT_THROW(PrepareScanFrames(bad), Error);
}

}  // namespace
}  // namespace capgrasp
