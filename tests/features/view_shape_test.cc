#include "capgrasp/features/view_shape.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

// A canonical-looking view: an ellipse of semi-axes a, b pixels turned by `deg`, its relief
// falling from 255 along its long axis.
cv::Mat Ellipse(double a, double b, double deg, int size = 256) {
  cv::Mat img(size, size, CV_8UC1, cv::Scalar(0));
  const double c = size / 2.0, t = deg * M_PI / 180;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const double dx = x + 0.5 - c, dy = y + 0.5 - c;
      const double u = std::cos(t) * dx + std::sin(t) * dy,
                   v = -std::sin(t) * dx + std::cos(t) * dy;
      if ((u * u) / (a * a) + (v * v) / (b * b) <= 1)
        img.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(255 - 60 * (u + a) / (2 * a));
    }
  return img;
}

TEST(ViewShape, AFullDiskHasOnlyTheMassMoment) {
  // f = 1 on the whole unit disk: A_00 = (1 / pi) * pi = 1 and every other moment is 0 (the
  // radial polynomials are orthogonal to R_00, and m > 0 integrates to 0 over angle).
  const ViewShaper shaper;
  cv::Mat disk(256, 256, CV_8UC1, cv::Scalar(0));
  cv::circle(disk, {128, 128}, 128, cv::Scalar(255), cv::FILLED);
  const ViewShape s = shaper.Describe(disk);
  ASSERT_EQ(s.values.size(), 2u * static_cast<std::size_t>(shaper.moments()));
  EXPECT_EQ(shaper.moments(), 36);  // order 10
  EXPECT_NEAR(s.values[0], 1.0, 0.02);
  for (int k = 1; k < shaper.moments(); ++k) EXPECT_LT(s.values[k], 0.05) << "moment " << k;
}

TEST(ViewShape, TurningAViewInTheImagePlaneKeepsItsShape) {
  const ViewShaper shaper;
  const ViewShape flat = shaper.Describe(Ellipse(115, 50, 0));
  const ViewShape turned = shaper.Describe(Ellipse(115, 50, 37));
  const ViewShape round = shaper.Describe(Ellipse(115, 100, 0));
  const double same = shaper.Distance(flat, turned), other = shaper.Distance(flat, round);
  EXPECT_LT(same, 0.1 * other) << same << " against " << other;
}

TEST(ViewShape, ScanDistanceIsTheMeanOfEachFramesNearestView) {
  const ViewShaper shaper;
  const ViewShape thin = shaper.Describe(Ellipse(115, 30, 0));
  const ViewShape mid = shaper.Describe(Ellipse(115, 60, 0));
  const ViewShape round = shaper.Describe(Ellipse(115, 110, 0));
  const std::vector<ViewShape> model = {thin, round, ViewShape{}};
  const std::vector<ViewShape> scan = {shaper.Describe(Ellipse(115, 30, 20)), mid, ViewShape{}};
  const double expected = (shaper.Distance(scan[0], thin) +
                           std::min(shaper.Distance(mid, thin), shaper.Distance(mid, round))) /
                          2;
  EXPECT_DOUBLE_EQ(shaper.ScanDistance(scan, model), expected);
  EXPECT_TRUE(std::isinf(shaper.ScanDistance(std::vector<ViewShape>{ViewShape{}}, model)));
}

TEST(ViewShape, EmptyViewsHaveNoShapeAndBadInputIsRefused) {
  const ViewShaper shaper;
  const ViewShape empty = shaper.Describe(cv::Mat(64, 64, CV_8UC1, cv::Scalar(0)));
  EXPECT_TRUE(empty.Empty());
  EXPECT_TRUE(std::isinf(shaper.Distance(empty, shaper.Describe(Ellipse(115, 50, 0)))));
  EXPECT_THROW(shaper.Describe(cv::Mat(64, 32, CV_8UC1, cv::Scalar(1))), Error);
  EXPECT_THROW(shaper.Describe(cv::Mat(64, 64, CV_16UC1, cv::Scalar(1))), Error);
  EXPECT_THROW(ViewShaper(ViewShapeOptions{.order = -1}), Error);
  EXPECT_THROW(ViewShaper(ViewShapeOptions{.grid = 4}), Error);
}

}  // namespace
}  // namespace capgrasp
