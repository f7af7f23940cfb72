#include "capgrasp/query/scan_cap.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "capgrasp/geometry/stats.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/util/error.h"
#include "capgrasp/views/depth_render.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/model_views.h"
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
  if (!(mesh_max_jump_px > 0)) ThrowInvalid("QueryCapOptions.mesh_max_jump_px must be > 0");
  if (fusion == QueryFusion::kTsdf) tsdf.Validate();
  if (words_per_feature < 1 || words_per_feature > 16)
    ThrowInvalid("QueryCapOptions.words_per_feature = " + std::to_string(words_per_feature) +
                 ": must be in [1, 16]");
  if (!(depth_smooth_px >= 0 && depth_smooth_px <= 10))
    ThrowInvalid("QueryCapOptions.depth_smooth_px must be in [0, 10] (0: off)");
  if (depth_median_px != 0 &&
      (depth_median_px < 3 || depth_median_px % 2 == 0 || depth_median_px > 15))
    ThrowInvalid("QueryCapOptions.depth_median_px = " + std::to_string(depth_median_px) +
                 ": must be 0 (off) or odd in [3, 15]");
}

cv::Mat MedianFilterDepth(const cv::Mat& depth_mm, int window) {
  if (depth_mm.empty() || depth_mm.type() != CV_16UC1)
    ThrowInvalid("MedianFilterDepth: depth must be a 16-bit single-channel image");
  if (window < 3 || window % 2 == 0)
    ThrowInvalid("MedianFilterDepth: window " + std::to_string(window) + " must be odd and >= 3");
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
    if (stats.at<int>(i, cv::CC_STAT_AREA) > best_area)
      best_area = stats.at<int>(i, cv::CC_STAT_AREA), best = i;
  if (best == 0) return cv::Mat::zeros(depth.height, depth.width, CV_8U);
  return labels == best;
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
                     int* features,
                     int words_per_feature) {
  const ViewFeatures f = ExtractSift(image8, sift);
  *features += f.count();
  if (f.count() == 0) return Bag(quantiser.size());
  return Bag::FromCodewords(quantiser.size(),
                            quantiser.NearestWords(f.descriptors, words_per_feature));
}

DepthImage SmoothDepth(const DepthImage& depth,
                       double sigma_px,
                       double max_jump_px,
                       const PinholeIntrinsics& intrinsics) {
  if (!(sigma_px > 0) || !(max_jump_px > 0))
    ThrowInvalid("SmoothDepth: sigma_px and max_jump_px must be > 0");
  const int h = static_cast<int>(std::ceil(2.5 * sigma_px));
  std::vector<double> kernel(2 * h + 1);
  for (int d = -h; d <= h; ++d) kernel[d + h] = std::exp(-0.5 * d * d / (sigma_px * sigma_px));
  const double focal = 0.5 * (intrinsics.fx + intrinsics.fy);
  DepthImage out = depth;
  out.cos_incidence.clear();
  for (int v = 0; v < depth.height; ++v) {
    for (int u = 0; u < depth.width; ++u) {
      const double z = depth.at(u, v);
      if (!(z > 0)) continue;
      const double gate = max_jump_px * z / focal;
      double sum = 0, weight = 0;
      for (int dv = -h; dv <= h; ++dv) {
        const int y = v + dv;
        if (y < 0 || y >= depth.height) continue;
        for (int du = -h; du <= h; ++du) {
          const int x = u + du;
          if (x < 0 || x >= depth.width) continue;
          const double zn = depth.at(x, y);
          if (!(zn > 0) || std::abs(zn - z) > gate) continue;
          const double w = kernel[dv + h] * kernel[du + h];
          sum += w * zn;
          weight += w;
        }
      }
      out.depth[static_cast<std::size_t>(v) * depth.width + u] = static_cast<float>(sum / weight);
    }
  }
  return out;
}

namespace {

// The frame's depth as the query sees it: the optional median (millimetres), then the optional
// smoothing (metres).
DepthImage QueryDepth(const ScanFrames& scan, std::size_t i, const QueryCapOptions& options) {
  const DepthFrame& frame = scan.frames[i];
  DepthImage depth =
      options.depth_median_px > 0
          ? DepthImageFromMillimetres(MedianFilterDepth(frame.depth_mm, options.depth_median_px))
          : scan.depth[i];
  if (options.depth_smooth_px > 0)
    depth = SmoothDepth(depth, options.depth_smooth_px, options.mesh_max_jump_px, frame.intrinsics);
  return depth;
}

// The object mask of QueryDepth(scan, i): the prepared one unless the median changed which
// pixels are valid (the smoothing keeps them: each valid pixel averages itself and neighbours).
cv::Mat QueryMask(const ScanFrames& scan,
                  std::size_t i,
                  const DepthImage& depth,
                  const QueryCapOptions& options) {
  return options.depth_median_px > 0 ? ObjectMask(depth) : scan.masks[i];
}

// Only the object's pixels (`mask`) of a depth image.
DepthImage ObjectDepth(DepthImage depth, const cv::Mat& mask) {
  for (int v = 0; v < depth.height; ++v)
    for (int u = 0; u < depth.width; ++u)
      if (!mask.at<std::uint8_t>(v, u))
        depth.depth[static_cast<std::size_t>(v) * depth.width + u] = 0;
  return depth;
}

Mesh RangeImageMeshOf(const DepthImage& depth,
                      const cv::Mat& mask,
                      const DepthFrame& frame,
                      double max_jump_px) {
  const double focal = 0.5 * (frame.intrinsics.fx + frame.intrinsics.fy);
  Mesh mesh;
  cv::Mat index(depth.height, depth.width, CV_32S, cv::Scalar(-1));
  for (int v = 0; v < depth.height; ++v) {
    for (int u = 0; u < depth.width; ++u) {
      if (!mask.at<std::uint8_t>(v, u)) continue;
      index.at<int>(v, u) = static_cast<int>(mesh.vertices.size());
      const Eigen::Vector3d p =
          frame.camera_to_world * (frame.intrinsics.PixelRay(u, v) * depth.at(u, v));
      mesh.vertices.push_back(p.cast<float>());
    }
  }
  // Corners a, b, c (pixels) joined when their depths agree within the jump at their depth.
  auto add = [&](int ua, int va, int ub, int vb, int uc, int vc) {
    const int ia = index.at<int>(va, ua), ib = index.at<int>(vb, ub), ic = index.at<int>(vc, uc);
    if (ia < 0 || ib < 0 || ic < 0) return;
    const double za = depth.at(ua, va), zb = depth.at(ub, vb), zc = depth.at(uc, vc);
    const double lo = std::min({za, zb, zc}), hi = std::max({za, zb, zc});
    if (hi - lo > max_jump_px * lo / focal) return;
    // Image order (a, b, c) with v down is clockwise seen from the camera; the outward
    // normal faces the camera, so store it reversed.
    mesh.triangles.emplace_back(ia, ic, ib);
  };
  for (int v = 0; v + 1 < depth.height; ++v) {
    for (int u = 0; u + 1 < depth.width; ++u) {
      add(u, v, u + 1, v, u, v + 1);
      add(u + 1, v, u + 1, v + 1, u, v + 1);
    }
  }
  return mesh;
}

}  // namespace

Mesh RangeImageMesh(const DepthFrame& frame, double max_jump_px) {
  if (!(max_jump_px > 0)) ThrowInvalid("RangeImageMesh: max_jump_px must be > 0");
  const DepthImage depth = DepthImageFromMillimetres(frame.depth_mm);
  return RangeImageMeshOf(depth, ObjectMask(depth), frame, max_jump_px);
}

namespace {

// The frames' meshes rendered in `frame`, their depths averaged per pixel over those within
// max_jump_px footprints of the nearest.
DepthImage AverageRenders(const std::vector<EmbreeScene>& scenes,
                          const ViewFrame& frame,
                          double max_jump_px) {
  std::vector<DepthImage> renders;
  for (const EmbreeScene& scene : scenes)
    renders.push_back(RenderDepth(scene, frame.intrinsics, frame.camera_to_world, 1));
  DepthImage depth = renders.front();
  for (std::size_t p = 0; p < depth.depth.size(); ++p) {
    float nearest = 0;
    for (const DepthImage& r : renders)
      if (r.depth[p] > 0 && (nearest == 0 || r.depth[p] < nearest)) nearest = r.depth[p];
    if (nearest == 0) {
      depth.depth[p] = 0;
      continue;
    }
    const double gate = max_jump_px * nearest / frame.intrinsics.fx;
    double sum = 0;
    int n = 0;
    for (const DepthImage& r : renders)
      if (r.depth[p] > 0 && r.depth[p] - nearest <= gate) sum += r.depth[p], ++n;
    depth.depth[p] = static_cast<float>(sum / n);
  }
  return depth;
}

// QueryViews::kRerendered: the fused range-image meshes of the frames (or the TSDF `volume`
// when there is one), rendered by the builder's camera from the database cap's layout around
// the centre direction.
void AddRerenderedViews(const ScanFrames& scan,
                        const Quantiser& quantiser,
                        const QueryCapOptions& options,
                        const Eigen::Vector3d& sphere_c,
                        double sphere_r,
                        const TsdfVolume* volume,
                        const EmbreeDevice* caller_device,
                        QueryCap* q) {
  // One scene per frame: where several frames saw a surface their depths are averaged (a
  // z-buffer over all of them would keep the nearest of their noisy copies: speckle).
  std::optional<EmbreeDevice> own;
  const EmbreeDevice& device = caller_device ? *caller_device : own.emplace("threads=1");
  std::vector<EmbreeScene> scenes;
  if (!volume) {
    for (std::size_t i = 0; i < scan.size(); ++i) {
      const DepthImage depth = QueryDepth(scan, i, options);
      const Mesh mesh = RangeImageMeshOf(
          depth, QueryMask(scan, i, depth, options), scan.frames[i], options.mesh_max_jump_px);
      if (!mesh.triangles.empty()) scenes.emplace_back(device, mesh);
    }
    if (scenes.empty()) return;
  }
  ModelViewOptions view_options;
  view_options.resolution = options.canonical.size;
  view_options.distance_factor = options.sphere_distance_factor;
  view_options.jobs = 1;
  for (const Eigen::Vector3d& dir : CapLayoutDirections(q->center_direction, q->omega)) {
    const ViewFrame frame = FrameModelView(sphere_c, sphere_r, dir, view_options);
    const DepthImage depth = volume ? volume->RayCast(frame.intrinsics, frame.camera_to_world)
                                    : AverageRenders(scenes, frame, options.mesh_max_jump_px);
    const cv::Mat image8 =
        options.framing == Framing::kSphere
            ? NormaliseViewDepth(depth, frame.near_m, frame.far_m)
            : MakeSilhouetteView(depth, frame.intrinsics, options.canonical).image8;
    if (options.keep_debug) {
      q->view_directions.push_back(dir.normalized());
      q->canonical_views.push_back(image8);
    }
    q->frame_bags.push_back(
        depth.CountHits() == 0
            ? Bag(quantiser.size())
            : CanonicalViewBag(
                  image8, quantiser, options.sift, &q->features, options.words_per_feature));
    q->cap |= q->frame_bags.back();
  }
}

}  // namespace

QueryCap BuildQueryCap(std::span<const DepthFrame> frames,
                       const Quantiser& quantiser,
                       const QueryCapOptions& options) {
  options.Validate();
  return BuildQueryCap(PrepareScanFrames(frames), quantiser, options, nullptr);
}

QueryCap BuildQueryCap(const ScanFrames& scan,
                       const Quantiser& quantiser,
                       const QueryCapOptions& options,
                       const EmbreeDevice* device) {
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
  if (options.framing == Framing::kSphere || options.views == QueryViews::kRerendered ||
      options.fusion == QueryFusion::kTsdf) {
    BoundingSphere(scan.AllPoints(), sphere_c, sphere_r);
  }
  if (options.keep_debug) q.points = scan.AllPoints();
  std::optional<TsdfVolume> volume;
  if (options.fusion == QueryFusion::kTsdf) {
    TsdfOptions tsdf = options.tsdf;
    tsdf.max_jump_px = options.mesh_max_jump_px;
    volume.emplace(sphere_c, sphere_r, tsdf);
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const DepthImage depth = QueryDepth(scan, i, options);
      volume->Integrate(ObjectDepth(depth, QueryMask(scan, i, depth, options)),
                        frames[i].intrinsics,
                        frames[i].camera_to_world);
    }
  }
  if (options.views == QueryViews::kRerendered) {
    AddRerenderedViews(
        scan, quantiser, options, sphere_c, sphere_r, volume ? &*volume : nullptr, device, &q);
    return q;
  }

  for (std::size_t i = 0; i < frames.size(); ++i) {
    q.frame_bags.emplace_back(quantiser.size());
    const DepthImage depth = volume
                                 ? volume->RayCast(frames[i].intrinsics, frames[i].camera_to_world)
                                 : QueryDepth(scan, i, options);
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
    if (options.keep_debug) q.canonical_views.push_back(view.image8);
    if (view.pixels == 0) continue;
    q.frame_bags.back() = CanonicalViewBag(
        view.image8, quantiser, options.sift, &q.features, options.words_per_feature);
    q.cap |= q.frame_bags.back();
  }
  return q;
}

}  // namespace capgrasp
