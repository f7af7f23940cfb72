#include "capgrasp/features/view_shape.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp {

void ViewShapeOptions::Validate() const {
  auto bad = [](const std::string& what) {
    throw Error(ErrorKind::kInvalidInput, "ViewShapeOptions: " + what);
  };
  if (order < 0 || order > 30) bad("order " + std::to_string(order) + " not in [0, 30]");
  if (grid < 8 || grid > 512) bad("grid " + std::to_string(grid) + " not in [8, 512]");
  if (!(relief_weight >= 0 && relief_weight <= 100))
    bad("relief_weight " + std::to_string(relief_weight) + " not in [0, 100]");
}

namespace {

double Factorial(int k) {
  double f = 1;
  for (int i = 2; i <= k; ++i) f *= i;
  return f;
}

// R_nm(rho), the Zernike radial polynomial (n - m even, m >= 0).
double Radial(int n, int m, double rho) {
  double r = 0;
  for (int k = 0; k <= (n - m) / 2; ++k) {
    const double c = (k % 2 ? -1.0 : 1.0) * Factorial(n - k) /
                     (Factorial(k) * Factorial((n + m) / 2 - k) * Factorial((n - m) / 2 - k));
    r += c * std::pow(rho, n - 2 * k);
  }
  return r;
}

}  // namespace

ViewShaper::ViewShaper(const ViewShapeOptions& options) : options_(options) {
  options_.Validate();
  const int g = options_.grid;
  const double area = 4.0 / (static_cast<double>(g) * g);  // a pixel of [-1, 1]^2
  for (int n = 0; n <= options_.order; ++n)
    for (int m = n % 2; m <= n; m += 2) {
      orders_.push_back(n);
      repetitions_.push_back(m);
      std::vector<float> re(static_cast<std::size_t>(g) * g, 0.f), im(re.size(), 0.f);
      const double norm = (n + 1) / std::numbers::pi * area;
      for (int y = 0; y < g; ++y)
        for (int x = 0; x < g; ++x) {
          const double px = (2.0 * x + 1 - g) / g, py = (2.0 * y + 1 - g) / g;
          const double rho = std::hypot(px, py);
          if (rho > 1) continue;
          const double theta = std::atan2(py, px), r = Radial(n, m, rho) * norm;
          re[static_cast<std::size_t>(y) * g + x] = static_cast<float>(r * std::cos(m * theta));
          im[static_cast<std::size_t>(y) * g + x] = static_cast<float>(-r * std::sin(m * theta));
        }
      basis_re_.push_back(std::move(re));
      basis_im_.push_back(std::move(im));
    }
}

ViewShape ViewShaper::Describe(const cv::Mat& image8) const {
  if (image8.type() != CV_8UC1 || image8.rows != image8.cols || image8.empty())
    throw Error(ErrorKind::kInvalidInput,
                "ViewShaper::Describe: a canonical view is square CV_8UC1, got " +
                    std::to_string(image8.cols) + " x " + std::to_string(image8.rows) +
                    " of type " + std::to_string(image8.type()));
  if (cv::countNonZero(image8) == 0) return {};
  cv::Mat mask, relief;
  cv::Mat(image8 > 0).convertTo(mask, CV_32F, 1.0 / 255);
  image8.convertTo(relief, CV_32F, 1.0 / 255);
  const cv::Size size(options_.grid, options_.grid);
  cv::resize(mask, mask, size, 0, 0, cv::INTER_AREA);
  cv::resize(relief, relief, size, 0, 0, cv::INTER_AREA);
  const std::size_t pixels = static_cast<std::size_t>(options_.grid) * options_.grid;
  const float* fm = mask.ptr<float>();
  const float* fr = relief.ptr<float>();
  ViewShape s;
  s.values.resize(2 * orders_.size());
  for (std::size_t k = 0; k < orders_.size(); ++k) {
    double mr = 0, mi = 0, rr = 0, ri = 0;
    const float* bre = basis_re_[k].data();
    const float* bim = basis_im_[k].data();
    for (std::size_t p = 0; p < pixels; ++p) {
      mr += fm[p] * bre[p];
      mi += fm[p] * bim[p];
      rr += fr[p] * bre[p];
      ri += fr[p] * bim[p];
    }
    s.values[k] = static_cast<float>(std::hypot(mr, mi));
    s.values[orders_.size() + k] = static_cast<float>(std::hypot(rr, ri));
  }
  return s;
}

double ViewShaper::Distance(const ViewShape& a, const ViewShape& b) const {
  if (a.Empty() || b.Empty() || a.values.size() != b.values.size())
    return std::numeric_limits<double>::infinity();
  const std::size_t half = a.values.size() / 2;
  double sil = 0, rel = 0;
  for (std::size_t k = 0; k < half; ++k) sil += std::abs(a.values[k] - b.values[k]);
  for (std::size_t k = half; k < a.values.size(); ++k) rel += std::abs(a.values[k] - b.values[k]);
  return sil + options_.relief_weight * rel;
}

double ViewShaper::ScanDistance(std::span<const ViewShape> frames,
                                std::span<const ViewShape> views) const {
  double sum = 0;
  int counted = 0;
  for (const ViewShape& f : frames) {
    if (f.Empty()) continue;
    double best = std::numeric_limits<double>::infinity();
    for (const ViewShape& v : views) best = std::min(best, Distance(f, v));
    if (!std::isfinite(best)) continue;
    sum += best;
    ++counted;
  }
  return counted ? sum / counted : std::numeric_limits<double>::infinity();
}

}  // namespace capgrasp
