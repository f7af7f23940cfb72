#include "capgrasp/features/sift.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <tuple>

#include "capgrasp/util/error.h"
#include "capgrasp/util/json_fields.h"

namespace capgrasp {

std::string_view SiftSamplingName(SiftSampling sampling) {
  switch (sampling) {
    case SiftSampling::kDetector:
      return "detector";
    case SiftSampling::kDense:
      return "dense";
  }
  ThrowInvalid("unknown SiftSampling " + std::to_string(static_cast<int>(sampling)));
}

void SiftOptions::Validate() const {
  auto bad = [](const std::string& field, double v, const char* want) {
    std::ostringstream os;
    os << "SiftOptions." << field << " = " << v << ": must be " << want;
    ThrowInvalid(os.str());
  };
  if (max_features < 0) bad("max_features", max_features, ">= 0");
  if (octave_layers < 1 || octave_layers > 10) bad("octave_layers", octave_layers, "in [1, 10]");
  if (!(contrast_threshold > 0)) bad("contrast_threshold", contrast_threshold, "> 0");
  if (!(edge_threshold > 0)) bad("edge_threshold", edge_threshold, "> 0");
  if (!(sigma > 0)) bad("sigma", sigma, "> 0");
  if (dense_step_px < 1) bad("dense_step_px", dense_step_px, ">= 1");
  if (!(dense_size_px > 0)) bad("dense_size_px", dense_size_px, "> 0");
  SiftSamplingName(sampling);
}

SiftOptions SiftOptions::FromJson(const std::string& json, const std::string& where) {
  const nlohmann::json j = ParseJsonObject(json, where);
  JsonFields f(j, where);
  SiftOptions o;
  const std::string sampling = f.Get<std::string>("sampling");
  if (sampling == SiftSamplingName(SiftSampling::kDetector)) {
    o.sampling = SiftSampling::kDetector;
    o.max_features = f.Get<int>("max_features");
    o.octave_layers = f.Get<int>("octave_layers");
    o.contrast_threshold = f.Get<double>("contrast_threshold");
    o.edge_threshold = f.Get<double>("edge_threshold");
    o.sigma = f.Get<double>("sigma");
  } else if (sampling == SiftSamplingName(SiftSampling::kDense)) {
    o.sampling = SiftSampling::kDense;
    o.dense_step_px = f.Get<int>("dense_step_px");
    o.dense_size_px = f.Get<double>("dense_size_px");
  } else {
    ThrowInvalid(f.Path("sampling") + ": unknown sampling '" + sampling + "'");
  }
  if (const auto d = f.Get<std::string>("descriptor"); d != "opencv_sift_uint8")
    ThrowInvalid(f.Path("descriptor") + ": unknown descriptor '" + d + "'");
  f.Done();
  o.Validate();
  return o;
}

std::string SiftOptions::ToJson() const {
  nlohmann::json j;
  j["sampling"] = std::string(SiftSamplingName(sampling));
  if (sampling == SiftSampling::kDetector) {
    j["max_features"] = max_features;
    j["octave_layers"] = octave_layers;
    j["contrast_threshold"] = contrast_threshold;
    j["edge_threshold"] = edge_threshold;
    j["sigma"] = sigma;
  } else {
    j["dense_step_px"] = dense_step_px;
    j["dense_size_px"] = dense_size_px;
  }
  j["descriptor"] = "opencv_sift_uint8";
  return j.dump();
}

namespace {

std::vector<cv::KeyPoint> DenseKeypoints(const cv::Mat& image8, const SiftOptions& o) {
  // Grid points whose neighbourhood (half the keypoint size) touches the silhouette.
  cv::Mat mask = image8 > 0;
  const int radius = std::max(1, static_cast<int>(std::lround(o.dense_size_px / 2)));
  cv::dilate(
      mask,
      mask,
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1)));
  std::vector<cv::KeyPoint> kps;
  const int s = o.dense_step_px;
  for (int y = s / 2; y < image8.rows; y += s)
    for (int x = s / 2; x < image8.cols; x += s)
      if (mask.at<std::uint8_t>(y, x))
        kps.emplace_back(
            static_cast<float>(x), static_cast<float>(y), static_cast<float>(o.dense_size_px), 0.f);
  return kps;
}

}  // namespace

ViewFeatures ExtractSift(const cv::Mat& image8, const SiftOptions& options) {
  options.Validate();
  if (image8.empty() || image8.type() != CV_8UC1)
    ThrowInvalid("ExtractSift: need a non-empty CV_8UC1 image, got type " +
                 std::to_string(image8.type()) + " of " + std::to_string(image8.cols) + " x " +
                 std::to_string(image8.rows));
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(options.max_features,
                                            options.octave_layers,
                                            options.contrast_threshold,
                                            options.edge_threshold,
                                            options.sigma);
  auto before = [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
    return std::tie(a.pt.y, a.pt.x, a.size, a.angle, a.response, a.octave) <
           std::tie(b.pt.y, b.pt.x, b.size, b.angle, b.response, b.octave);
  };
  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  if (options.sampling == SiftSampling::kDense) {
    kps = DenseKeypoints(image8, options);
  } else {
    // Detection and descriptors on one scale space. OpenCV describes given keypoints on a
    // pyramid that starts at their lowest octave, so that equals the detector's (upsampled)
    // pyramid only when a keypoint lies in its first octave (-1); otherwise the descriptors are
    // computed again below from the keypoints, as given keypoints always were.
    cv::Mat found;
    sift->detectAndCompute(image8, cv::noArray(), kps, found, false);
    const bool first_octave = std::any_of(
        kps.begin(), kps.end(), [](const cv::KeyPoint& k) { return (k.octave & 255) == 255; });
    if (first_octave && !kps.empty()) {
      // A fixed order, independent of OpenCV's threads; each descriptor row moves with its
      // keypoint.
      std::vector<int> order(kps.size());
      for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
      std::sort(order.begin(), order.end(), [&](int a, int b) { return before(kps[a], kps[b]); });
      std::vector<cv::KeyPoint> sorted(kps.size());
      desc.create(found.rows, found.cols, found.type());
      for (std::size_t i = 0; i < order.size(); ++i) {
        sorted[i] = kps[order[i]];
        found.row(order[i]).copyTo(desc.row(static_cast<int>(i)));
      }
      kps = std::move(sorted);
    }
  }
  ViewFeatures out;
  if (kps.empty()) return out;
  if (desc.empty()) {
    // A fixed order, independent of OpenCV's threads.
    std::sort(kps.begin(), kps.end(), before);
    sift->compute(image8, kps, desc);
  }
  CAPGRASP_CHECK(desc.rows == static_cast<int>(kps.size()) && desc.cols == 128,
                 "ExtractSift: OpenCV returned descriptors of an unexpected shape");
  cv::Mat desc32;
  desc.convertTo(desc32, CV_32F);
  out.keypoints.reserve(kps.size());
  out.descriptors.resize(kps.size() * 128);
  for (int i = 0; i < desc32.rows; ++i) {
    const cv::KeyPoint& k = kps[i];
    out.keypoints.push_back({k.pt.x, k.pt.y, k.size, k.angle});
    const float* row = desc32.ptr<float>(i);
    for (int c = 0; c < 128; ++c) {
      const float v = std::isfinite(row[c]) ? row[c] : 0.f;
      out.descriptors[static_cast<std::size_t>(i) * 128 + c] =
          static_cast<std::uint8_t>(std::clamp(std::lround(v), 0l, 255l));
    }
  }
  return out;
}

}  // namespace capgrasp
