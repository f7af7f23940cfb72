// The precision-recall plot: image size, a readable PNG on disk, input checks.
#include "capgrasp/eval/plot.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "capgrasp/util/error.h"
#include "test_support.h"

namespace capgrasp::eval {
namespace {

std::vector<PlotCurve> SomeCurves() {
  std::vector<PlotCurve> curves;
  for (int c = 0; c < 7; ++c) {
    PlotCurve curve{.label = "curve " + std::to_string(c), .recall = {}, .precision = {}};
    for (int j = 1; j <= 20; ++j) {
      curve.recall.push_back(j / 20.0);
      curve.precision.push_back(std::max(0.0, 1.0 - (0.1 + 0.1 * c) * j / 20.0 * (1 + c * 0.3)));
    }
    curves.push_back(curve);
  }
  return curves;
}

TEST(Plot, WritesAPngOfTheRequestedSize) {
  const auto dir = testing::ScratchDir("plot");
  const auto path = dir / "pr.png";
  const auto curves = SomeCurves();
  WritePrecisionRecallPng(path, curves, {.width = 800, .height = 600, .title = "test"});
  const cv::Mat img = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 800);
  EXPECT_EQ(img.rows, 600);
  EXPECT_EQ(img.channels(), 3);
}

TEST(Plot, CurvesAreDrawnInColour) {
  const auto curves = SomeCurves();
  const cv::Mat img = DrawPrecisionRecall(curves);
  // Some pixels are clearly coloured (not grey): the curves.
  int coloured = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      const int mx = std::max({p[0], p[1], p[2]}), mn = std::min({p[0], p[1], p[2]});
      coloured += mx - mn > 80;
    }
  }
  EXPECT_GT(coloured, 2000);
}

TEST(Plot, RejectsBadInput) {
  std::vector<PlotCurve> bad = {{.label = "x", .recall = {0.1, 0.2}, .precision = {1.0}}};
  EXPECT_THROW(DrawPrecisionRecall(bad), Error);
  EXPECT_THROW(DrawPrecisionRecall(SomeCurves(), {.width = 10}), Error);
  const auto curves = SomeCurves();
  EXPECT_THROW(WritePrecisionRecallPng("/nonexistent-dir/x/pr.png", curves), Error);
}

}  // namespace
}  // namespace capgrasp::eval
