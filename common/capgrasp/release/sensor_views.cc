#include "capgrasp/release/sensor_views.h"

#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/util/error.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/sensor.h"

namespace capgrasp::release {

std::string_view DbViewsName(DbViews views) {
  switch (views) {
    case DbViews::kClean:
      return "clean";
    case DbViews::kSensor:
      return "sensor";
    case DbViews::kBoth:
      return "both";
  }
  return "clean";
}

DbViews ParseDbViews(std::string_view text, const std::string& what) {
  for (DbViews v : {DbViews::kClean, DbViews::kSensor, DbViews::kBoth})
    if (text == DbViewsName(v)) return v;
  ThrowInvalid(what + ": '" + std::string(text) + "' is not clean, sensor or both");
}

std::uint64_t SensorViewSeed(std::int64_t model_id, int view_index) {
  // Apart from the scan benchmark's query seeds (item << 20 ^ centre << 8 ^ frame).
  return MixSeed(MixSeed(0xDB5E45011ull ^ static_cast<std::uint64_t>(model_id)) ^
                 static_cast<std::uint64_t>(view_index));
}

Bag SensorViewBag(const EmbreeScene& scene,
                  const Eigen::Vector3d& center,
                  double radius_m,
                  const Eigen::Vector3d& direction,
                  std::uint64_t seed,
                  const Quantiser& quantiser,
                  const QueryCapOptions& options) {
  if (!(direction.norm() > 0) || !direction.allFinite())
    ThrowInvalid("SensorViewBag: the view direction must be finite and non-zero");
  const PinholeIntrinsics intrinsics;  // 640 x 480, fx = fy = 525
  const double distance = SensorDistanceM(seed, radius_m);
  const Eigen::Isometry3d pose = LookAt(center + distance * direction.normalized(), center);
  SensorNoise noise;  // the default model (structured-light)
  noise.enabled = true;
  noise.seed = seed;
  options.Validate();
  const DepthFrame frame{RenderSensorView(scene, intrinsics, pose, noise, 1), intrinsics, pose};
  const ScanFrames scan = PrepareScanFrames(std::span<const DepthFrame>(&frame, 1));
  // Nothing of the model in the frame: a view without words, as a scan of it would be.
  if (scan.points.front().empty()) return Bag(quantiser.size());
  return BuildQueryCap(scan, quantiser, options).cap;
}

}  // namespace capgrasp::release
