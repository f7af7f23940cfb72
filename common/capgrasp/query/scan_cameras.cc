#include "capgrasp/query/scan_cameras.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "capgrasp/util/error.h"
#include "capgrasp/views/camera.h"

namespace capgrasp {

std::vector<Eigen::Vector3d> RingCameraDirections(const Eigen::Vector3d& center_in,
                                                  SolidAngle omega) {
  if (!(center_in.norm() > 0) || !center_in.allFinite())
    ThrowInvalid("scan cameras: zero or non-finite centre direction");
  const Eigen::Vector3d center = center_in.normalized();
  std::vector<Eigen::Vector3d> dirs = {center};
  if (omega == SolidAngle::k0) return dirs;
  const double theta =
      omega == SolidAngle::k4Pi ? std::numbers::pi / 2 : CapHalfAngle(Steradians(omega));
  const int ring = omega == SolidAngle::kPiOver3 ? 3 : 4;
  const Eigen::Vector3d a = center.unitOrthogonal();
  const Eigen::Vector3d b = center.cross(a);
  for (int k = 0; k < ring; ++k) {
    const double phi = 2 * std::numbers::pi * k / ring;
    dirs.push_back(std::cos(theta) * center +
                   std::sin(theta) * (std::cos(phi) * a + std::sin(phi) * b));
  }
  if (omega == SolidAngle::k4Pi) dirs.push_back(-center);
  return dirs;
}

std::vector<Eigen::Vector3d> CapLayoutDirections(const Eigen::Vector3d& center_in,
                                                 SolidAngle omega) {
  if (!(center_in.norm() > 0) || !center_in.allFinite())
    ThrowInvalid("scan cameras: zero or non-finite centre direction");
  const Eigen::Vector3d center = center_in.normalized();
  const int v = NearestView(center);
  const Eigen::Quaterniond r = Eigen::Quaterniond::FromTwoVectors(ViewDirections()[v], center);
  std::vector<Eigen::Vector3d> dirs = {center};
  for (int m : CapMembers(v, omega))
    if (m != v) dirs.push_back(r * ViewDirections()[m]);
  return dirs;
}

std::uint64_t MixSeed(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

double SensorDistanceM(std::uint64_t seed, double radius_m) {
  return std::max(0.5 + 0.5 * static_cast<double>(seed >> 11) * 0x1.0p-53, radius_m + 0.2);
}

double SensorScanRadiusM(double radius_m) {
  return radius_m < 0.02 || radius_m > 0.45 ? 0.15 : radius_m;
}

Eigen::Vector3d BoxFaceDirection(const MeshStats& stats, int k) {
  if (k < 0 || k >= 6) ThrowInvalid("scan centre " + std::to_string(k) + ": expected 0..5");
  return (k % 2 == 0 ? 1.0 : -1.0) * stats.obb.axes.col(k / 2);
}

std::vector<DepthFrame> SimulateSensorScan(const EmbreeScene& scene,
                                           const Eigen::Vector3d& target,
                                           double radius_m,
                                           std::span<const Eigen::Vector3d> directions,
                                           std::uint64_t seed,
                                           const SensorNoise& noise) {
  const PinholeIntrinsics intrinsics;  // 640 x 480, fx = fy = 525
  std::vector<DepthFrame> frames;
  for (std::size_t f = 0; f < directions.size(); ++f) {
    if (!(directions[f].norm() > 0) || !directions[f].allFinite())
      ThrowInvalid("simulated scan: frame " + std::to_string(f) +
                   "'s direction is zero or not finite");
    const std::uint64_t h = MixSeed(seed ^ f);
    SensorNoise frame_noise = noise;
    frame_noise.seed = h;
    const double distance = SensorDistanceM(h, radius_m);
    const Eigen::Isometry3d pose = LookAt(target + distance * directions[f].normalized(), target);
    frames.push_back({RenderSensorView(scene, intrinsics, pose, frame_noise, 1), intrinsics, pose});
  }
  return frames;
}

}  // namespace capgrasp
