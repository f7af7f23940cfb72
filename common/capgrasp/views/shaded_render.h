// Shaded colour pictures of a small scene, ray cast with Embree: triangle meshes (each with a
// colour and a rigid pose), point markers (spheres, e.g. contacts or scan points) and line
// segments (round tubes, e.g. contact normals), seen through a pinhole camera (camera.h:
// OpenCV axes, camera-to-world pose). Shading is Lambert + ambient, two-sided (a triangle's
// normal is turned toward the camera, so the winding does not matter), lit by a headlight
// fixed to the camera or by a fixed world direction; no shadows. Optional edge darkening draws
// silhouettes, boundaries between items, depth jumps and creases. Supersampling (default 3x3
// rays per pixel) smooths the edges; depth and item ids come from each pixel's centre ray.
// Markers and lines may optionally show through a thin layer of mesh (overlay_see_through_m).
//
// Usage:
//   ShadedScene scene;
//   scene.meshes.push_back({.mesh = std::make_shared<const Mesh>(MakeBox({0.1, 0.1, 0.1})),
//                           .colour = {0.6, 0.6, 0.6}});
//   scene.markers.push_back({.position = {0, 0, 0.05}, .colour = {1, 0, 0}, .radius = 4,
//                            .radius_in_pixels = true});
//   PinholeIntrinsics k{.width = 800, .height = 600, .fx = 800, .fy = 800, .cx = 399.5,
//                       .cy = 299.5};
//   Eigen::Isometry3d cam = DefaultCamera(scene, /*from=*/{1, -1, 1}, k);
//   ShadedImage image = RenderShaded(scene, k, cam);
//   WriteColourPng("out.png", image.bgr);   // image.At(u, v) is the RGB of a pixel
//
// Colours are RGB in [0, 1] in the API; ShadedImage::bgr is CV_8UC3 in OpenCV's B, G, R
// channel order, so cv::imwrite / WriteColourPng write the right colours. Everything is a
// value: RenderShaded builds its own Embree scene per call (milliseconds for 100k triangles)
// and is thread-safe; meshes are shared immutably (shared_ptr<const Mesh>).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/embree_scene.h"

namespace capgrasp {

struct ShadedMesh {
  std::shared_ptr<const Mesh> mesh;                        // non-null, non-empty
  Eigen::Vector3d colour = {0.7, 0.7, 0.7};                // RGB in [0, 1]
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // mesh frame -> world (rigid)
  std::string name{};                                      // optional, for messages
};

// A sphere drawn at `position`. With radius_in_pixels the radius is converted at render time
// to metres at the point's depth (radius_px * depth / fx), so it looks the same size at any
// distance; otherwise it is in metres. A marker on a surface shows as a half-sphere.
struct PointMarker {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // world, metres
  Eigen::Vector3d colour = {1.0, 0.0, 0.0};            // RGB in [0, 1]
  double radius = 0.002;                               // > 0: metres, or pixels (below)
  bool radius_in_pixels = false;
};

// A round tube from `a` to `b` (rounded ends); radius as for PointMarker, per end.
struct LineSegment {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  // world, metres
  Eigen::Vector3d b = Eigen::Vector3d::Zero();  // may equal a (a sphere)
  Eigen::Vector3d colour = {1.0, 0.0, 0.0};
  double radius = 0.001;
  bool radius_in_pixels = false;
};

struct ShadedScene {
  std::vector<ShadedMesh> meshes;
  std::vector<PointMarker> markers;
  std::vector<LineSegment> lines;

  // Throws Error(kInvalidInput) naming the first bad item and field (null or empty mesh,
  // non-rigid pose, colour outside [0, 1], radius not finite and > 0, non-finite points).
  void Validate() const;
  // Every posed mesh vertex, marker centre and segment end (world, metres).
  std::vector<Eigen::Vector3d> Points() const;
};

struct ShadeOptions {
  // Colour of pixels that hit nothing (RGB in [0, 1]).
  Eigen::Vector3d background = {1.0, 1.0, 1.0};
  // Shade = colour * (ambient + diffuse * max(0, n . l)); both in [0, 1].
  double ambient = 0.3;
  double diffuse = 0.7;
  // Headlight: the direction TOWARD the light in the camera frame (x right, y down, z forward),
  // so it moves with the camera; the default is above-left behind the viewer. Ignored when
  // light_direction_world is set (a fixed light, toward the light, world frame). Non-zero.
  Eigen::Vector3d headlight_camera = {-0.35, -0.5, -1.0};
  std::optional<Eigen::Vector3d> light_direction_world{};
  // Edge darkening: edge pixels are multiplied by (1 - edge_strength); 0 turns it off.
  // An edge is a change of item, a depth jump larger than edge_depth_ratio * depth, or a
  // crease where normals differ by more than edge_crease_deg.
  double edge_strength = 0.6;
  double edge_depth_ratio = 0.02;
  double edge_crease_deg = 35.0;
  // Markers and lines at most this far (m) behind the first mesh surface along a ray are drawn
  // anyway, over it (e.g. contacts under a fingertip that touches them); 0: plain depth test.
  double overlay_see_through_m = 0.0;
  // Rays per pixel = supersample^2, in [1, 8]; odd values put a ray at every pixel centre.
  int supersample = 3;
  // Threads; <= 0 uses every hardware thread.
  int jobs = 0;

  // Throws Error(kInvalidInput) naming the bad field and its value.
  void Validate() const;
};

// What a pixel's centre ray hit.
struct PixelItem {
  enum class Kind { kNone, kMesh, kMarker, kLine };
  Kind kind = Kind::kNone;
  int index = -1;  // into ShadedScene::meshes, markers or lines; -1 for kNone
  bool operator==(const PixelItem&) const = default;
};

struct ShadedImage {
  cv::Mat bgr;    // CV_8UC3, B G R order (what cv::imwrite expects)
  cv::Mat depth;  // CV_32FC1, linear depth along camera z (m) of the centre ray; 0 = none
  cv::Mat item;   // CV_32SC1, encoded PixelItem of the centre ray: use ItemAt

  // RGB in 0..255 of pixel (u, v) (column, row).
  Eigen::Vector3i At(int u, int v) const;
  PixelItem ItemAt(int u, int v) const;
  // Number of pixels whose centre ray hit `item`.
  int CountItem(const PixelItem& item) const;
};

// Renders `scene` through `intrinsics` at `camera_to_world`. Throws Error(kInvalidInput) for a
// bad scene, intrinsics, pose or options; Error(kDevice) when Embree fails. An empty scene
// renders the background.
ShadedImage RenderShaded(const ShadedScene& scene,
                         const PinholeIntrinsics& intrinsics,
                         const Eigen::Isometry3d& camera_to_world,
                         const ShadeOptions& options = {});
// The same on a shared device (saves creating one per picture when rendering many).
ShadedImage RenderShaded(const EmbreeDevice& device,
                         const ShadedScene& scene,
                         const PinholeIntrinsics& intrinsics,
                         const Eigen::Isometry3d& camera_to_world,
                         const ShadeOptions& options = {});

// A camera looking at `centre` from the side `from_direction` points to (camera at centre +
// distance * from_direction / |from_direction|), with image up near `up` (LookAt's rules), at
// the distance where a sphere of `radius` around `centre` spans `fill` (0, 1] of the shorter
// half-extent of the image (the principal point's nearest image border). Throws
// Error(kInvalidInput) for a zero or non-finite direction, radius <= 0 or bad fill/intrinsics.
Eigen::Isometry3d FitCameraToSphere(const Eigen::Vector3d& centre,
                                    double radius,
                                    const Eigen::Vector3d& from_direction,
                                    const PinholeIntrinsics& intrinsics,
                                    const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ(),
                                    double fill = 0.9);

// FitCameraToSphere on the bounding sphere of the scene's Points() (Throws
// Error(kInvalidInput) for a scene without any point).
Eigen::Isometry3d DefaultCamera(const ShadedScene& scene,
                                const Eigen::Vector3d& from_direction,
                                const PinholeIntrinsics& intrinsics,
                                const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ(),
                                double fill = 0.9);

// Writes a CV_8UC3 (B G R) image as PNG; throws Error(kInvalidInput) for another image type,
// Error(kIo) naming the file when it cannot be written.
void WriteColourPng(const std::filesystem::path& path, const cv::Mat& bgr);

}  // namespace capgrasp
