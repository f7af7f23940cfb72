#include "capgrasp/align/oriented_points.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <unordered_map>

#include "capgrasp/util/error.h"
#include "capgrasp/views/sensor.h"

namespace capgrasp::align {

Eigen::Vector3d OrientedPoints::Centroid() const {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : points) c += p;
  return points.empty() ? c : Eigen::Vector3d(c / static_cast<double>(points.size()));
}

OrientedPoints OrientedPoints::Transformed(const Eigen::Isometry3d& transform) const {
  OrientedPoints out;
  out.points.reserve(size());
  out.normals.reserve(size());
  const Eigen::Matrix3d r = transform.linear();
  for (std::size_t i = 0; i < size(); ++i) {
    out.points.push_back(transform * points[i]);
    out.normals.push_back(r * normals[i]);
  }
  return out;
}

OrientedPoints SampleSurface(const Mesh& mesh, int count, std::uint64_t seed) {
  if (mesh.empty()) ThrowInvalid("surface samples: empty mesh");
  if (count < 1) ThrowInvalid("surface samples: count must be >= 1, got " + std::to_string(count));
  std::vector<double> cumulative(mesh.num_triangles());
  double total = 0;
  for (std::size_t t = 0; t < mesh.num_triangles(); ++t)
    cumulative[t] = total += mesh.TriangleArea(t);
  if (!(total > 0)) ThrowInvalid("surface samples: the mesh has zero area");
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  OrientedPoints out;
  out.points.reserve(count);
  out.normals.reserve(count);
  for (int i = 0; i < count; ++i) {
    // Stratified: sample i falls in the i-th slice of the cumulative area.
    const double a = (i + u01(rng)) / count * total;
    const std::size_t t = std::min<std::size_t>(
        std::lower_bound(cumulative.begin(), cumulative.end(), a) - cumulative.begin(),
        mesh.num_triangles() - 1);
    const Eigen::Vector3i& tri = mesh.triangles[t];
    double r1 = std::sqrt(u01(rng)), r2 = u01(rng);
    const Eigen::Vector3d p = (1 - r1) * mesh.vertices[tri[0]].cast<double>() +
                              r1 * (1 - r2) * mesh.vertices[tri[1]].cast<double>() +
                              r1 * r2 * mesh.vertices[tri[2]].cast<double>();
    out.points.push_back(p);
    out.normals.push_back(mesh.TriangleNormal(t));
  }
  return out;
}

OrientedPoints VoxelDownsample(const OrientedPoints& in, double voxel_m) {
  if (!(voxel_m > 0)) ThrowInvalid("voxel downsample: voxel size must be > 0");
  struct Acc {
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
    int count = 0;
  };
  std::unordered_map<std::uint64_t, int> slot;
  std::vector<Acc> acc;
  for (std::size_t i = 0; i < in.size(); ++i) {
    const Eigen::Vector3d k = (in.points[i] / voxel_m).array().floor();
    const std::uint64_t key =
        (static_cast<std::uint64_t>(static_cast<std::int64_t>(k.x()) & 0x1FFFFF) << 42) |
        (static_cast<std::uint64_t>(static_cast<std::int64_t>(k.y()) & 0x1FFFFF) << 21) |
        (static_cast<std::uint64_t>(static_cast<std::int64_t>(k.z()) & 0x1FFFFF));
    auto [it, fresh] = slot.try_emplace(key, static_cast<int>(acc.size()));
    if (fresh) acc.emplace_back();
    Acc& a = acc[it->second];
    a.p += in.points[i];
    a.n += in.normals[i];
    ++a.count;
  }
  OrientedPoints out;
  for (const Acc& a : acc) {
    if (a.n.norm() < 1e-9) continue;  // opposite normals in one voxel (a thin wall): no plane
    out.points.push_back(a.p / a.count);
    out.normals.push_back(a.n.normalized());
  }
  return out;
}

OrientedPoints Subsample(const OrientedPoints& in, std::size_t max_count) {
  if (in.size() <= max_count) return in;
  OrientedPoints out;
  for (std::size_t k = 0; k < max_count; ++k) {
    const std::size_t i = k * in.size() / max_count;
    out.points.push_back(in.points[i]);
    out.normals.push_back(in.normals[i]);
  }
  return out;
}

namespace {

void AppendOriented(const DepthFrame& frame,
                    const DepthImage& depth,
                    const cv::Mat& mask,
                    int stride,
                    OrientedPoints* out_points) {
  OrientedPoints& out = *out_points;
  {
    const Eigen::Vector3d eye = frame.camera_to_world.translation();
    auto point = [&](int u, int v) -> Eigen::Vector3d {
      return frame.intrinsics.PixelRay(u, v) * static_cast<double>(depth.at(u, v));
    };
    const int s = stride;
    for (int v = s; v + s < depth.height; v += s) {
      for (int u = s; u + s < depth.width; u += s) {
        if (!mask.at<std::uint8_t>(v, u)) continue;
        const double z = depth.at(u, v);
        bool ok = true;
        for (auto [du, dv] : {std::pair{-s, 0}, {s, 0}, {0, -s}, {0, s}}) {
          const double zn = depth.at(u + du, v + dv);
          // A jump of more than ~5 pixel footprints per step is a silhouette edge, not a slope.
          if (!(zn > 0) || std::abs(zn - z) > 5.0 * s * z / frame.intrinsics.fx + 0.004) ok = false;
        }
        if (!ok) continue;
        const Eigen::Vector3d dx = point(u + s, v) - point(u - s, v);
        const Eigen::Vector3d dy = point(u, v + s) - point(u, v - s);
        Eigen::Vector3d nrm = dx.cross(dy);
        if (nrm.norm() < 1e-12) continue;
        nrm.normalize();
        const Eigen::Vector3d p = frame.camera_to_world * point(u, v);
        Eigen::Vector3d nw = frame.camera_to_world.linear() * nrm;
        if (nw.dot(eye - p) < 0) nw = -nw;
        out.points.push_back(p);
        out.normals.push_back(nw);
      }
    }
  }
}

}  // namespace

OrientedPoints BackProjectOriented(std::span<const DepthFrame> frames, int stride) {
  if (stride < 1) ThrowInvalid("back-projection: stride must be >= 1");
  OrientedPoints out;
  for (const DepthFrame& frame : frames) {
    const DepthImage depth = DepthImageFromMillimetres(frame.depth_mm);
    AppendOriented(frame, depth, ObjectMask(depth), stride, &out);
  }
  return out;
}

OrientedPoints BackProjectOriented(const ScanFrames& scan, int stride) {
  if (stride < 1) ThrowInvalid("back-projection: stride must be >= 1");
  OrientedPoints out;
  for (std::size_t i = 0; i < scan.size(); ++i)
    AppendOriented(scan.frames[i], scan.depth[i], scan.masks[i], stride, &out);
  return out;
}

Eigen::Matrix3d PrincipalAxes(std::span<const Eigen::Vector3d> points) {
  if (points.empty()) ThrowInvalid("principal axes: no points");
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : points) c += p;
  c /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - c) * (p - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Eigen::Matrix3d axes;
  for (int k = 0; k < 3; ++k) axes.col(k) = es.eigenvectors().col(2 - k);  // decreasing
  if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
  return axes;
}

}  // namespace capgrasp::align
