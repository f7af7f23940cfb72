#include "capgrasp/features/sift.h"

#include <gtest/gtest.h>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <tuple>

#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

// A depth-like view: dark background, bright (near) shapes with shaded interiors.
cv::Mat DepthLike() {
  cv::Mat img(256, 256, CV_8UC1, cv::Scalar(0));
  for (int r = 60; r > 0; r -= 4) cv::circle(img, {100, 110}, r, cv::Scalar(255 - 2 * r), -1);
  cv::rectangle(img, {150, 40}, {220, 120}, cv::Scalar(120), -1);
  cv::circle(img, {185, 190}, 35, cv::Scalar(200), -1);
  cv::circle(img, {185, 190}, 12, cv::Scalar(90), -1);
  return img;
}

TEST(Sift, FindsFeaturesWithUint8DescriptorsOnADepthLikeImage) {
  const ViewFeatures f = ExtractSift(DepthLike());
  EXPECT_GT(f.count(), 5);
  EXPECT_EQ(f.descriptors.size(), static_cast<std::size_t>(f.count()) * 128);
  for (const auto& k : f.keypoints) {
    EXPECT_GE(k.x, 0);
    EXPECT_LT(k.x, 256);
    EXPECT_GT(k.size, 0);
    EXPECT_GE(k.angle, 0);
    EXPECT_LT(k.angle, 360.5);
  }
  // Descriptors are not all zero and use the uint8 range.
  int nonzero = 0, max = 0;
  for (std::uint8_t v : f.descriptors) nonzero += v != 0, max = std::max<int>(max, v);
  EXPECT_GT(nonzero, f.count() * 20);
  EXPECT_GT(max, 60);
  // Sorted by (y, x) and deterministic.
  for (int i = 1; i < f.count(); ++i) EXPECT_LE(f.keypoints[i - 1].y, f.keypoints[i].y);
  EXPECT_EQ(ExtractSift(DepthLike()).descriptors, f.descriptors);
}

// The two-pass extraction ExtractSift replaced: detect, sort, then describe the given keypoints.
struct TwoPass {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;  // CV_32F
};
TwoPass DetectThenDescribe(const cv::Mat& image8, const SiftOptions& o = {}) {
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(
      o.max_features, o.octave_layers, o.contrast_threshold, o.edge_threshold, o.sigma);
  TwoPass r;
  sift->detect(image8, r.keypoints);
  std::sort(
      r.keypoints.begin(), r.keypoints.end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
        return std::tie(a.pt.y, a.pt.x, a.size, a.angle, a.response, a.octave) <
               std::tie(b.pt.y, b.pt.x, b.size, b.angle, b.response, b.octave);
      });
  if (!r.keypoints.empty()) sift->compute(image8, r.keypoints, r.descriptors);
  return r;
}

// One scale space for detection and descriptors gives what detecting and then describing gave,
// on views with keypoints in the first (upsampled) octave and on a view without any (where
// OpenCV describes given keypoints on a pyramid of its own, and ExtractSift does the same).
TEST(Sift, OnePassGivesTheTwoPassFeatures) {
  cv::Mat coarse(256, 256, CV_8UC1, cv::Scalar(0));
  cv::circle(coarse, {128, 128}, 90, cv::Scalar(180), -1);
  cv::GaussianBlur(coarse, coarse, {0, 0}, 12);
  cv::Mat blurred;
  cv::GaussianBlur(DepthLike(), blurred, {0, 0}, 2.5);
  int without_first_octave = 0;
  for (const cv::Mat& image : {DepthLike(), blurred, coarse}) {
    const TwoPass want = DetectThenDescribe(image);
    const ViewFeatures got = ExtractSift(image);
    ASSERT_EQ(got.count(), static_cast<int>(want.keypoints.size()));
    bool first_octave = false;
    for (int i = 0; i < got.count(); ++i) {
      first_octave |= (want.keypoints[i].octave & 255) == 255;
      EXPECT_EQ(got.keypoints[i].x, want.keypoints[i].pt.x);
      EXPECT_EQ(got.keypoints[i].y, want.keypoints[i].pt.y);
      EXPECT_EQ(got.keypoints[i].angle, want.keypoints[i].angle);
      for (int c = 0; c < 128; ++c)
        ASSERT_EQ(got.descriptor(i)[c],
                  static_cast<std::uint8_t>(
                      std::clamp(std::lround(want.descriptors.at<float>(i, c)), 0l, 255l)))
            << "keypoint " << i << " component " << c;
    }
    without_first_octave += got.count() > 0 && !first_octave;
  }
  // The sharp view takes the one-pass branch, the blurred and the coarse ones the other.
  EXPECT_EQ(without_first_octave, 2);
}

TEST(Sift, EmptyViewHasNoFeaturesAndBadInputsThrow) {
  EXPECT_EQ(ExtractSift(cv::Mat(64, 64, CV_8UC1, cv::Scalar(0))).count(), 0);
  EXPECT_THROW(ExtractSift(cv::Mat(64, 64, CV_32FC1, cv::Scalar(0))), Error);
  EXPECT_THROW(ExtractSift(cv::Mat()), Error);
  EXPECT_THROW(ExtractSift(DepthLike(), {.contrast_threshold = 0}), Error);
  try {
    ExtractSift(DepthLike(), {.octave_layers = 0});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("octave_layers"), std::string::npos);
  }
}

TEST(Sift, DenseSamplingCoversTheSilhouetteOnly) {
  const cv::Mat img = DepthLike();
  const ViewFeatures dense =
      ExtractSift(img, {.sampling = SiftSampling::kDense, .dense_step_px = 8});
  const ViewFeatures det = ExtractSift(img);
  EXPECT_GT(dense.count(), det.count());
  // Every keypoint is within half a keypoint size of a foreground pixel.
  for (const auto& k : dense.keypoints) {
    const int x = static_cast<int>(k.x), y = static_cast<int>(k.y);
    const cv::Rect box(x - 8, y - 8, 17, 17);
    EXPECT_GT(cv::countNonZero(img(box & cv::Rect(0, 0, 256, 256))), 0);
    EXPECT_EQ(k.angle, 0.f);
  }
  EXPECT_LT(dense.count(), (256 / 8) * (256 / 8));
}

}  // namespace
}  // namespace capgrasp
