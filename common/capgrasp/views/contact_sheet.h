// A contact sheet of model views: the 8-bit images in a grid (row-major by view index), each
// tile under a strip labelled with its view index, as one CV_8UC1 image. Pure functions,
// thread-safe.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <vector>

#include "capgrasp/views/model_views.h"

namespace capgrasp {

struct ContactSheetOptions {
  // Tiles per row (10 x 6 for 60 views), >= 1.
  int columns = 10;
  // Height of the label strip above each tile, pixels, >= 0 (0: no labels).
  int label_height = 14;
  // Gap between tiles and around the sheet, pixels, >= 0.
  int gap = 2;
};

// Views may differ in size: every tile takes the largest view's size, images top-left.
// Throws Error(kInvalidInput) for no views, an empty or non-CV_8UC1 image, or bad options.
cv::Mat MakeContactSheet(const std::vector<ModelView>& views,
                         const ContactSheetOptions& options = {});

// Writes an 8-bit image as PNG (cv::imwrite); throws Error(kIo) naming the file on failure.
void WritePng8(const std::filesystem::path& path, const cv::Mat& image8);

}  // namespace capgrasp
