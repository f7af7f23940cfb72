// RAII owners of an Embree device and of a triangle scene built from a Mesh.
//
// EmbreeDevice: creates an RTCDevice and installs its error callback immediately; the callback
// only records the error (it never throws through Embree's C frames) and the next
// ThrowIfErrorSince/constructor check turns it into Error(kDevice) naming the operation, the
// Embree error code and Embree's message. The device state is shared (reference counted) with
// every scene made from it, so a scene may outlive the EmbreeDevice object.
// EmbreeScene: one triangle geometry holding a copy of the mesh (metres, float), committed at
// construction and immutable afterwards: concurrent ray queries (rtcIntersect*) from any number
// of threads are safe. Both types are move-only; a moved-from object holds no handle.
#pragma once

#include <embree3/rtcore.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "capgrasp/geometry/mesh.h"

namespace capgrasp {

class EmbreeDevice {
 public:
  // `config` is Embree's device configuration string ("" = defaults, e.g. "threads=1").
  explicit EmbreeDevice(const std::string& config = "");
  ~EmbreeDevice();
  EmbreeDevice(EmbreeDevice&&) noexcept;
  EmbreeDevice& operator=(EmbreeDevice&&) noexcept;
  EmbreeDevice(const EmbreeDevice&) = delete;
  EmbreeDevice& operator=(const EmbreeDevice&) = delete;

  RTCDevice get() const;
  // Number of errors the callback has recorded so far (for ThrowIfErrorSince).
  std::uint64_t error_count() const;
  // Throws Error(kDevice) "<what>: Embree error <code>: <message>" when an error was recorded
  // after `count` (or is pending on this thread). Thread-safe.
  void ThrowIfErrorSince(std::uint64_t count, std::string_view what) const;
  // True when Embree was built with native packets of `width` rays (4, 8 or 16).
  bool NativePacketSupport(int width) const;

  struct State;  // implementation detail, shared with scenes

 private:
  friend class EmbreeScene;
  std::shared_ptr<State> state_;
};

struct EmbreeSceneOptions {
  // BVH build quality; HIGH spends a little more build time for faster traversal.
  RTCBuildQuality build_quality = RTC_BUILD_QUALITY_HIGH;
  // RTC_SCENE_FLAG_ROBUST: no accuracy-reducing optimisations, so rays through shared edges
  // and vertices (e.g. the diagonal of a box face) do not slip between triangles.
  bool robust = true;
};

class EmbreeScene {
 public:
  // Builds the scene on `device`. Throws Error(kInvalidInput) for an empty mesh, indices out of
  // range or non-finite vertices; Error(kDevice) when Embree fails.
  EmbreeScene(const EmbreeDevice& device, const Mesh& mesh, const EmbreeSceneOptions& options = {});
  // Same, on a device of its own (convenient for tools and tests; a builder shares one device).
  explicit EmbreeScene(const Mesh& mesh, const EmbreeSceneOptions& options = {});
  ~EmbreeScene();
  EmbreeScene(EmbreeScene&&) noexcept;
  EmbreeScene& operator=(EmbreeScene&&) noexcept;
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  RTCScene get() const { return scene_.get(); }
  RTCDevice device() const;
  std::size_t num_triangles() const { return num_triangles_; }
  // Axis-aligned bounds of the mesh, metres.
  const Eigen::AlignedBox3d& bounds() const { return bounds_; }
  // Widest native ray packet of the device: 16, 8, 4, or 1 when there is none.
  int native_packet_width() const { return native_packet_width_; }
  // See EmbreeDevice::ThrowIfErrorSince; errors of ray queries are reported this way.
  std::uint64_t error_count() const;
  void ThrowIfErrorSince(std::uint64_t count, std::string_view what) const;

 private:
  struct SceneReleaser {
    void operator()(RTCScene scene) const { rtcReleaseScene(scene); }
  };
  std::shared_ptr<EmbreeDevice::State> device_;  // released after scene_
  std::unique_ptr<RTCSceneTy, SceneReleaser> scene_;
  std::size_t num_triangles_ = 0;
  Eigen::AlignedBox3d bounds_;
  int native_packet_width_ = 1;
};

}  // namespace capgrasp
