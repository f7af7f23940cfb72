// Precision-recall plots like the seed paper's Figure 2, drawn with OpenCV: axes from 0 to 1
// with ticks and a grid every 0.1, axis labels, a title, and a legend, one curve per method in
// a distinct colour, dash pattern and marker (the patterns repeat after 8 curves, the colours
// after 10, so any two of the first 8 curves differ in both). The legend goes to whichever
// corner of the plot area the curves cross least. The x axis may span another range with its
// own ticks (Figure 3's n = 1..5), and curves may carry error bars. Pure functions; thread-safe.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <span>
#include <string>
#include <vector>

namespace capgrasp::eval {

struct PlotCurve {
  std::string label;
  std::vector<double> recall;     // x, in [0, 1]
  std::vector<double> precision;  // y, in [0, 1]; same length as recall
  std::vector<double> error;      // empty, or +- bars on y (standard deviations), same length
};

struct PlotOptions {
  // Image size in pixels, each in [320, 4096].
  int width = 960;
  int height = 720;
  std::string title = "Precision / recall";
  std::string x_label = "Recall";
  std::string y_label = "Precision";
  // The x axis: [x_min, x_max] with x_ticks intervals, labels with x_decimals digits.
  double x_min = 0.0, x_max = 1.0;
  int x_ticks = 10;
  int x_decimals = 1;

  // Throws Error(kInvalidInput) naming the bad field.
  void Validate() const;
};

// A CV_8UC3 (BGR) image of the plot. Throws Error(kInvalidInput) for a curve whose two vectors
// differ in length or hold a value that is not finite; values outside [0, 1] are clipped.
cv::Mat DrawPrecisionRecall(std::span<const PlotCurve> curves, const PlotOptions& options = {});

// Draws and writes a PNG. Throws as DrawPrecisionRecall; Error(kIo) naming the file.
void WritePrecisionRecallPng(const std::filesystem::path& path,
                             std::span<const PlotCurve> curves,
                             const PlotOptions& options = {});

}  // namespace capgrasp::eval
