// Grasp-plan requests of the query server (POST /v1/grasp-plans) as values, and their parsers.
// Two bodies carry the same request JSON: multipart/form-data (a `request` part holding the JSON
// and one part per image, named by the image's "part"), or application/json with each image's
// bytes base64 in its "data". Per image: "camera_info" as sensor_msgs/CameraInfo gives it
// (width, height, K row-major 3 x 3, distortion_model "none" / "plumb_bob" with D of 5), the
// depth: a 16-bit PNG of counts ("depth_scale" metres per count, 0.001 by default; 0 = no
// reading, REP 118's raw form) or a 32-bit float TIFF of metres (NaN = no reading), the
// camera-to-world pose ("camera_to_world": {"position": [x,y,z], "orientation": [x,y,z,w]} or
// {"matrix": 16 numbers row-major}; required with more than one image), an optional mask (a PNG
// part or base64, non-zero = object) or pixel "box" {x, y, width, height}. Globally: k, extend_k,
// extend_below_inlier, scan_grasps, scan_grasps_below_inlier, top_n, crosstest ("stored" / "live"),
// ranking, workspace {min_m, max_m}, scan_check ("demote" / "drop" / "flag"), frame_id (echoed),
// hand (must be the release's), include (what a viewer wants beside the grasps: "scan_points",
// "hand" link poses, "contacts"; see serve/plan_detail.h). Every fault throws RequestError naming
// the field (a JSON path such as images[1].camera_info.K) and its problem class: malformed (the
// request cannot be read: bad JSON, missing or mistyped field, undecodable image), too large (a
// configured limit), unprocessable (well-formed but unusable: non-finite or impossible intrinsics,
// a non-rigid pose, sizes that disagree). Depth is converted to millimetres and undistorted
// (nearest pixel, so no depth is blended across an edge) before it reaches the pipeline. Pure
// functions: thread-safe.
#pragma once

#include <cstddef>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "capgrasp/plan/pipeline.h"
#include "capgrasp/util/error.h"

namespace capgrasp::serve {

struct Limits {
  std::size_t max_body_bytes = std::size_t{64} << 20;
  int max_images = 64;
  int max_image_width = 4096;
  int max_image_height = 4096;
  double request_timeout_s = 30;
  // Throws Error(kInvalidInput) naming the bad field.
  void Validate() const;
};

enum class ProblemClass { kMalformed, kTooLarge, kUnprocessable };

class RequestError : public Error {
 public:
  RequestError(ProblemClass problem, std::string field, const std::string& detail);
  ProblemClass problem() const { return problem_; }
  const std::string& field() const { return field_; }

 private:
  ProblemClass problem_;
  std::string field_;
};

struct PlanRequest {
  std::vector<plan::ScanImage> images;
  plan::PlanOptions options;
  std::string frame_id = "world";
  std::string hand;  // empty: the release's
  // Optional parts of the answer (request field "include").
  struct Include {
    bool scan_points = false;  // scan.points_m
    bool hand = false;         // grasps[].hand: link poses, pre and final
    bool contacts = false;     // grasps[].contacts: points and inward normals
    bool any() const { return scan_points || hand || contacts; }
  } include;
};

// A body part of a multipart request.
struct Part {
  std::string content_type;
  std::string_view bytes;
};

// application/json: the request with base64 image data.
PlanRequest ParseJsonRequest(std::string_view body, const Limits& limits);
// multipart/form-data: `parts` by name, one of them "request".
PlanRequest ParseMultipartRequest(const std::map<std::string, Part>& parts, const Limits& limits);

// Standard base64 (RFC 4648, '=' padding, whitespace ignored); throws RequestError(kMalformed)
// naming `field` for anything else.
std::string DecodeBase64(std::string_view text, const std::string& field);
std::string EncodeBase64(std::string_view bytes);

}  // namespace capgrasp::serve
