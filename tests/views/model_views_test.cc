#include "capgrasp/views/model_views.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "capgrasp/util/error.h"
#include "capgrasp/views/contact_sheet.h"
#include "capgrasp/views/viewpoints.h"
#include "test_support.h"

namespace capgrasp {
namespace {

const Eigen::Vector3d kCentre(0.1, -0.2, 0.3);
constexpr double kRadius = 0.05;

Mesh OffsetSphere() {
  Mesh m = MakeSphere(kRadius, 128, 64);
  m.Transform(Eigen::Affine3d(Eigen::Translation3d(kCentre)));
  return m;
}

TEST(ModelViews, SixtyViewsOfASphereFramedOnItsBoundingSphere) {
  const EmbreeScene scene(OffsetSphere());
  const ModelViewOptions options{.resolution = 64, .distance_factor = 3.0, .jobs = 2};
  const std::vector<ModelView> views = RenderModelViews(scene, kCentre, kRadius, options);
  ASSERT_EQ(views.size(), 60u);
  const double d = 3.0 * kRadius;
  for (int i = 0; i < kNumViews; ++i) {
    const ModelView& view = views[i];
    SCOPED_TRACE("view " + std::to_string(i));
    EXPECT_EQ(view.index, i);
    EXPECT_LT((view.direction - ViewDirections()[i]).norm(), 1e-12);
    EXPECT_LT((view.frame.camera_to_world.translation() - (kCentre + d * view.direction)).norm(),
              1e-9);
    EXPECT_LT((view.frame.camera_to_world.linear().col(2) + view.direction).norm(), 1e-9);
    EXPECT_LT(view.frame.camera_to_world.linear().col(1).dot(Eigen::Vector3d::UnitZ()), 0.0)
        << "image up follows world +z";
    EXPECT_NEAR(view.frame.near_m, d - kRadius, 1e-12);
    EXPECT_NEAR(view.frame.far_m, d + kRadius, 1e-12);
    ASSERT_EQ(view.image8.type(), CV_8UC1);
    ASSERT_EQ(view.mask.type(), CV_8UC1);
    ASSERT_EQ(view.image8.rows, 64);
    ASSERT_EQ(view.image8.cols, 64);
    // The sphere's silhouette is the image's inscribed circle: pi/4 of the pixels.
    const double share = view.pixels / (64.0 * 64.0);
    EXPECT_NEAR(share, std::numbers::pi / 4, 0.03);
    EXPECT_EQ(view.pixels, cv::countNonZero(view.mask));
    EXPECT_EQ(view.pixels, view.depth.CountHits());
    EXPECT_NEAR(view.depth_min_m, d - kRadius, 2e-4);
    EXPECT_LE(view.depth_max_m, d + 1e-4);
    // Corners are background; the nearest point (the centre pixels) is bright.
    EXPECT_EQ(view.image8.at<std::uint8_t>(0, 0), 0);
    EXPECT_EQ(view.image8.at<std::uint8_t>(63, 63), 0);
    EXPECT_GE(view.image8.at<std::uint8_t>(32, 32), 253);
    for (int v = 0; v < 64; ++v) {
      for (int u = 0; u < 64; ++u) {
        const bool hit = view.depth.at(u, v) > 0;
        ASSERT_EQ(view.mask.at<std::uint8_t>(v, u), hit ? 255 : 0);
        ASSERT_EQ(view.image8.at<std::uint8_t>(v, u) > 0, hit) << u << "," << v;
      }
    }
  }
}

TEST(ModelViews, NormalisationMapsNearTo255AndFarTo1) {
  DepthImage depth{.width = 4, .height = 1, .depth = {0.0f, 1.0f, 2.0f, 3.0f}, .cos_incidence = {}};
  const cv::Mat img = NormaliseViewDepth(depth, 1.0, 3.0);
  EXPECT_EQ(img.at<std::uint8_t>(0, 0), 0);
  EXPECT_EQ(img.at<std::uint8_t>(0, 1), 255);
  EXPECT_EQ(img.at<std::uint8_t>(0, 2), 128);
  EXPECT_EQ(img.at<std::uint8_t>(0, 3), 1);
  // Depth beyond the range is clamped, never background.
  depth.depth = {0.5f, 3.5f, 0.0f, 0.0f};
  const cv::Mat clamped = NormaliseViewDepth(depth, 1.0, 3.0);
  EXPECT_EQ(clamped.at<std::uint8_t>(0, 0), 255);
  EXPECT_EQ(clamped.at<std::uint8_t>(0, 1), 1);
}

TEST(ModelViews, FarthestPointOfABoxIsAtLeastOne) {
  // The box's corners lie on its bounding sphere: the far visible points come close to d + R
  // only from some views, but no object pixel may be 0.
  const Eigen::Vector3d size(0.1, 0.06, 0.04);
  const EmbreeScene scene(MakeBox(size));
  const double radius = size.norm() / 2;
  const auto views = RenderModelViews(scene, Eigen::Vector3d::Zero(), radius, {.resolution = 48});
  for (const auto& view : views) {
    double lo = 255;
    for (int v = 0; v < 48; ++v)
      for (int u = 0; u < 48; ++u)
        if (view.mask.at<std::uint8_t>(v, u))
          lo = std::min<double>(lo, view.image8.at<std::uint8_t>(v, u));
    EXPECT_GE(lo, 1);
    EXPECT_GT(view.pixels, 100);
  }
}

TEST(ModelViews, IndependentOfJobs) {
  const EmbreeScene scene(OffsetSphere());
  const auto a = RenderModelViews(scene, kCentre, kRadius, {.resolution = 32, .jobs = 1});
  const auto b = RenderModelViews(scene, kCentre, kRadius, {.resolution = 32, .jobs = 2});
  for (int i = 0; i < kNumViews; ++i) {
    EXPECT_EQ(a[i].depth.depth, b[i].depth.depth);
    EXPECT_EQ(cv::norm(a[i].image8, b[i].image8, cv::NORM_INF), 0);
  }
}

TEST(ModelViews, ArbitraryDirectionIncludingAlongZ) {
  const EmbreeScene scene(OffsetSphere());
  const ModelView top = RenderModelView(scene, kCentre, kRadius, {0, 0, 2}, {.resolution = 33});
  EXPECT_EQ(top.index, -1);
  EXPECT_LT((top.direction - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  EXPECT_NEAR(top.depth.at(16, 16), 2 * kRadius, 2e-4);
  EXPECT_GT(top.pixels, 0);
  const ModelView v7 =
      RenderModelView(scene, kCentre, kRadius, ViewDirections()[7], {.resolution = 32}, 7);
  const auto all = RenderModelViews(scene, kCentre, kRadius, {.resolution = 32});
  EXPECT_EQ(v7.depth.depth, all[7].depth.depth);
}

TEST(ModelViews, BadOptionsAndFramingRejected) {
  const EmbreeScene scene(OffsetSphere());
  try {
    RenderModelViews(scene, kCentre, kRadius, {.resolution = 4});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("resolution"), std::string::npos) << e.what();
  }
  try {
    RenderModelViews(scene, kCentre, kRadius, {.distance_factor = 1.0});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("distance_factor"), std::string::npos) << e.what();
  }
  EXPECT_THROW(RenderModelViews(scene, kCentre, 0.0), Error);
  EXPECT_THROW(RenderModelView(scene, kCentre, kRadius, Eigen::Vector3d::Zero()), Error);
}

TEST(ContactSheet, GridOfLabelledTiles) {
  const EmbreeScene scene(OffsetSphere());
  const auto views = RenderModelViews(scene, kCentre, kRadius, {.resolution = 32});
  const ContactSheetOptions options;  // 10 columns, label 14, gap 2
  const cv::Mat sheet = MakeContactSheet(views, options);
  ASSERT_EQ(sheet.type(), CV_8UC1);
  EXPECT_EQ(sheet.cols, 10 * (32 + 2) + 2);
  EXPECT_EQ(sheet.rows, 6 * (32 + 14 + 2) + 2);
  for (int k : {0, 9, 10, 59}) {
    const int x = 2 + (k % 10) * 34, y = 2 + (k / 10) * 48;
    const cv::Mat tile = sheet(cv::Rect(x, y + 14, 32, 32));
    EXPECT_EQ(cv::norm(tile, views[k].image8, cv::NORM_INF), 0) << "tile " << k;
    double lo, hi;
    cv::minMaxLoc(sheet(cv::Rect(x, y, 32, 14)), &lo, &hi);
    EXPECT_GT(hi, 128) << "label of tile " << k;
  }
  const auto dir = testing::ScratchDir("sheet");
  WritePng8(dir / "sheet.png", sheet);
  const cv::Mat back = cv::imread((dir / "sheet.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(back.empty());
  EXPECT_EQ(cv::norm(back, sheet, cv::NORM_INF), 0);
  EXPECT_THROW(MakeContactSheet({}), Error);
  EXPECT_THROW(WritePng8(dir / "no-such-dir" / "x.png", sheet), Error);
}

}  // namespace
}  // namespace capgrasp
