#include "capgrasp/serve/depth_sidecar.h"

#include <fstream>

#include "capgrasp/util/error.h"
#include "capgrasp/views/depth_render.h"

namespace capgrasp::serve {

DepthSidecar ReadDepthSidecar(const std::filesystem::path& path) {
  std::ifstream file(path);
  if (!file) ThrowIo("depth sidecar " + path.string() + ": cannot read");
  const nlohmann::json j = nlohmann::json::parse(file, nullptr, false);
  const std::string who = "depth sidecar " + path.string();
  if (!j.is_object() || j.value("format", "") != "capgrasp-depth")
    ThrowInvalid(who + ": not a capgrasp-depth JSON (\"format\": \"capgrasp-depth\")");
  DepthSidecar s;
  try {
    s.depth_png = path.parent_path() / j.at("depth_png").get<std::string>();
    const auto& in = j.at("intrinsics");
    s.intrinsics = {.width = in.at("width").get<int>(),
                    .height = in.at("height").get<int>(),
                    .fx = in.at("fx").get<double>(),
                    .fy = in.at("fy").get<double>(),
                    .cx = in.at("cx").get<double>(),
                    .cy = in.at("cy").get<double>()};
    const auto& rows = j.at("camera_to_world");
    if (!rows.is_array() || rows.size() != 4)
      ThrowInvalid(who + ": camera_to_world must be 4 rows");
    for (int r = 0; r < 4; ++r) {
      if (!rows[r].is_array() || rows[r].size() != 4)
        ThrowInvalid(who + ": camera_to_world row " + std::to_string(r) + " must hold 4 numbers");
      for (int c = 0; c < 4; ++c) s.camera_to_world.matrix()(r, c) = rows[r][c].get<double>();
    }
  } catch (const nlohmann::json::exception& e) {
    ThrowInvalid(who + ": " + e.what());
  }
  s.intrinsics.Validate();
  ValidateRigidPose(s.camera_to_world, "camera_to_world");
  return s;
}

nlohmann::json RequestImageJson(const PinholeIntrinsics& in, const Eigen::Isometry3d& pose) {
  nlohmann::json matrix = nlohmann::json::array();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) matrix.push_back(pose.matrix()(r, c));
  return {{"camera_info",
           {{"width", in.width},
            {"height", in.height},
            {"K", {in.fx, 0.0, in.cx, 0.0, in.fy, in.cy, 0.0, 0.0, 1.0}},
            {"distortion_model", "none"}}},
          {"camera_to_world", {{"matrix", matrix}}}};
}

}  // namespace capgrasp::serve
