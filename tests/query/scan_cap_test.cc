#include <gtest/gtest.h>

#include <random>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/query/scan_cap.h"
#include "capgrasp/util/error.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/sensor.h"

namespace capgrasp {
namespace {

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
  for (const Eigen::Vector3d eye : {Eigen::Vector3d(0.5, 0.3, 0.4), Eigen::Vector3d(-0.3, 0.5, 0.45)}) {
    const Eigen::Isometry3d pose = LookAt(eye, Eigen::Vector3d::Zero());
    SensorNoise noise;
    noise.enabled = true;
    frames.push_back({RenderSensorView(scene, k, pose, noise, 1), k, pose});
  }
  Codebook cb;  // 64 random words: any codebook gives words
  cb.words = FloatRows(64, 128);
  std::mt19937 rng(3);
  for (float& x : cb.words.data) x = static_cast<float>(rng() % 60);
  const Quantiser q(cb);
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

}  // namespace
}  // namespace capgrasp
