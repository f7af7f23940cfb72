#include "scan_sim.h"

#include <algorithm>
#include <random>

#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/sensor.h"

namespace capgrasp::eval_cli {

Eigen::Isometry3d RandomPose(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = q.toRotationMatrix();
  p.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng));
  return p;
}

Eigen::Vector3d RandomDirection(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  Eigen::Vector3d d(g(rng), g(rng), g(rng));
  return d.norm() > 1e-9 ? Eigen::Vector3d(d.normalized()) : Eigen::Vector3d::UnitZ();
}

std::vector<DepthFrame> RenderRingScan(const EmbreeScene& scene,
                                       const Eigen::Vector3d& target,
                                       double radius,
                                       const Eigen::Vector3d& centre,
                                       SolidAngle omega,
                                       std::uint64_t seed) {
  const PinholeIntrinsics intrinsics;  // 640 x 480, fx = fy = 525
  std::vector<DepthFrame> frames;
  const auto dirs = RingCameraDirections(centre, omega);
  for (std::size_t f = 0; f < dirs.size(); ++f) {
    const std::uint64_t h = MixSeed(seed ^ (f << 4));
    const double distance = SensorDistanceM(h, radius);
    const Eigen::Isometry3d pose = LookAt(target + distance * dirs[f], target);
    SensorNoise noise;
    noise.enabled = true;
    noise.model = kScanSensorModel;
    noise.seed = h;
    frames.push_back({RenderSensorView(scene, intrinsics, pose, noise, 1), intrinsics, pose});
  }
  return frames;
}

}  // namespace capgrasp::eval_cli
