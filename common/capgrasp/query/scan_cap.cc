#include "capgrasp/query/scan_cap.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <opencv2/imgproc.hpp>

#include "capgrasp/geometry/stats.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/thread_pool.h"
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
  if (!(sphere_distance_factor > 1))
    ThrowInvalid("QueryCapOptions.sphere_distance_factor must be > 1");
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
  const cv::Mat valid = d > 0;
  // Components are found on the valid pixels grown by 2 px: a sensor loses a thin band along
  // the depth jumps inside an object (a handle before its body), which must not cut it apart.
  cv::Mat grown;
  cv::dilate(valid, grown, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(grown, labels, stats, centroids, 8, CV_32S);
  int best = 0, best_area = 0;
  for (int i = 1; i < n; ++i)
    if (stats.at<int>(i, cv::CC_STAT_AREA) > best_area)
      best_area = stats.at<int>(i, cv::CC_STAT_AREA), best = i;
  if (best == 0) return cv::Mat::zeros(depth.height, depth.width, CV_8U);
  return (labels == best) & valid;
}

namespace {

std::vector<Eigen::Vector3d> BackProjectMasked(const DepthFrame& frame,
                                               const DepthImage& depth,
                                               const cv::Mat& mask,
                                               int stride) {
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

}  // namespace

std::vector<Eigen::Vector3d> BackProject(const DepthFrame& frame, int stride) {
  const DepthImage depth = DepthImageFromMillimetres(frame.depth_mm);
  return BackProjectMasked(frame, depth, ObjectMask(depth), stride);
}

std::vector<Eigen::Vector3d> ScanFrames::AllPoints() const {
  std::vector<Eigen::Vector3d> all;
  for (const auto& pts : points) all.insert(all.end(), pts.begin(), pts.end());
  return all;
}

ScanFrames PrepareScanFrames(std::span<const DepthFrame> frames) {
  if (frames.empty()) ThrowInvalid("scan: no depth frames");
  for (std::size_t i = 0; i < frames.size(); ++i) CheckFrame(frames[i], i);
  ScanFrames scan;
  scan.frames.assign(frames.begin(), frames.end());
  for (const DepthFrame& f : frames) {
    scan.depth.push_back(DepthImageFromMillimetres(f.depth_mm));
    scan.masks.push_back(ObjectMask(scan.depth.back()));
    scan.points.push_back(BackProjectMasked(f, scan.depth.back(), scan.masks.back(), 2));
  }
  return scan;
}

Bag CanonicalViewBag(const cv::Mat& image8,
                     const Quantiser& quantiser,
                     const SiftOptions& sift,
                     int* features) {
  const ViewFeatures f = ExtractSift(image8, sift);
  *features += f.count();
  if (f.count() == 0) return Bag(quantiser.size());
  return Bag::FromCodewords(quantiser.size(), quantiser.Nearest(f.descriptors));
}

QueryCap BuildQueryCap(std::span<const DepthFrame> frames,
                       const Quantiser& quantiser,
                       const QueryCapOptions& options) {
  options.Validate();
  return BuildQueryCap(PrepareScanFrames(frames), quantiser, options);
}

QueryCap BuildQueryCap(const ScanFrames& scan,
                       const Quantiser& quantiser,
                       const QueryCapOptions& options,
                       ThreadPool* pool) {
  options.Validate();
  if (scan.frames.empty()) ThrowInvalid("scan: no depth frames");
  const std::span<const DepthFrame> frames = scan.frames;
  QueryCap q;
  q.cap = Bag(quantiser.size());

  // Object points of all frames: the centroid (and, for the sphere framing, a sphere).
  const std::vector<std::vector<Eigen::Vector3d>>& per_frame = scan.points;
  std::size_t total = 0;
  for (const auto& pts : per_frame) total += pts.size();
  if (total == 0) ThrowInvalid("scan: no object pixel in any frame");
  for (const auto& pts : per_frame)
    for (const auto& p : pts) q.centroid += p;
  q.centroid /= static_cast<double>(total);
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
    if (dirs[i].dot(mean) > best_cos + 1e-12)
      best_cos = dirs[i].dot(mean), q.central_frame = static_cast<int>(i);
  }
  q.center_direction = dirs[q.central_frame];
  for (const auto& d : dirs)
    q.half_angle_rad =
        std::max(q.half_angle_rad, std::acos(std::clamp(d.dot(q.center_direction), -1.0, 1.0)));
  q.omega_sr = 2 * std::numbers::pi * (1 - std::cos(q.half_angle_rad));
  q.omega = NearestStandardSolidAngle(q.half_angle_rad);

  // Sphere framing: the bounding sphere of the visible points stands in for the model's.
  Eigen::Vector3d sphere_c = q.centroid;
  double sphere_r = 0;
  if (options.framing == Framing::kSphere) BoundingSphere(scan.AllPoints(), sphere_c, sphere_r);
  if (options.keep_debug) q.points = scan.AllPoints();

  // Each frame's canonical view and bag, on its own (in parallel when there is a pool), ORed
  // in frame order.
  std::vector<cv::Mat> views(frames.size());
  std::vector<int> features(frames.size(), 0);
  q.frame_bags.assign(frames.size(), Bag(quantiser.size()));
  auto frame_bag = [&](std::size_t i) {
    const DepthImage& depth = scan.depth[i];
    CanonicalView view;
    if (options.framing == Framing::kSilhouette) {
      view = MakeSilhouetteView(depth, frames[i].intrinsics, options.canonical);
    } else {
      const Eigen::Vector3d c_cam = frames[i].camera_to_world.inverse() * sphere_c;
      view = MakeSphereView(depth,
                            frames[i].intrinsics,
                            c_cam,
                            sphere_r,
                            SphereFill(options.sphere_distance_factor),
                            options.canonical.size);
    }
    if (options.keep_debug) views[i] = view.image8;
    if (view.pixels == 0) return;
    q.frame_bags[i] = CanonicalViewBag(view.image8, quantiser, options.sift, &features[i]);
  };
  if (pool && frames.size() > 1)
    pool->ParallelFor(frames.size(), frame_bag);
  else
    for (std::size_t i = 0; i < frames.size(); ++i) frame_bag(i);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    q.features += features[i];
    q.cap |= q.frame_bags[i];
  }
  if (options.keep_debug) q.canonical_views = std::move(views);
  return q;
}

}  // namespace capgrasp
