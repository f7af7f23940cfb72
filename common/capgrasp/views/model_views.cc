#include "capgrasp/views/model_views.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "capgrasp/util/error.h"
#include "capgrasp/util/parallel.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp {
namespace {

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

ModelView Finish(const EmbreeScene& scene, ModelView view, int jobs) {
  view.depth = RenderDepth(scene, view.frame.intrinsics, view.frame.camera_to_world, jobs);
  view.image8 = NormaliseViewDepth(view.depth, view.frame.near_m, view.frame.far_m);
  view.mask = cv::Mat(view.depth.height, view.depth.width, CV_8UC1);
  float lo = 0, hi = 0;
  int pixels = 0;
  for (int v = 0; v < view.depth.height; ++v) {
    auto* row = view.mask.ptr<std::uint8_t>(v);
    for (int u = 0; u < view.depth.width; ++u) {
      const float z = view.depth.at(u, v);
      row[u] = z > 0 ? 255 : 0;
      if (z > 0) {
        lo = pixels == 0 ? z : std::min(lo, z);
        hi = pixels == 0 ? z : std::max(hi, z);
        ++pixels;
      }
    }
  }
  view.depth_min_m = lo;
  view.depth_max_m = hi;
  view.pixels = pixels;
  return view;
}

}  // namespace

void ModelViewOptions::Validate() const {
  if (resolution < 8 || resolution > 4096) {
    ThrowInvalid("model view options: resolution = " + std::to_string(resolution) +
                 " is invalid (expected 8..4096 pixels)");
  }
  if (!std::isfinite(distance_factor) || distance_factor <= 1.0) {
    ThrowInvalid("model view options: distance_factor = " + Num(distance_factor) +
                 " is invalid (expected a finite value > 1)");
  }
}

ViewFrame FrameModelView(const Eigen::Vector3d& center,
                         double radius_m,
                         const Eigen::Vector3d& direction,
                         const ModelViewOptions& options) {
  options.Validate();
  if (!center.allFinite()) ThrowInvalid("model view: centre is not finite");
  if (!std::isfinite(radius_m) || radius_m <= 0) {
    ThrowInvalid("model view: bounding radius = " + Num(radius_m) + " m is invalid (expected > 0)");
  }
  const double norm = direction.norm();
  if (!std::isfinite(norm) || norm <= 0) {
    ThrowInvalid("model view: direction must be finite and non-zero");
  }
  ViewFrame frame;
  frame.distance_m = options.distance_factor * radius_m;
  frame.near_m = frame.distance_m - radius_m;
  frame.far_m = frame.distance_m + radius_m;
  const Eigen::Vector3d eye = center + direction / norm * frame.distance_m;
  frame.camera_to_world = LookAt(eye, center, Eigen::Vector3d::UnitZ());
  // Half field of view = asin(R / d): tan = R / sqrt(d^2 - R^2).
  const double tan_half = 1.0 / std::sqrt(options.distance_factor * options.distance_factor - 1.0);
  const int n = options.resolution;
  const double f = 0.5 * n / tan_half;
  frame.intrinsics = {
      .width = n, .height = n, .fx = f, .fy = f, .cx = 0.5 * (n - 1), .cy = 0.5 * (n - 1)};
  return frame;
}

cv::Mat NormaliseViewDepth(const DepthImage& depth, double near_m, double far_m) {
  CAPGRASP_CHECK(near_m >= 0 && far_m > near_m, "NormaliseViewDepth needs 0 <= near < far");
  cv::Mat out(depth.height, depth.width, CV_8UC1);
  const double scale = 254.0 / (far_m - near_m);
  for (int v = 0; v < depth.height; ++v) {
    auto* row = out.ptr<std::uint8_t>(v);
    for (int u = 0; u < depth.width; ++u) {
      const float z = depth.at(u, v);
      if (!(z > 0)) {
        row[u] = 0;
        continue;
      }
      const double value = 1.0 + std::round((far_m - z) * scale);
      row[u] = static_cast<std::uint8_t>(std::clamp(value, 1.0, 255.0));
    }
  }
  return out;
}

ModelView RenderModelView(const EmbreeScene& scene,
                          const Eigen::Vector3d& center,
                          double radius_m,
                          const Eigen::Vector3d& direction,
                          const ModelViewOptions& options,
                          int index) {
  ModelView view;
  view.frame = FrameModelView(center, radius_m, direction, options);
  view.index = index;
  view.direction = direction.normalized();
  return Finish(scene, std::move(view), options.jobs);
}

std::vector<ModelView> RenderModelViews(const EmbreeScene& scene,
                                        const Eigen::Vector3d& center,
                                        double radius_m,
                                        const ModelViewOptions& options) {
  const auto& dirs = ViewDirections();
  std::vector<ViewFrame> frames;
  frames.reserve(kNumViews);
  for (int i = 0; i < kNumViews; ++i)
    frames.push_back(FrameModelView(center, radius_m, dirs[i], options));
  std::vector<ModelView> views(kNumViews);
  ParallelFor(kNumViews, options.jobs, [&](std::size_t i) {
    ModelView view;
    view.index = static_cast<int>(i);
    view.direction = dirs[i];
    view.frame = frames[i];
    views[i] = Finish(scene, std::move(view), 1);
  });
  return views;
}

}  // namespace capgrasp
