// The precision-recall plot: image size, a readable PNG on disk, input checks.
#include "capgrasp/eval/plot.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "capgrasp/util/error.h"
#include "test_support.h"

namespace capgrasp::eval {
namespace {

std::vector<PlotCurve> SomeCurves() {
  std::vector<PlotCurve> curves;
  for (int c = 0; c < 7; ++c) {
    PlotCurve curve{
        .label = "curve " + std::to_string(c), .recall = {}, .precision = {}, .error = {}};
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
  std::vector<PlotCurve> bad = {
      {.label = "x", .recall = {0.1, 0.2}, .precision = {1.0}, .error = {}}};
  EXPECT_THROW(DrawPrecisionRecall(bad), Error);
  EXPECT_THROW(DrawPrecisionRecall(SomeCurves(), {.width = 10}), Error);
  const auto curves = SomeCurves();
  EXPECT_THROW(WritePrecisionRecallPng("/nonexistent-dir/x/pr.png", curves), Error);
  PlotOptions range;
  range.x_min = 5;
  range.x_max = 1;
  EXPECT_THROW(DrawPrecisionRecall(curves, range), Error);
  std::vector<PlotCurve> bars = {
      {.label = "n", .recall = {1, 2}, .precision = {0.5, 0.6}, .error = {0.1}}};
  EXPECT_THROW(DrawPrecisionRecall(bars), Error);  // one bar for two points
  bars[0].error = {0.1, -0.1};
  EXPECT_THROW(DrawPrecisionRecall(bars), Error);
}

TEST(Plot, DrawsAnotherXRangeWithErrorBars) {
  // Figure 3's axes: n = 1..5; a flat curve at 0.5 with bars of +-0.2 spans y 0.3 to 0.7.
  PlotOptions o;
  o.x_min = 1;
  o.x_max = 5;
  o.x_ticks = 4;
  o.x_decimals = 0;
  std::vector<PlotCurve> curves = {{.label = "static",
                                    .recall = {1, 2, 3, 4, 5},
                                    .precision = {0.5, 0.5, 0.5, 0.5, 0.5},
                                    .error = {0.2, 0.2, 0.2, 0.2, 0.2}}};
  const cv::Mat with = DrawPrecisionRecall(curves, o);
  curves[0].error.clear();
  const cv::Mat without = DrawPrecisionRecall(curves, o);
  ASSERT_EQ(with.size(), without.size());
  cv::Mat diff;
  cv::absdiff(with, without, diff);
  cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
  // The bars differ from the plain curve only above and below it, around x = 1..5.
  std::vector<cv::Point> changed;
  cv::findNonZero(diff > 40, changed);
  ASSERT_GT(changed.size(), 100u);
  const cv::Rect box = cv::boundingRect(changed);
  const double plot_h = with.rows - (70 + 80) * (std::min(with.cols, with.rows) / 720.0);
  EXPECT_GT(box.height, 0.3 * plot_h);  // 0.4 of the axis, less antialiasing
  EXPECT_LT(box.height, 0.5 * plot_h);
}

}  // namespace
}  // namespace capgrasp::eval
