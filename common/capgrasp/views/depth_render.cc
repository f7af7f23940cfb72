#include "capgrasp/views/depth_render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "capgrasp/util/error.h"
#include "capgrasp/util/parallel.h"

namespace capgrasp {
namespace {

constexpr int kTile = 16;  // tile side in pixels: one parallel work item

// Per-render constants, in float as Embree consumes them.
struct Camera {
  Eigen::Vector3f origin;
  Eigen::Vector3f rx, ry, rz;  // camera axes in world coordinates
  float fx_inv, fy_inv, cx, cy;
  int width, height;

  Eigen::Vector3f Direction(int u, int v) const {
    const float x = (static_cast<float>(u) - cx) * fx_inv;
    const float y = (static_cast<float>(v) - cy) * fy_inv;
    return rx * x + ry * y + rz;  // camera-frame z = 1: the ray parameter is linear depth
  }
};

struct Output {
  DepthImage* image;
  bool cos_incidence;

  void Store(
      int u, int v, bool hit, float t, const Eigen::Vector3f& dir, const Eigen::Vector3f& ng) {
    const std::size_t i = static_cast<std::size_t>(v) * image->width + u;
    image->depth[i] = hit ? t : 0.0f;
    if (cos_incidence) {
      float c = 0.0f;
      if (hit) {
        const float denom = ng.norm() * dir.norm();
        c = denom > 0 ? std::min(1.0f, std::abs(ng.dot(dir)) / denom) : 0.0f;
      }
      image->cos_incidence[i] = c;
    }
  }
};

void TraceTileSingle(
    RTCScene scene, const Camera& cam, Output& out, int u0, int v0, int u1, int v1) {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  for (int v = v0; v < v1; ++v) {
    for (int u = u0; u < u1; ++u) {
      const Eigen::Vector3f dir = cam.Direction(u, v);
      RTCRayHit rh;
      rh.ray.org_x = cam.origin.x();
      rh.ray.org_y = cam.origin.y();
      rh.ray.org_z = cam.origin.z();
      rh.ray.tnear = 0.0f;
      rh.ray.dir_x = dir.x();
      rh.ray.dir_y = dir.y();
      rh.ray.dir_z = dir.z();
      rh.ray.time = 0.0f;
      rh.ray.tfar = std::numeric_limits<float>::infinity();
      rh.ray.mask = 0xFFFFFFFFu;
      rh.ray.id = 0;
      rh.ray.flags = 0;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(scene, &context, &rh);
      out.Store(u,
                v,
                rh.hit.geomID != RTC_INVALID_GEOMETRY_ID,
                rh.ray.tfar,
                dir,
                Eigen::Vector3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z));
    }
  }
}

template <int N>
struct PacketTraits;
template <>
struct PacketTraits<4> {
  using RayHit = RTCRayHit4;
  static constexpr int kW = 2, kH = 2;
  static void Intersect(const int* valid, RTCScene s, RTCIntersectContext* c, RayHit* r) {
    rtcIntersect4(valid, s, c, r);
  }
};
template <>
struct PacketTraits<8> {
  using RayHit = RTCRayHit8;
  static constexpr int kW = 4, kH = 2;
  static void Intersect(const int* valid, RTCScene s, RTCIntersectContext* c, RayHit* r) {
    rtcIntersect8(valid, s, c, r);
  }
};
template <>
struct PacketTraits<16> {
  using RayHit = RTCRayHit16;
  static constexpr int kW = 4, kH = 4;
  static void Intersect(const int* valid, RTCScene s, RTCIntersectContext* c, RayHit* r) {
    rtcIntersect16(valid, s, c, r);
  }
};

template <int N>
void TraceTilePackets(
    RTCScene scene, const Camera& cam, Output& out, int u0, int v0, int u1, int v1) {
  using T = PacketTraits<N>;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) typename T::RayHit rh;
  alignas(64) int valid[N];
  // Embree writes only tfar and the hit: the rest of the packet is set once per tile.
  for (int k = 0; k < N; ++k) {
    rh.ray.org_x[k] = cam.origin.x();
    rh.ray.org_y[k] = cam.origin.y();
    rh.ray.org_z[k] = cam.origin.z();
    rh.ray.tnear[k] = 0.0f;
    rh.ray.time[k] = 0.0f;
    rh.ray.mask[k] = 0xFFFFFFFFu;
    rh.ray.id[k] = static_cast<unsigned>(k);
    rh.ray.flags[k] = 0;
  }
  for (int pv = v0; pv < v1; pv += T::kH) {
    for (int pu = u0; pu < u1; pu += T::kW) {
      for (int k = 0; k < N; ++k) {
        const int u = pu + k % T::kW;
        const int v = pv + k / T::kW;
        valid[k] = (u < u1 && v < v1) ? -1 : 0;
        // Lanes outside the tile get the (finite) direction of their virtual pixel.
        const float x = (static_cast<float>(u) - cam.cx) * cam.fx_inv;
        const float y = (static_cast<float>(v) - cam.cy) * cam.fy_inv;
        rh.ray.dir_x[k] = cam.rz.x() + cam.rx.x() * x + cam.ry.x() * y;
        rh.ray.dir_y[k] = cam.rz.y() + cam.rx.y() * x + cam.ry.y() * y;
        rh.ray.dir_z[k] = cam.rz.z() + cam.rx.z() * x + cam.ry.z() * y;
        rh.ray.tfar[k] = std::numeric_limits<float>::infinity();
        rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
      }
      T::Intersect(valid, scene, &context, &rh);
      for (int k = 0; k < N; ++k) {
        if (!valid[k]) continue;
        const bool hit = rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
        const int u = pu + k % T::kW;
        const int v = pv + k / T::kW;
        if (!out.cos_incidence) {
          out.image->depth[static_cast<std::size_t>(v) * out.image->width + u] =
              hit ? rh.ray.tfar[k] : 0.0f;
          continue;
        }
        out.Store(u,
                  v,
                  hit,
                  rh.ray.tfar[k],
                  Eigen::Vector3f(rh.ray.dir_x[k], rh.ray.dir_y[k], rh.ray.dir_z[k]),
                  Eigen::Vector3f(rh.hit.Ng_x[k], rh.hit.Ng_y[k], rh.hit.Ng_z[k]));
      }
    }
  }
}

}  // namespace

int DepthImage::CountHits() const {
  return static_cast<int>(std::count_if(depth.begin(), depth.end(), [](float d) { return d > 0; }));
}

cv::Mat DepthImage::ToMat() const {
  cv::Mat m(height, width, CV_32FC1);
  if (!depth.empty()) std::copy(depth.begin(), depth.end(), m.ptr<float>(0));
  return m;
}

void RenderOptions::Validate() const {
  if (packet_width != 0 && packet_width != 1 && packet_width != 4 && packet_width != 8 &&
      packet_width != 16) {
    ThrowInvalid("render options: packet_width = " + std::to_string(packet_width) +
                 " is invalid (expected 0, 1, 4, 8 or 16)");
  }
}

void ValidateRigidPose(const Eigen::Isometry3d& pose, const char* what) {
  const Eigen::Matrix4d& m = pose.matrix();
  if (!m.allFinite()) ThrowInvalid(std::string(what) + ": pose is not finite");
  const Eigen::Matrix3d r = pose.linear();
  const double orthogonality =
      (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthogonality > 1e-6 || r.determinant() < 0) {
    std::ostringstream message;
    message << what << ": pose rotation is not orthonormal and right-handed (max |R^T R - I| = "
            << orthogonality << ", det R = " << r.determinant() << ")";
    ThrowInvalid(message.str());
  }
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-12) {
    ThrowInvalid(std::string(what) + ": pose last row must be 0 0 0 1");
  }
}

DepthImage RenderDepth(const EmbreeScene& scene,
                       const PinholeIntrinsics& intrinsics,
                       const Eigen::Isometry3d& camera_to_world,
                       const RenderOptions& options) {
  intrinsics.Validate();
  options.Validate();
  ValidateRigidPose(camera_to_world, "render depth");
  CAPGRASP_CHECK(scene.get() != nullptr, "RenderDepth on a moved-from EmbreeScene");

  Camera cam;
  cam.origin = camera_to_world.translation().cast<float>();
  const Eigen::Matrix3d r = camera_to_world.linear();
  cam.rx = r.col(0).cast<float>();
  cam.ry = r.col(1).cast<float>();
  cam.rz = r.col(2).cast<float>();
  cam.fx_inv = static_cast<float>(1.0 / intrinsics.fx);
  cam.fy_inv = static_cast<float>(1.0 / intrinsics.fy);
  cam.cx = static_cast<float>(intrinsics.cx);
  cam.cy = static_cast<float>(intrinsics.cy);
  cam.width = intrinsics.width;
  cam.height = intrinsics.height;

  DepthImage image;
  image.width = intrinsics.width;
  image.height = intrinsics.height;
  const std::size_t n = static_cast<std::size_t>(image.width) * image.height;
  image.depth.assign(n, 0.0f);
  if (options.cos_incidence) image.cos_incidence.assign(n, 0.0f);

  const int width = options.packet_width == 0 ? scene.native_packet_width() : options.packet_width;
  const int tiles_x = (image.width + kTile - 1) / kTile;
  const int tiles_y = (image.height + kTile - 1) / kTile;
  RTCScene handle = scene.get();
  const std::uint64_t errors_before = scene.error_count();
  ParallelFor(static_cast<std::size_t>(tiles_x) * tiles_y, options.jobs, [&](std::size_t tile) {
    const int u0 = static_cast<int>(tile % tiles_x) * kTile;
    const int v0 = static_cast<int>(tile / tiles_x) * kTile;
    const int u1 = std::min(u0 + kTile, image.width);
    const int v1 = std::min(v0 + kTile, image.height);
    Output out{&image, options.cos_incidence};
    switch (width) {
      case 16:
        TraceTilePackets<16>(handle, cam, out, u0, v0, u1, v1);
        break;
      case 8:
        TraceTilePackets<8>(handle, cam, out, u0, v0, u1, v1);
        break;
      case 4:
        TraceTilePackets<4>(handle, cam, out, u0, v0, u1, v1);
        break;
      default:
        TraceTileSingle(handle, cam, out, u0, v0, u1, v1);
        break;
    }
  });
  scene.ThrowIfErrorSince(errors_before, "render depth: ray query");
  return image;
}

}  // namespace capgrasp
