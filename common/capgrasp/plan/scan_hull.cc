#include "capgrasp/plan/scan_hull.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <string>

#include "capgrasp/geometry/convex_hull.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/util/error.h"

namespace capgrasp::plan {
namespace {

// Every stride-th point, at most `most` of them.
std::vector<Eigen::Vector3d> Strided(std::span<const Eigen::Vector3d> points, std::size_t most) {
  const std::size_t stride = std::max<std::size_t>(1, (points.size() + most - 1) / most);
  std::vector<Eigen::Vector3d> out;
  for (std::size_t i = 0; i < points.size(); i += stride) out.push_back(points[i]);
  return out;
}

Eigen::Vector3d Mirror(const Eigen::Vector3d& p, const Eigen::Vector3d& c, double offset) {
  return p - 2.0 * (p.dot(c) - offset) * c;
}

// Each frame's object pixels grown by the margin (a square of 2 margin + 1 pixels), once per
// scan rather than searched around every tested point.
std::vector<cv::Mat> GrownMasks(const ScanFrames& scan, int margin_px) {
  std::vector<cv::Mat> out;
  const cv::Mat square =
      cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * margin_px + 1, 2 * margin_px + 1));
  for (const cv::Mat& mask : scan.masks) {
    cv::Mat grown;
    cv::dilate(mask, grown, square);
    out.push_back(grown);
  }
  return out;
}

// Whether the frames saw something that contradicts a surface point at `x` (world): a seen
// depth behind it (the camera saw through it), or no object pixel within the margin of where
// it would show (the camera saw past the object).
bool Contradicted(const ScanFrames& scan,
                  const std::vector<Eigen::Isometry3d>& camera_from_world,
                  const std::vector<cv::Mat>& grown_masks,
                  const Eigen::Vector3d& x,
                  const ScanHullOptions& o) {
  for (std::size_t f = 0; f < scan.size(); ++f) {
    const Eigen::Vector3d pc = camera_from_world[f] * x;
    if (pc.z() <= 0) continue;
    const PinholeIntrinsics& in = scan.frames[f].intrinsics;
    const Eigen::Vector2d uv = in.Project(pc);
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    if (u < 0 || v < 0 || u >= in.width || v >= in.height) continue;  // not seen by this camera
    if (scan.masks[f].at<std::uint8_t>(v, u) != 0) {
      const float seen = scan.depth[f].at(u, v);
      if (seen > 0 && pc.z() < seen - o.depth_tolerance_m) return true;
    } else if (grown_masks[f].at<std::uint8_t>(v, u) == 0) {
      return true;
    }
  }
  return false;
}

}  // namespace

void ScanHullOptions::Validate() const {
  auto bad = [](const std::string& field, double value, const char* rule) {
    ThrowInvalid("ScanHullOptions." + field + " = " + std::to_string(value) + ": " + rule);
  };
  if (offsets < 2) bad("offsets", offsets, "must be >= 2");
  if (silhouette_margin_px < 0 || silhouette_margin_px > 50)
    bad("silhouette_margin_px", silhouette_margin_px, "must be in [0, 50]");
  if (test_points < 10) bad("test_points", static_cast<double>(test_points), "must be >= 10");
  if (hull_points < 10) bad("hull_points", static_cast<double>(hull_points), "must be >= 10");
  if (!(depth_tolerance_m >= 0) || !std::isfinite(depth_tolerance_m))
    bad("depth_tolerance_m", depth_tolerance_m, "must be finite and >= 0");
  if (!(inlier_radius_fraction > 0) || !(inlier_radius_fraction < 1))
    bad("inlier_radius_fraction", inlier_radius_fraction, "must be in (0, 1)");
}

double DepthInsideConvex(const Mesh& hull, const Eigen::Vector3d& p) {
  double depth = std::numeric_limits<double>::infinity();
  for (std::size_t t = 0; t < hull.triangles.size(); ++t) {
    const Eigen::Vector3d n = hull.TriangleNormal(t);
    if (n.isZero()) continue;
    const double d = n.dot(p - hull.vertices[hull.triangles[t](0)].cast<double>());
    if (d > 0) return 0;
    depth = std::min(depth, -d);
  }
  return std::isfinite(depth) ? depth : 0;
}

ScanHull CompleteScan(const ScanFrames& scan,
                      std::span<const Eigen::Vector3d> points,
                      const Eigen::Vector3d& center_direction,
                      const ScanHullOptions& options) {
  options.Validate();
  if (points.size() < 10)
    ThrowInvalid("scan hull: " + std::to_string(points.size()) +
                 " scan points, at least 10 needed");
  const Eigen::Vector3d c = center_direction.normalized();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  double extent = 0;
  for (const Eigen::Vector3d& p : points) extent = std::max(extent, (p - centroid).norm());

  std::vector<Eigen::Isometry3d> camera_from_world;
  for (const DepthFrame& f : scan.frames) camera_from_world.push_back(f.camera_to_world.inverse());
  const std::vector<cv::Mat> grown = GrownMasks(scan, options.silhouette_margin_px);
  const std::vector<Eigen::Vector3d> tested = Strided(points, options.test_points);
  double hi = -std::numeric_limits<double>::infinity(), lo = -hi;
  for (const Eigen::Vector3d& p : points) {
    hi = std::max(hi, p.dot(c));
    lo = std::min(lo, p.dot(c));
  }
  // Plane depths from the scan's front to a scan size behind its back.
  std::vector<int> count(static_cast<std::size_t>(options.offsets));
  auto offset_at = [&](int j) { return hi - (hi - lo + extent) * j / (options.offsets - 1); };
  for (int j = 0; j < options.offsets; ++j)
    for (const Eigen::Vector3d& p : tested)
      count[j] += Contradicted(scan, camera_from_world, grown, Mirror(p, c, offset_at(j)), options);
  // The middle of the run of depths around the fewest within 1% of the tested points of it.
  const int least = *std::min_element(count.begin(), count.end());
  const int slack = static_cast<int>(tested.size() / 100);
  const int at = static_cast<int>(std::find(count.begin(), count.end(), least) - count.begin());
  int first = at, last = at;
  while (first > 0 && count[first - 1] <= least + slack) --first;
  while (last + 1 < options.offsets && count[last + 1] <= least + slack) ++last;

  ScanHull out;
  out.plane_offset_m = offset_at((first + last) / 2);
  out.contradicted_share = static_cast<double>(least) / static_cast<double>(tested.size());
  std::vector<Eigen::Vector3d> cloud = Strided(points, options.hull_points);
  const std::size_t seen = cloud.size();
  for (std::size_t i = 0; i < seen; ++i) cloud.push_back(Mirror(cloud[i], c, out.plane_offset_m));
  out.mesh = ConvexHullMesh(cloud);
  std::vector<Eigen::Vector3d> corners;
  for (const Eigen::Vector3f& v : out.mesh.vertices) corners.push_back(v.cast<double>());
  BoundingSphere(corners, out.centroid, out.radius_m);
  const double inlier = options.inlier_radius_fraction * out.radius_m;
  const std::vector<Eigen::Vector3d> fit = Strided(points, 1000);
  int near = 0;
  for (const Eigen::Vector3d& p : fit) near += DepthInsideConvex(out.mesh, p) <= inlier;
  out.inlier_fraction = static_cast<double>(near) / static_cast<double>(fit.size());
  return out;
}

}  // namespace capgrasp::plan
