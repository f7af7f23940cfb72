// Shared by the server's tests: a small release built once from generated meshes (cans, boxes,
// balls; reused by every test process through a lock file, rebuilt when the builder changes),
// capgrasp-serve started as a real process on a free loopback port, and sensor scans of a model
// left out of the release.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <thread>
#include <vector>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/query/scan_cap.h"
#include "capgrasp/serve/depth_sidecar.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/sensor.h"
#include "release_fixture.h"
#include "test_support.h"

// clang-format off
#include <httplib.h>  // last: its <resolv.h> defines _res, which breaks Eigen after it
// clang-format on

namespace capgrasp::testing {

namespace fs = std::filesystem;
using Json = nlohmann::json;

inline const char* kToken = "test-token-5f2c";

inline Mesh LeftOutCan() { return MakeCylinder(0.036, 0.110); }

// capgrasp-serve on a free port of 127.0.0.1, stopped (SIGTERM) by the destructor.
class ServerProcess {
 public:
  explicit ServerProcess(const fs::path& db, std::vector<std::string> extra = {}) {
    const fs::path token = ScratchDir("server_token") / "token";
    std::ofstream(token) << kToken << "\n";
    int out[2];
    EXPECT_EQ(::pipe(out), 0);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(out[1], 1);
      ::close(out[0]);
      std::vector<std::string> args = {(BinaryDir() / "server" / "capgrasp-serve").string(),
                                       "--db",
                                       db.string(),
                                       "--port",
                                       "0",
                                       "--threads",
                                       "4",
                                       "--token-file",
                                       token.string()};
      args.insert(args.end(), extra.begin(), extra.end());
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(out[1]);
    out_ = ::fdopen(out[0], "r");
    char line[512];
    while (std::fgets(line, sizeof line, out_)) {
      const std::string l = line;
      const auto at = l.find("http://127.0.0.1:");
      if (at != std::string::npos) {
        port_ = std::stoi(l.substr(at + 17));
        break;
      }
    }
    EXPECT_GT(port_, 0) << "capgrasp-serve did not say where it listens";
    for (int i = 0; i < 600 && port_ > 0; ++i) {  // up to 60 s for the models
      auto res = Client().Get("/v1/ready", Auth());
      if (res && res->status == 200) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  ~ServerProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      Wait();
    }
    if (out_) std::fclose(out_);
  }
  // Waits for the process; its exit status (-1 when killed by a signal).
  int Wait() {
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  pid_t pid() const { return pid_; }
  int port() const { return port_; }
  bool Alive() const {
    return pid_ > 0 && ::kill(pid_, 0) == 0 && ::waitpid(pid_, nullptr, WNOHANG) == 0;
  }
  httplib::Client Client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(120, 0);
    c.set_connection_timeout(5, 0);
    return c;
  }
  static httplib::Headers Auth() { return {{"Authorization", std::string("Bearer ") + kToken}}; }

 private:
  pid_t pid_ = -1;
  int port_ = 0;
  FILE* out_ = nullptr;
};

// A sensor scan as a robot would post it: frames of `mesh` (already in world coordinates)
// from the ring of 5 cameras at Omega = pi (capgrasp-eval's), 0.6 m from its centre, with noise.
struct Scan {
  std::vector<std::string> pngs;  // 16-bit depth PNG bytes
  Json request;                   // images naming parts depth0, depth1, ...
};

// The frames of such a scan (the ring of 5 at Omega = pi, one camera at 0), in-process.
inline std::vector<DepthFrame> RenderFrames(const Mesh& world_mesh,
                                            const Eigen::Vector3d& centre_direction,
                                            SolidAngle omega = SolidAngle::kPi,
                                            int width = 640,
                                            int height = 480,
                                            std::uint64_t seed = 7) {
  const EmbreeScene scene(world_mesh);
  const MeshStats stats = ComputeMeshStats(world_mesh);
  const Eigen::Vector3d target = stats.sphere_center;
  const double f = 525.0 * width / 640.0;
  const PinholeIntrinsics in{.width = width,
                             .height = height,
                             .fx = f,
                             .fy = f,
                             .cx = (width - 1) / 2.0,
                             .cy = (height - 1) / 2.0};
  const std::vector<Eigen::Vector3d> dirs =
      omega == SolidAngle::k0 ? std::vector<Eigen::Vector3d>{centre_direction.normalized()}
                              : RingCameraDirections(centre_direction.normalized(), omega);
  std::vector<DepthFrame> frames;
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    const Eigen::Isometry3d pose = LookAt(target + 0.6 * dirs[i], target, Eigen::Vector3d::UnitZ());
    SensorNoise noise;
    noise.enabled = true;
    noise.seed = seed + i;
    frames.push_back({RenderSensorView(scene, in, pose, noise, 1), in, pose});
  }
  return frames;
}

inline Scan RenderScan(const Mesh& world_mesh,
                       const Eigen::Vector3d& centre_direction,
                       SolidAngle omega = SolidAngle::kPi,
                       int width = 640,
                       int height = 480,
                       std::uint64_t seed = 7) {
  Scan scan;
  scan.request = {{"k", 3}, {"top_n", 5}, {"frame_id", "world"}, {"images", Json::array()}};
  const std::vector<DepthFrame> frames =
      RenderFrames(world_mesh, centre_direction, omega, width, height, seed);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    std::vector<unsigned char> bytes;
    cv::imencode(".png", frames[i].depth_mm, bytes);
    scan.pngs.emplace_back(bytes.begin(), bytes.end());
    Json image = serve::RequestImageJson(frames[i].intrinsics, frames[i].camera_to_world);
    image["part"] = "depth" + std::to_string(i);
    scan.request["images"].push_back(image);
  }
  return scan;
}

inline httplib::MultipartFormDataItems Items(const Scan& scan) {
  httplib::MultipartFormDataItems items = {
      {"request", scan.request.dump(), "", "application/json"}};
  for (std::size_t i = 0; i < scan.pngs.size(); ++i)
    items.push_back({"depth" + std::to_string(i), scan.pngs[i], "d.png", "image/png"});
  return items;
}

// The world pose of the left-out object in the scans: turned and moved off the origin.
inline Eigen::Isometry3d ObjectPose() {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = (Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()))
                      .toRotationMatrix();
  pose.translation() = Eigen::Vector3d(0.4, -0.1, 0.75);
  return pose;
}

// An answer's pose {position_m, orientation_xyzw}.
inline Eigen::Isometry3d PoseOf(const Json& j) {
  const auto& p = j.at("position_m");
  const auto& q = j.at("orientation_xyzw");
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
  pose.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return pose;
}

inline Mesh Posed(Mesh mesh, const Eigen::Isometry3d& pose) {
  mesh.Transform(Eigen::Affine3d(pose.matrix()));
  return mesh;
}

}  // namespace capgrasp::testing
