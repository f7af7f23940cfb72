#include "capgrasp/views/embree_scene.h"

#include <atomic>
#include <cmath>
#include <cstring>
#include <mutex>
#include <utility>

#include "capgrasp/util/error.h"

namespace capgrasp {

struct EmbreeDevice::State {
  RTCDevice device = nullptr;
  std::atomic<std::uint64_t> errors{0};
  std::mutex mutex;
  std::string last_message;  // guarded by mutex

  ~State() {
    if (device) rtcReleaseDevice(device);
  }
};

namespace {

std::string_view ErrorCodeName(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE:
      return "RTC_ERROR_NONE";
    case RTC_ERROR_UNKNOWN:
      return "RTC_ERROR_UNKNOWN";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "RTC_ERROR_INVALID_ARGUMENT";
    case RTC_ERROR_INVALID_OPERATION:
      return "RTC_ERROR_INVALID_OPERATION";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "RTC_ERROR_OUT_OF_MEMORY";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "RTC_ERROR_UNSUPPORTED_CPU";
    case RTC_ERROR_CANCELLED:
      return "RTC_ERROR_CANCELLED";
  }
  return "RTC_ERROR_?";
}

// Installed on every device before any other call. Never throws: it runs inside Embree.
void RecordError(void* user, RTCError code, const char* message) {
  auto* state = static_cast<EmbreeDevice::State*>(user);
  std::lock_guard<std::mutex> lock(state->mutex);
  state->last_message = std::string(ErrorCodeName(code)) + ": " + (message ? message : "");
  state->errors.fetch_add(1);
}

void ThrowIfError(EmbreeDevice::State& state, std::uint64_t count, std::string_view what) {
  const RTCError pending = state.device ? rtcGetDeviceError(state.device) : RTC_ERROR_NONE;
  if (pending == RTC_ERROR_NONE && state.errors.load() == count) return;
  std::string message;
  {
    std::lock_guard<std::mutex> lock(state.mutex);
    message = state.last_message;
  }
  if (message.empty()) message = std::string(ErrorCodeName(pending));
  throw Error(ErrorKind::kDevice, std::string(what) + ": Embree error " + message);
}

}  // namespace

EmbreeDevice::EmbreeDevice(const std::string& config) : state_(std::make_shared<State>()) {
  state_->device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!state_->device) {
    throw Error(ErrorKind::kDevice,
                "embree: could not create a device (config '" + config +
                    "'): " + std::string(ErrorCodeName(rtcGetDeviceError(nullptr))));
  }
  rtcSetDeviceErrorFunction(state_->device, &RecordError, state_.get());
}

EmbreeDevice::~EmbreeDevice() = default;
EmbreeDevice::EmbreeDevice(EmbreeDevice&&) noexcept = default;
EmbreeDevice& EmbreeDevice::operator=(EmbreeDevice&&) noexcept = default;

RTCDevice EmbreeDevice::get() const { return state_ ? state_->device : nullptr; }

std::uint64_t EmbreeDevice::error_count() const { return state_ ? state_->errors.load() : 0; }

void EmbreeDevice::ThrowIfErrorSince(std::uint64_t count, std::string_view what) const {
  CAPGRASP_CHECK(state_, "EmbreeDevice used after move");
  ThrowIfError(*state_, count, what);
}

bool EmbreeDevice::NativePacketSupport(int width) const {
  CAPGRASP_CHECK(state_, "EmbreeDevice used after move");
  RTCDeviceProperty property;
  switch (width) {
    case 4:
      property = RTC_DEVICE_PROPERTY_NATIVE_RAY4_SUPPORTED;
      break;
    case 8:
      property = RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED;
      break;
    case 16:
      property = RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED;
      break;
    default:
      return false;
  }
  return rtcGetDeviceProperty(state_->device, property) != 0;
}

EmbreeScene::EmbreeScene(const Mesh& mesh, const EmbreeSceneOptions& options)
    : EmbreeScene(EmbreeDevice(), mesh, options) {}

EmbreeScene::EmbreeScene(const EmbreeDevice& device,
                         const Mesh& mesh,
                         const EmbreeSceneOptions& options)
    : device_(device.state_) {
  CAPGRASP_CHECK(device_, "EmbreeDevice used after move");
  if (mesh.empty()) ThrowInvalid("embree scene: the mesh has no triangles");
  const std::size_t nv = mesh.num_vertices();
  const std::size_t nt = mesh.num_triangles();
  if (nv > static_cast<std::size_t>(INT32_MAX) || nt > static_cast<std::size_t>(UINT32_MAX / 3)) {
    ThrowInvalid("embree scene: the mesh is too large (" + std::to_string(nv) + " vertices, " +
                 std::to_string(nt) + " triangles)");
  }
  for (std::size_t i = 0; i < nv; ++i) {
    if (!mesh.vertices[i].allFinite()) {
      ThrowInvalid("embree scene: vertex " + std::to_string(i) + " is not finite");
    }
    bounds_.extend(mesh.vertices[i].cast<double>());
  }
  for (std::size_t t = 0; t < nt; ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      if (tri[k] < 0 || static_cast<std::size_t>(tri[k]) >= nv) {
        ThrowInvalid("embree scene: triangle " + std::to_string(t) + " has vertex index " +
                     std::to_string(tri[k]) + " outside [0, " + std::to_string(nv) + ")");
      }
    }
  }

  EmbreeDevice::State& state = *device_;
  const std::uint64_t errors_before = state.errors.load();
  rtcGetDeviceError(state.device);  // clear anything pending on this thread

  scene_.reset(rtcNewScene(state.device));
  ThrowIfError(state, errors_before, "embree scene: rtcNewScene");
  RTCGeometry geometry = rtcNewGeometry(state.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  ThrowIfError(state, errors_before, "embree scene: rtcNewGeometry");
  struct GeometryReleaser {
    RTCGeometry g;
    ~GeometryReleaser() {
      if (g) rtcReleaseGeometry(g);
    }
  } release_geometry{geometry};
  // Embree pads vertex buffers it allocates itself, as its SSE loads need.
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
  auto* indices = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(std::uint32_t), nt));
  ThrowIfError(state, errors_before, "embree scene: rtcSetNewGeometryBuffer");
  CAPGRASP_CHECK(vertices && indices, "embree returned no buffer without reporting an error");
  for (std::size_t i = 0; i < nv; ++i) std::memcpy(vertices + 3 * i, mesh.vertices[i].data(), 12);
  for (std::size_t t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k)
      indices[3 * t + k] = static_cast<std::uint32_t>(mesh.triangles[t][k]);
  }
  rtcSetGeometryBuildQuality(geometry, options.build_quality);
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(scene_.get(), geometry);
  ThrowIfError(state, errors_before, "embree scene: geometry commit");
  rtcSetSceneFlags(scene_.get(), options.robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
  rtcSetSceneBuildQuality(scene_.get(), options.build_quality);
  rtcCommitScene(scene_.get());
  ThrowIfError(state, errors_before, "embree scene: rtcCommitScene");

  num_triangles_ = nt;
  native_packet_width_ = device.NativePacketSupport(16)  ? 16
                         : device.NativePacketSupport(8) ? 8
                         : device.NativePacketSupport(4) ? 4
                                                         : 1;
}

EmbreeScene::~EmbreeScene() = default;
EmbreeScene::EmbreeScene(EmbreeScene&&) noexcept = default;
EmbreeScene& EmbreeScene::operator=(EmbreeScene&&) noexcept = default;

RTCDevice EmbreeScene::device() const { return device_ ? device_->device : nullptr; }

std::uint64_t EmbreeScene::error_count() const { return device_ ? device_->errors.load() : 0; }

void EmbreeScene::ThrowIfErrorSince(std::uint64_t count, std::string_view what) const {
  CAPGRASP_CHECK(device_, "EmbreeScene used after move");
  ThrowIfError(*device_, count, what);
}

}  // namespace capgrasp
