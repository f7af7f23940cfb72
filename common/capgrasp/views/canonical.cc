#include "capgrasp/views/canonical.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "capgrasp/util/error.h"
#include "capgrasp/util/json_fields.h"

namespace capgrasp {
namespace {

// Largest 8-connected component of valid depth: drops sensor speckles and stray background.
cv::Mat LargestComponent(const cv::Mat& valid) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(valid, labels, stats, centroids, 8, CV_32S);
  int best = 0, best_area = 0;
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area > best_area) best_area = area, best = i;
  }
  cv::Mat mask = cv::Mat::zeros(valid.size(), CV_8UC1);
  if (best > 0) mask = (labels == best);
  return mask;
}

// Warps depth (masked) by a similarity (scale about `center` to the image centre) with
// normalised interpolation, so background never bleeds into object depth.
void WarpDepth(const cv::Mat& depth,
               const cv::Mat& mask,
               const Eigen::Vector2d& center,
               double scale,
               int size,
               cv::Mat& out_depth,
               cv::Mat& out_valid) {
  cv::Mat m;
  mask.convertTo(m, CV_32F, 1.0 / 255.0);
  cv::Mat dm = depth.mul(m);
  Eigen::Vector2d center_px = center;
  if (scale < 1.0) {
    // warpAffine has no area filter: shrink with cv::resize first, then only translate.
    cv::Mat dm_small, m_small;
    cv::resize(dm, dm_small, cv::Size(), scale, scale, cv::INTER_AREA);
    cv::resize(m, m_small, cv::Size(), scale, scale, cv::INTER_AREA);
    dm = dm_small;
    m = m_small;
    center_px = (center + Eigen::Vector2d(0.5, 0.5)) * scale - Eigen::Vector2d(0.5, 0.5);
    scale = 1.0;
  }
  const double c = 0.5 * (size - 1);
  cv::Mat affine = (cv::Mat_<double>(2, 3) << scale,
                    0,
                    c - scale * center_px.x(),
                    0,
                    scale,
                    c - scale * center_px.y());
  const int interp = cv::INTER_LINEAR;
  cv::Mat wd, wm;
  cv::warpAffine(dm, wd, affine, cv::Size(size, size), interp, cv::BORDER_CONSTANT, 0);
  cv::warpAffine(m, wm, affine, cv::Size(size, size), interp, cv::BORDER_CONSTANT, 0);
  out_valid = wm > 0.5;
  out_depth = cv::Mat::zeros(size, size, CV_32F);
  for (int v = 0; v < size; ++v) {
    const float* pd = wd.ptr<float>(v);
    const float* pm = wm.ptr<float>(v);
    float* po = out_depth.ptr<float>(v);
    const uchar* ok = out_valid.ptr<uchar>(v);
    for (int u = 0; u < size; ++u)
      if (ok[u]) po[u] = pd[u] / pm[u];
  }
}

cv::Mat ToLevels(const cv::Mat& depth,
                 const cv::Mat& valid,
                 double near_m,
                 double metres_per_level) {
  cv::Mat img = cv::Mat::zeros(depth.size(), CV_8UC1);
  for (int v = 0; v < depth.rows; ++v) {
    const float* pd = depth.ptr<float>(v);
    const uchar* ok = valid.ptr<uchar>(v);
    uchar* po = img.ptr<uchar>(v);
    for (int u = 0; u < depth.cols; ++u) {
      if (!ok[u]) continue;
      const double level = 255.0 - (pd[u] - near_m) / metres_per_level;
      po[u] = static_cast<uchar>(std::clamp(std::lround(level), 1l, 255l));
    }
  }
  return img;
}

}  // namespace

std::string_view FramingName(Framing framing) {
  return framing == Framing::kSphere ? "sphere" : "silhouette";
}

Framing ParseFraming(std::string_view text) {
  if (text == "sphere") return Framing::kSphere;
  if (text == "silhouette") return Framing::kSilhouette;
  ThrowInvalid("framing: unknown '" + std::string(text) + "' (expected sphere or silhouette)");
}

double SphereFill(double k) { return 0.5 * std::sqrt(k * k - 1) / k; }

std::string CanonicalViewOptions::ToJson() const {
  nlohmann::ordered_json j;
  j["size"] = size;
  j["fill"] = fill;
  j["depth_levels_per_pixel"] = depth_levels_per_pixel;
  j["min_pixels"] = min_pixels;
  return j.dump();
}

CanonicalViewOptions CanonicalViewOptions::FromJson(const std::string& json,
                                                    const std::string& where) {
  const nlohmann::json j = ParseJsonObject(json, where);
  JsonFields f(j, where);
  CanonicalViewOptions o;
  o.size = f.Get<int>("size");
  o.fill = f.Get<double>("fill");
  o.depth_levels_per_pixel = f.Get<double>("depth_levels_per_pixel");
  o.min_pixels = f.Get<int>("min_pixels");
  f.Done();
  o.Validate();
  return o;
}

void CanonicalViewOptions::Validate() const {
  if (size < 16 || size > 4096)
    ThrowInvalid("canonical view size " + std::to_string(size) + " outside [16, 4096]");
  if (!(fill > 0 && fill <= 0.5)) ThrowInvalid("canonical view fill must be in (0, 0.5]");
  if (!(depth_levels_per_pixel > 0))
    ThrowInvalid("canonical view depth_levels_per_pixel must be > 0");
  if (min_pixels < 1) ThrowInvalid("canonical view min_pixels must be >= 1");
}

CanonicalView MakeSilhouetteView(const DepthImage& depth,
                                 const PinholeIntrinsics& intrinsics,
                                 const CanonicalViewOptions& options) {
  options.Validate();
  intrinsics.Validate();
  CanonicalView out;
  out.image8 = cv::Mat::zeros(options.size, options.size, CV_8UC1);
  if (depth.width != intrinsics.width || depth.height != intrinsics.height)
    ThrowInvalid("canonical view: depth image " + std::to_string(depth.width) + "x" +
                 std::to_string(depth.height) + " does not match the intrinsics");
  const cv::Mat d(depth.height, depth.width, CV_32F, const_cast<float*>(depth.depth.data()));
  const cv::Mat mask = LargestComponent(d > 0);
  std::vector<cv::Point> pts;
  cv::findNonZero(mask, pts);
  if (static_cast<int>(pts.size()) < options.min_pixels) return out;
  Eigen::Vector2d c(0, 0);
  std::vector<float> zs;
  zs.reserve(pts.size());
  for (const auto& p : pts) {
    c += Eigen::Vector2d(p.x, p.y);
    zs.push_back(d.at<float>(p));
  }
  c /= static_cast<double>(pts.size());
  double r2 = 0;
  for (const auto& p : pts) r2 = std::max(r2, (Eigen::Vector2d(p.x, p.y) - c).squaredNorm());
  const double r_px = std::max(1.0, std::sqrt(r2) + 0.5);
  std::nth_element(zs.begin(), zs.begin() + zs.size() / 2, zs.end());
  const double z_mid = zs[zs.size() / 2];
  const double scale = options.fill * options.size / r_px;
  cv::Mat wd, valid;
  WarpDepth(d, mask, c, scale, options.size, wd, valid);
  double lo = 1e300;
  for (int v = 0; v < wd.rows; ++v)
    for (int u = 0; u < wd.cols; ++u)
      if (valid.at<uchar>(v, u)) lo = std::min(lo, static_cast<double>(wd.at<float>(v, u)));
  if (lo == 1e300) return out;
  const double near_m = lo;
  const double focal = 0.5 * (intrinsics.fx + intrinsics.fy);
  out.metres_per_pixel = z_mid / focal / scale;
  out.image8 = ToLevels(wd, valid, near_m, out.metres_per_pixel / options.depth_levels_per_pixel);
  out.pixels = cv::countNonZero(out.image8);
  out.center_px = c;
  out.scale = scale;
  return out;
}

CanonicalView MakeSphereView(const DepthImage& depth,
                             const PinholeIntrinsics& intrinsics,
                             const Eigen::Vector3d& center_camera,
                             double radius_m,
                             double sphere_fill,
                             int size) {
  intrinsics.Validate();
  if (!(radius_m > 0) || !(center_camera.z() > radius_m))
    ThrowInvalid("sphere view: the sphere must lie in front of the camera");
  CanonicalView out;
  out.image8 = cv::Mat::zeros(size, size, CV_8UC1);
  const cv::Mat d(depth.height, depth.width, CV_32F, const_cast<float*>(depth.depth.data()));
  const cv::Mat mask = LargestComponent(d > 0);
  const Eigen::Vector2d c = intrinsics.Project(center_camera);
  const double r_px = radius_m * 0.5 * (intrinsics.fx + intrinsics.fy) / center_camera.z();
  const double scale = sphere_fill * size / r_px;
  cv::Mat wd, valid;
  WarpDepth(d, mask, c, scale, size, wd, valid);
  out.image8 = ToLevels(wd, valid, center_camera.z() - radius_m, 2 * radius_m / 254.0);
  out.pixels = cv::countNonZero(out.image8);
  out.center_px = c;
  out.scale = scale;
  out.metres_per_pixel = center_camera.z() / (0.5 * (intrinsics.fx + intrinsics.fy)) / scale;
  return out;
}

}  // namespace capgrasp
