#include "capgrasp/query/scan_cap.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <opencv2/imgproc.hpp>

#include "capgrasp/geometry/stats.h"
#include "capgrasp/util/error.h"
#include "capgrasp/views/depth_render.h"
#include "capgrasp/views/sensor.h"

namespace capgrasp {
namespace {

void CheckFrame(const DepthFrame& f, std::size_t i) {
  const std::string what = "scan frame " + std::to_string(i);
  if (f.depth_mm.empty() || f.depth_mm.type() != CV_16UC1)
    ThrowInvalid(what + ": depth must be a 16-bit single-channel image in millimetres");
  f.intrinsics.Validate();
  if (f.depth_mm.cols != f.intrinsics.width || f.depth_mm.rows != f.intrinsics.height)
    ThrowInvalid(what + ": depth image " + std::to_string(f.depth_mm.cols) + "x" +
                 std::to_string(f.depth_mm.rows) + " does not match the intrinsics " +
                 std::to_string(f.intrinsics.width) + "x" + std::to_string(f.intrinsics.height));
  ValidateRigidPose(f.camera_to_world, what.c_str());
}

}  // namespace

void QueryCapOptions::Validate() const {
  canonical.Validate();
  sift.Validate();
  if (!(sphere_distance_factor > 1)) ThrowInvalid("QueryCapOptions.sphere_distance_factor must be > 1");
  if (depth_median_px != 0 && (depth_median_px < 3 || depth_median_px % 2 == 0 || depth_median_px > 15))
    ThrowInvalid("QueryCapOptions.depth_median_px = " + std::to_string(depth_median_px) +
                 ": must be 0 (off) or odd in [3, 15]");
}

cv::Mat MedianFilterDepth(const cv::Mat& depth_mm, int window) {
  if (depth_mm.empty() || depth_mm.type() != CV_16UC1)
    ThrowInvalid("MedianFilterDepth: depth must be a 16-bit single-channel image");
  if (window < 3 || window % 2 == 0) ThrowInvalid("MedianFilterDepth: window " + std::to_string(window) + " must be odd and >= 3");
  const int h = window / 2;
  const int area = window * window;
  cv::Mat out = cv::Mat::zeros(depth_mm.size(), CV_16UC1);
  std::vector<std::uint16_t> vals;
  vals.reserve(static_cast<std::size_t>(area));
  for (int v = 0; v < depth_mm.rows; ++v) {
    for (int u = 0; u < depth_mm.cols; ++u) {
      vals.clear();
      for (int dv = -h; dv <= h; ++dv) {
        const int y = v + dv;
        if (y < 0 || y >= depth_mm.rows) continue;
        const std::uint16_t* row = depth_mm.ptr<std::uint16_t>(y);
        for (int du = -h; du <= h; ++du) {
          const int x = u + du;
          if (x >= 0 && x < depth_mm.cols && row[x] != 0) vals.push_back(row[x]);
        }
      }
      const bool valid = depth_mm.at<std::uint16_t>(v, u) != 0;
      if (vals.empty() || (!valid && 2 * static_cast<int>(vals.size()) < area)) continue;
      std::nth_element(vals.begin(), vals.begin() + vals.size() / 2, vals.end());
      out.at<std::uint16_t>(v, u) = vals[vals.size() / 2];
    }
  }
  return out;
}

SolidAngle NearestStandardSolidAngle(double half_angle_rad) {
  SolidAngle best = SolidAngle::k0;
  double best_diff = 1e9;
  for (SolidAngle omega : kStandardSolidAngles) {
    const double d = std::abs(CapHalfAngle(Steradians(omega)) - half_angle_rad);
    if (d < best_diff - 1e-12) best_diff = d, best = omega;
  }
  return best;
}

cv::Mat ObjectMask(const DepthImage& depth) {
  const cv::Mat d(depth.height, depth.width, CV_32F, const_cast<float*>(depth.depth.data()));
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(d > 0, labels, stats, centroids, 8, CV_32S);
  int best = 0, best_area = 0;
  for (int i = 1; i < n; ++i)
    if (stats.at<int>(i, cv::CC_STAT_AREA) > best_area) best_area = stats.at<int>(i, cv::CC_STAT_AREA), best = i;
  if (best == 0) return cv::Mat::zeros(depth.height, depth.width, CV_8U);
  return labels == best;
}

std::vector<Eigen::Vector3d> BackProject(const DepthFrame& frame, int stride) {
  const DepthImage depth = DepthImageFromMillimetres(frame.depth_mm);
  const cv::Mat mask = ObjectMask(depth);
  std::vector<Eigen::Vector3d> pts;
  for (int v = 0; v < depth.height; v += stride) {
    for (int u = 0; u < depth.width; u += stride) {
      if (!mask.at<std::uint8_t>(v, u)) continue;
      const double z = depth.at(u, v);
      pts.push_back(frame.camera_to_world * (frame.intrinsics.PixelRay(u, v) * z));
    }
  }
  return pts;
}

QueryCap BuildQueryCap(std::span<const DepthFrame> frames,
                       const Quantiser& quantiser,
                       const QueryCapOptions& options) {
  options.Validate();
  if (frames.empty()) ThrowInvalid("scan: no depth frames");
  for (std::size_t i = 0; i < frames.size(); ++i) CheckFrame(frames[i], i);
  QueryCap q;
  q.cap = Bag(quantiser.size());

  // Object points of all frames: the centroid (and, for the sphere framing, a sphere).
  std::vector<std::vector<Eigen::Vector3d>> per_frame(frames.size());
  std::size_t total = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    per_frame[i] = BackProject(frames[i], 2);
    total += per_frame[i].size();
  }
  if (total == 0) ThrowInvalid("scan: no object pixel in any frame");
  for (const auto& pts : per_frame)
    for (const auto& p : pts) q.centroid += p;
  q.centroid /= static_cast<double>(total);
  for (const auto& pts : per_frame) q.points.insert(q.points.end(), pts.begin(), pts.end());

  // Directions from the object to each camera; the centre view is the frame nearest their mean.
  std::vector<Eigen::Vector3d> dirs;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& f : frames) {
    dirs.push_back((f.camera_to_world.translation() - q.centroid).normalized());
    mean += dirs.back();
  }
  if (mean.norm() < 1e-9) mean = dirs.front();
  mean.normalize();
  double best_cos = -2;
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    if (dirs[i].dot(mean) > best_cos + 1e-12) best_cos = dirs[i].dot(mean), q.central_frame = static_cast<int>(i);
  }
  q.center_direction = dirs[q.central_frame];
  for (const auto& d : dirs)
    q.half_angle_rad = std::max(q.half_angle_rad, std::acos(std::clamp(d.dot(q.center_direction), -1.0, 1.0)));
  q.omega_sr = 2 * std::numbers::pi * (1 - std::cos(q.half_angle_rad));
  q.omega = NearestStandardSolidAngle(q.half_angle_rad);

  // Sphere framing: the bounding sphere of the visible points stands in for the model's.
  Eigen::Vector3d sphere_c = q.centroid;
  double sphere_r = 0;
  if (options.framing == Framing::kSphere) {
    BoundingSphere(q.points, sphere_c, sphere_r);
  }

  for (std::size_t i = 0; i < frames.size(); ++i) {
    q.frame_bags.emplace_back(quantiser.size());
    const DepthImage depth = DepthImageFromMillimetres(
        options.depth_median_px > 0 ? MedianFilterDepth(frames[i].depth_mm, options.depth_median_px)
                                    : frames[i].depth_mm);
    CanonicalView view;
    if (options.framing == Framing::kSilhouette) {
      view = MakeSilhouetteView(depth, frames[i].intrinsics, options.canonical);
    } else {
      const Eigen::Vector3d c_cam = frames[i].camera_to_world.inverse() * sphere_c;
      view = MakeSphereView(depth, frames[i].intrinsics, c_cam, sphere_r,
                            SphereFill(options.sphere_distance_factor), options.canonical.size);
    }
    q.canonical_views.push_back(view.image8);
    if (view.pixels == 0) continue;
    const ViewFeatures f = ExtractSift(view.image8, options.sift);
    q.features += f.count();
    if (f.count() == 0) continue;
    const std::vector<int> words = quantiser.Nearest(f.descriptors);
    q.frame_bags.back() = Bag::FromCodewords(quantiser.size(), words);
    q.cap |= q.frame_bags.back();
  }
  return q;
}

}  // namespace capgrasp
