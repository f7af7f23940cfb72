#include "load_scans.h"

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/serve/depth_sidecar.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/sensor.h"

namespace capgrasp::bench {

LoadScan RenderLoadScan(const Mesh& mesh,
                        const MeshStats& stats,
                        std::uint64_t seed,
                        bool single_view) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, 1);
  const Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = q.normalized().toRotationMatrix();
  Mesh posed = mesh;
  posed.Transform(Eigen::Affine3d(pose.matrix()));
  const EmbreeScene scene(posed);
  const Eigen::Vector3d target = pose * stats.sphere_center;
  const Eigen::Vector3d centre = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  const std::vector<Eigen::Vector3d> dirs = single_view
                                                ? std::vector<Eigen::Vector3d>{centre}
                                                : RingCameraDirections(centre, SolidAngle::kPi);
  const double distance = std::uniform_real_distribution<double>(0.5, 1.0)(rng);
  LoadScan scan;
  scan.request = {{"images", nlohmann::json::array()}};
  const PinholeIntrinsics in;  // 640 x 480, f = 525 px
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    const Eigen::Isometry3d camera = LookAt(target + distance * dirs[i], target);
    SensorNoise noise;
    noise.enabled = true;
    noise.seed = seed * 16 + i;
    const cv::Mat depth = RenderSensorView(scene, in, camera, noise, 1);
    std::vector<unsigned char> bytes;
    cv::imencode(".png", depth, bytes);
    scan.pngs.emplace_back(bytes.begin(), bytes.end());
    nlohmann::json image = serve::RequestImageJson(in, camera);
    image["part"] = "depth" + std::to_string(i);
    scan.request["images"].push_back(image);
  }
  return scan;
}

std::vector<LoadScan> RenderLoadScans(store::ReleaseStore& release, int count, bool single_view) {
  const auto models = release.Models();
  std::vector<LoadScan> scans;
  if (models.empty()) return scans;
  for (int s = 0; s < count; ++s) {
    const auto& m = models[(static_cast<std::size_t>(s) * 7919) % models.size()];
    LoadScan scan = RenderLoadScan(
        release.LoadMesh(m.model_id), m.stats, 1000 + static_cast<std::uint64_t>(s), single_view);
    scan.model_id = m.model_id;
    scans.push_back(std::move(scan));
  }
  return scans;
}

double LatencyPercentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5));
  return v[i];
}

}  // namespace capgrasp::bench
