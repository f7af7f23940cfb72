#include "capgrasp/eval/plot.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "capgrasp/util/error.h"

namespace capgrasp::eval {
namespace {

// Tableau-like colours, BGR.
const std::array<cv::Scalar, 10> kColours = {cv::Scalar(180, 119, 31),
                                             cv::Scalar(14, 127, 255),
                                             cv::Scalar(44, 160, 44),
                                             cv::Scalar(40, 39, 214),
                                             cv::Scalar(189, 103, 148),
                                             cv::Scalar(75, 86, 140),
                                             cv::Scalar(194, 119, 227),
                                             cv::Scalar(127, 127, 127),
                                             cv::Scalar(34, 189, 188),
                                             cv::Scalar(207, 190, 23)};
// Dash patterns: on/off lengths in pixels ({} = solid).
const std::array<std::vector<double>, 8> kDashes = {std::vector<double>{},
                                                    std::vector<double>{14, 7},
                                                    std::vector<double>{3, 5},
                                                    std::vector<double>{14, 5, 3, 5},
                                                    std::vector<double>{24, 8},
                                                    std::vector<double>{8, 4},
                                                    std::vector<double>{3, 3, 3, 9},
                                                    std::vector<double>{20, 4, 3, 4, 3, 4}};
enum class Marker { kCircle, kSquare, kTriangle, kDiamond, kCross, kPlus, kStar, kNone };

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

void DrawMarker(cv::Mat& img, cv::Point2d p, Marker m, const cv::Scalar& c, int r) {
  const cv::Point q(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
  switch (m) {
    case Marker::kCircle:
      cv::circle(img, q, r, c, 2, cv::LINE_AA);
      break;
    case Marker::kSquare:
      cv::rectangle(img, q - cv::Point(r, r), q + cv::Point(r, r), c, 2, cv::LINE_AA);
      break;
    case Marker::kTriangle: {
      std::vector<cv::Point> pts = {
          q + cv::Point(0, -r - 1), q + cv::Point(r + 1, r), q + cv::Point(-r - 1, r)};
      cv::polylines(img, pts, true, c, 2, cv::LINE_AA);
      break;
    }
    case Marker::kDiamond: {
      std::vector<cv::Point> pts = {q + cv::Point(0, -r - 1),
                                    q + cv::Point(r + 1, 0),
                                    q + cv::Point(0, r + 1),
                                    q + cv::Point(-r - 1, 0)};
      cv::polylines(img, pts, true, c, 2, cv::LINE_AA);
      break;
    }
    case Marker::kCross:
      cv::line(img, q + cv::Point(-r, -r), q + cv::Point(r, r), c, 2, cv::LINE_AA);
      cv::line(img, q + cv::Point(-r, r), q + cv::Point(r, -r), c, 2, cv::LINE_AA);
      break;
    case Marker::kPlus:
      cv::line(img, q + cv::Point(-r - 1, 0), q + cv::Point(r + 1, 0), c, 2, cv::LINE_AA);
      cv::line(img, q + cv::Point(0, -r - 1), q + cv::Point(0, r + 1), c, 2, cv::LINE_AA);
      break;
    case Marker::kStar:
      cv::drawMarker(img, q, c, cv::MARKER_STAR, 2 * r + 2, 2, cv::LINE_AA);
      break;
    case Marker::kNone:
      break;
  }
}

// A polyline with a dash pattern (phase carried across segments).
void DrawDashed(cv::Mat& img,
                const std::vector<cv::Point2d>& pts,
                const std::vector<double>& dash,
                const cv::Scalar& colour,
                int thickness) {
  auto to_int = [](cv::Point2d p) {
    return cv::Point(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
  };
  if (dash.empty()) {
    for (std::size_t i = 1; i < pts.size(); ++i)
      cv::line(img, to_int(pts[i - 1]), to_int(pts[i]), colour, thickness, cv::LINE_AA);
    return;
  }
  std::size_t seg = 0;
  double left = dash[0];  // length left in the current dash element
  for (std::size_t i = 1; i < pts.size(); ++i) {
    cv::Point2d a = pts[i - 1];
    const cv::Point2d b = pts[i];
    double len = std::hypot(b.x - a.x, b.y - a.y);
    while (len > 1e-9) {
      const double step = std::min(left, len);
      const cv::Point2d e = a + (b - a) * (step / len);
      if (seg % 2 == 0) cv::line(img, to_int(a), to_int(e), colour, thickness, cv::LINE_AA);
      len -= step;
      left -= step;
      a = e;
      if (left <= 1e-9) {
        seg = (seg + 1) % dash.size();
        left = dash[seg];
      }
    }
  }
}

}  // namespace

void PlotOptions::Validate() const {
  if (width < 320 || width > 4096)
    ThrowInvalid("PlotOptions.width: " + std::to_string(width) + " outside [320, 4096]");
  if (height < 320 || height > 4096)
    ThrowInvalid("PlotOptions.height: " + std::to_string(height) + " outside [320, 4096]");
  if (!std::isfinite(x_min) || !std::isfinite(x_max) || !(x_max > x_min))
    ThrowInvalid("PlotOptions.x_min/x_max: need finite x_min < x_max");
  if (x_ticks < 1 || x_ticks > 50)
    ThrowInvalid("PlotOptions.x_ticks: " + std::to_string(x_ticks) + " outside [1, 50]");
  if (x_decimals < 0 || x_decimals > 6)
    ThrowInvalid("PlotOptions.x_decimals: " + std::to_string(x_decimals) + " outside [0, 6]");
}

cv::Mat DrawPrecisionRecall(std::span<const PlotCurve> curves, const PlotOptions& options) {
  options.Validate();
  for (const PlotCurve& c : curves) {
    if (c.recall.size() != c.precision.size())
      ThrowInvalid("plot curve '" + c.label + "': " + std::to_string(c.recall.size()) +
                   " recall but " + std::to_string(c.precision.size()) + " precision values");
    if (!c.error.empty() && c.error.size() != c.recall.size())
      ThrowInvalid("plot curve '" + c.label + "': " + std::to_string(c.error.size()) +
                   " error bars for " + std::to_string(c.recall.size()) + " points");
    for (double e : c.error)
      if (!std::isfinite(e) || e < 0)
        ThrowInvalid("plot curve '" + c.label + "': an error bar is negative or not finite");
    for (std::size_t i = 0; i < c.recall.size(); ++i) {
      if (!std::isfinite(c.recall[i]) || !std::isfinite(c.precision[i]))
        ThrowInvalid("plot curve '" + c.label + "': point " + std::to_string(i) + " is not finite");
    }
  }
  const int w = options.width, h = options.height;
  const double u = std::min(w, h) / 720.0;  // unit: sizes scale with the image
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const double font = 0.6 * u;
  const int text_thick = std::max(1, static_cast<int>(std::lround(1.2 * u)));
  const int left = static_cast<int>(95 * u), right = w - static_cast<int>(30 * u);
  const int top = static_cast<int>(70 * u), bottom = h - static_cast<int>(80 * u);
  auto px = [&](double x, double y) {
    x = std::clamp((x - options.x_min) / (options.x_max - options.x_min), 0.0, 1.0);
    y = std::clamp(y, 0.0, 1.0);
    return cv::Point2d(left + x * (right - left), bottom - y * (bottom - top));
  };
  auto ipt = [](cv::Point2d p) {
    return cv::Point(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
  };

  // Grid and ticks.
  const cv::Scalar grid(225, 225, 225), axis(40, 40, 40);
  const double x0 = options.x_min, x1 = options.x_max;
  for (int i = 0; i <= options.x_ticks; ++i) {
    const double xv = x0 + (x1 - x0) * i / options.x_ticks;
    cv::line(img, ipt(px(xv, 0)), ipt(px(xv, 1)), grid, 1, cv::LINE_AA);
    char xlabel[32];
    std::snprintf(xlabel, sizeof xlabel, "%.*f", options.x_decimals, xv);
    int base = 0;
    const cv::Size ts = cv::getTextSize(xlabel, kFont, font * 0.9, text_thick, &base);
    const cv::Point2d xb = px(xv, 0);
    cv::line(img, ipt(xb), ipt(xb + cv::Point2d(0, 7 * u)), axis, text_thick, cv::LINE_AA);
    cv::putText(img,
                xlabel,
                cv::Point(static_cast<int>(xb.x - ts.width / 2),
                          static_cast<int>(xb.y + 12 * u + ts.height)),
                kFont,
                font * 0.9,
                axis,
                text_thick,
                cv::LINE_AA);
  }
  for (int i = 0; i <= 10; ++i) {
    const double v = i / 10.0;
    cv::line(img, ipt(px(x0, v)), ipt(px(x1, v)), grid, 1, cv::LINE_AA);
    char label[16];
    std::snprintf(label, sizeof label, "%.1f", v);
    int base = 0;
    const cv::Size ts = cv::getTextSize(label, kFont, font * 0.9, text_thick, &base);
    const cv::Point2d yl = px(x0, v);
    cv::line(img, ipt(yl), ipt(yl - cv::Point2d(7 * u, 0)), axis, text_thick, cv::LINE_AA);
    cv::putText(img,
                label,
                cv::Point(static_cast<int>(yl.x - 12 * u - ts.width),
                          static_cast<int>(yl.y + ts.height / 2)),
                kFont,
                font * 0.9,
                axis,
                text_thick,
                cv::LINE_AA);
  }
  cv::rectangle(img,
                cv::Point(left, top),
                cv::Point(right, bottom),
                axis,
                std::max(1, text_thick),
                cv::LINE_AA);

  // Title and axis labels (the y label rotated).
  {
    int base = 0;
    double title_font = font * 1.3;  // shrunk until the title fits the width
    cv::Size ts = cv::getTextSize(options.title, kFont, title_font, text_thick + 1, &base);
    while (ts.width > w - 20 && title_font > 0.3) {
      title_font *= 0.9;
      ts = cv::getTextSize(options.title, kFont, title_font, text_thick + 1, &base);
    }
    cv::putText(img,
                options.title,
                cv::Point((w - ts.width) / 2, static_cast<int>(top - 25 * u)),
                kFont,
                title_font,
                cv::Scalar(0, 0, 0),
                text_thick + 1,
                cv::LINE_AA);
    const cv::Size xs = cv::getTextSize(options.x_label, kFont, font * 1.1, text_thick, &base);
    cv::putText(img,
                options.x_label,
                cv::Point((left + right - xs.width) / 2, static_cast<int>(h - 22 * u)),
                kFont,
                font * 1.1,
                cv::Scalar(0, 0, 0),
                text_thick,
                cv::LINE_AA);
    const cv::Size ys = cv::getTextSize(options.y_label, kFont, font * 1.1, text_thick, &base);
    cv::Mat label(ys.height + base + 6, ys.width + 6, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(label,
                options.y_label,
                cv::Point(3, ys.height + 3),
                kFont,
                font * 1.1,
                cv::Scalar(0, 0, 0),
                text_thick,
                cv::LINE_AA);
    cv::Mat rotated;
    cv::rotate(label, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int x0 = static_cast<int>(12 * u);
    const int y0 = (top + bottom - rotated.rows) / 2;
    if (x0 + rotated.cols <= w && y0 >= 0 && y0 + rotated.rows <= h)
      rotated.copyTo(img(cv::Rect(x0, y0, rotated.cols, rotated.rows)));
  }

  // Curves.
  const int line_thick = std::max(2, static_cast<int>(std::lround(2.5 * u)));
  const int marker_r = std::max(3, static_cast<int>(std::lround(4.5 * u)));
  std::vector<std::vector<cv::Point2d>> pixel_curves;
  for (std::size_t c = 0; c < curves.size(); ++c) {
    std::vector<cv::Point2d> pts;
    for (std::size_t i = 0; i < curves[c].recall.size(); ++i)
      pts.push_back(px(curves[c].recall[i], curves[c].precision[i]));
    const cv::Scalar colour = kColours[c % kColours.size()];
    DrawDashed(img, pts, kDashes[c % kDashes.size()], colour, line_thick);
    for (std::size_t i = 0; i < curves[c].error.size(); ++i) {
      const double x = curves[c].recall[i], y = curves[c].precision[i], e = curves[c].error[i];
      const cv::Point2d lo = px(x, y - e), hi = px(x, y + e);
      const cv::Point2d cap(5 * u, 0);
      cv::line(img, ipt(lo), ipt(hi), colour, std::max(1, line_thick / 2), cv::LINE_AA);
      cv::line(img, ipt(lo - cap), ipt(lo + cap), colour, std::max(1, line_thick / 2), cv::LINE_AA);
      cv::line(img, ipt(hi - cap), ipt(hi + cap), colour, std::max(1, line_thick / 2), cv::LINE_AA);
    }
    const Marker m = static_cast<Marker>(c % 7);
    for (std::size_t i = 0; i < pts.size(); i += std::max<std::size_t>(1, pts.size() / 10))
      DrawMarker(img, pts[i], m, colour, marker_r);
    if (!pts.empty()) DrawMarker(img, pts.back(), m, colour, marker_r);
    pixel_curves.push_back(std::move(pts));
  }

  // Legend, in the corner the curves cross least.
  if (!curves.empty()) {
    int base = 0, text_w = 0, text_h = 0;
    for (const PlotCurve& c : curves) {
      const cv::Size ts = cv::getTextSize(c.label, kFont, font, text_thick, &base);
      text_w = std::max(text_w, ts.width);
      text_h = std::max(text_h, ts.height);
    }
    const int row = static_cast<int>(text_h + 14 * u), sample = static_cast<int>(56 * u),
              pad = static_cast<int>(10 * u);
    const int box_w = pad * 3 + sample + text_w,
              box_h = pad * 2 + row * static_cast<int>(curves.size());
    const int margin = static_cast<int>(12 * u);
    const std::array<cv::Rect, 4> corners = {
        cv::Rect(right - margin - box_w, top + margin, box_w, box_h),             // top right
        cv::Rect(left + margin, bottom - margin - box_h, box_w, box_h),           // bottom left
        cv::Rect(right - margin - box_w, bottom - margin - box_h, box_w, box_h),  // bottom right
        cv::Rect(left + margin, top + margin, box_w, box_h)};                     // top left
    int best = 0;
    double best_cost = 1e300;
    for (int k = 0; k < 4; ++k) {
      double cost = 0;
      for (const auto& pts : pixel_curves) {
        for (std::size_t i = 1; i < pts.size(); ++i) {
          for (int s = 0; s <= 8; ++s) {  // sample each segment
            const cv::Point2d p = pts[i - 1] + (pts[i] - pts[i - 1]) * (s / 8.0);
            cost += corners[k].contains(cv::Point(static_cast<int>(p.x), static_cast<int>(p.y)));
          }
        }
      }
      if (cost < best_cost - 1e-9) best_cost = cost, best = k;
    }
    const cv::Rect box = corners[best] & cv::Rect(0, 0, w, h);
    cv::Mat roi = img(box);
    cv::Mat white(roi.size(), roi.type(), cv::Scalar(255, 255, 255));
    cv::addWeighted(roi, 0.1, white, 0.9, 0, roi);
    cv::rectangle(img, box, cv::Scalar(150, 150, 150), 1, cv::LINE_AA);
    for (std::size_t c = 0; c < curves.size(); ++c) {
      const double y = box.y + pad + row * (c + 0.5);
      const cv::Scalar colour = kColours[c % kColours.size()];
      const cv::Point2d a(box.x + pad, y), b(box.x + pad + sample, y);
      DrawDashed(img, {a, b}, kDashes[c % kDashes.size()], colour, line_thick);
      DrawMarker(img, (a + b) * 0.5, static_cast<Marker>(c % 7), colour, marker_r);
      cv::putText(img,
                  curves[c].label,
                  cv::Point(box.x + 2 * pad + sample, static_cast<int>(y + text_h / 2)),
                  kFont,
                  font,
                  cv::Scalar(0, 0, 0),
                  text_thick,
                  cv::LINE_AA);
    }
  }
  return img;
}

void WritePrecisionRecallPng(const std::filesystem::path& path,
                             std::span<const PlotCurve> curves,
                             const PlotOptions& options) {
  const cv::Mat img = DrawPrecisionRecall(curves, options);
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", img, png)) ThrowIo("cannot encode plot " + path.string());
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  out.close();
  if (!out) ThrowIo("cannot write plot " + path.string());
}

}  // namespace capgrasp::eval
