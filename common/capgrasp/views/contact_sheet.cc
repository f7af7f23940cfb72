#include "capgrasp/views/contact_sheet.h"

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp {

cv::Mat MakeContactSheet(const std::vector<ModelView>& views, const ContactSheetOptions& options) {
  if (options.columns < 1) {
    ThrowInvalid("contact sheet: columns = " + std::to_string(options.columns) +
                 " (expected >= 1)");
  }
  if (options.label_height < 0 || options.gap < 0) {
    ThrowInvalid("contact sheet: label_height and gap must be >= 0");
  }
  if (views.empty()) ThrowInvalid("contact sheet: no views");
  int tile_w = 0, tile_h = 0;
  for (const ModelView& view : views) {
    if (view.image8.empty() || view.image8.type() != CV_8UC1) {
      ThrowInvalid("contact sheet: view " + std::to_string(view.index) + " has no CV_8UC1 image");
    }
    tile_w = std::max(tile_w, view.image8.cols);
    tile_h = std::max(tile_h, view.image8.rows);
  }
  const int n = static_cast<int>(views.size());
  const int cols = std::min(options.columns, n);
  const int rows = (n + cols - 1) / cols;
  const int cell_w = tile_w + options.gap;
  const int cell_h = tile_h + options.label_height + options.gap;
  cv::Mat sheet(rows * cell_h + options.gap, cols * cell_w + options.gap, CV_8UC1, cv::Scalar(64));
  const double font_scale = std::max(0.3, options.label_height / 30.0);
  for (int k = 0; k < n; ++k) {
    const int x = options.gap + (k % cols) * cell_w;
    const int y = options.gap + (k / cols) * cell_h;
    const ModelView& view = views[k];
    cv::Mat tile = sheet(cv::Rect(x, y + options.label_height, tile_w, tile_h));
    tile.setTo(cv::Scalar(0));
    view.image8.copyTo(tile(cv::Rect(0, 0, view.image8.cols, view.image8.rows)));
    if (options.label_height > 0) {
      cv::Mat strip = sheet(cv::Rect(x, y, tile_w, options.label_height));
      strip.setTo(cv::Scalar(32));
      const std::string label = std::to_string(view.index >= 0 ? view.index : k);
      cv::putText(sheet,
                  label,
                  cv::Point(x + 2, y + options.label_height - 3),
                  cv::FONT_HERSHEY_SIMPLEX,
                  font_scale,
                  cv::Scalar(255),
                  1,
                  cv::LINE_AA);
    }
  }
  return sheet;
}

void WritePng8(const std::filesystem::path& path, const cv::Mat& image8) {
  if (image8.empty() || image8.type() != CV_8UC1) {
    ThrowInvalid("PNG '" + path.string() + "': the image must be a non-empty CV_8UC1 image");
  }
  bool ok = false;
  try {
    ok = cv::imwrite(path.string(), image8);
  } catch (const cv::Exception& e) {
    ThrowIo("PNG '" + path.string() + "': cannot write: " + e.what());
  }
  if (!ok) ThrowIo("PNG '" + path.string() + "': cannot write");
}

}  // namespace capgrasp
