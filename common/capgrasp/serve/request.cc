#include "capgrasp/serve/request.h"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "capgrasp/views/sensor.h"

namespace capgrasp::serve {
namespace {

using Json = nlohmann::json;

[[noreturn]] void Malformed(const std::string& field, const std::string& detail) {
  throw RequestError(ProblemClass::kMalformed, field, detail);
}
[[noreturn]] void Unprocessable(const std::string& field, const std::string& detail) {
  throw RequestError(ProblemClass::kUnprocessable, field, detail);
}
[[noreturn]] void TooLarge(const std::string& field, const std::string& detail) {
  throw RequestError(ProblemClass::kTooLarge, field, detail);
}

std::string Join(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

const Json* Optional(const Json& obj, const std::string& key) {
  auto it = obj.find(key);
  return it == obj.end() || it->is_null() ? nullptr : &*it;
}
const Json& Required(const Json& obj, const std::string& key, const std::string& path) {
  const Json* j = Optional(obj, key);
  if (!j) Malformed(Join(path, key), "required field missing");
  return *j;
}
double Number(const Json& j, const std::string& field) {
  if (!j.is_number()) Malformed(field, "expected a number, got " + std::string(j.type_name()));
  const double v = j.get<double>();
  if (!std::isfinite(v)) Unprocessable(field, "not finite");
  return v;
}
int Integer(const Json& j, const std::string& field, int lo, int hi) {
  if (!j.is_number_integer())
    Malformed(field, "expected an integer, got " + std::string(j.type_name()));
  const auto v = j.get<std::int64_t>();
  if (v < lo || v > hi)
    Unprocessable(
        field, std::to_string(v) + " is outside " + std::to_string(lo) + ".." + std::to_string(hi));
  return static_cast<int>(v);
}
std::string String(const Json& j, const std::string& field) {
  if (!j.is_string()) Malformed(field, "expected a string, got " + std::string(j.type_name()));
  return j.get<std::string>();
}
std::vector<double> Numbers(const Json& j, const std::string& field, std::size_t n) {
  if (!j.is_array()) Malformed(field, "expected an array of " + std::to_string(n) + " numbers");
  if (j.size() != n)
    Malformed(field, "expected " + std::to_string(n) + " numbers, got " + std::to_string(j.size()));
  std::vector<double> out;
  for (std::size_t i = 0; i < n; ++i)
    out.push_back(Number(j[i], field + "[" + std::to_string(i) + "]"));
  return out;
}

std::uint32_t Read32(std::string_view b, std::size_t at, bool little) {
  const auto* p = reinterpret_cast<const unsigned char*>(b.data() + at);
  return little ? (p[0] | (p[1] << 8) | (p[2] << 16) | (std::uint32_t{p[3]} << 24))
                : ((std::uint32_t{p[0]} << 24) | (p[1] << 16) | (p[2] << 8) | p[3]);
}
std::uint16_t Read16(std::string_view b, std::size_t at, bool little) {
  const auto* p = reinterpret_cast<const unsigned char*>(b.data() + at);
  return static_cast<std::uint16_t>(little ? (p[0] | (p[1] << 8)) : ((p[0] << 8) | p[1]));
}

// A TIFF's first image size from its first directory, read before decoding so a small file
// cannot claim a huge image.
std::pair<std::uint32_t, std::uint32_t> TiffSize(std::string_view b, const std::string& field) {
  if (b.size() < 8) Malformed(field, "truncated TIFF header");
  const bool little = b[0] == 'I';
  const std::uint32_t ifd = Read32(b, 4, little);
  if (ifd + 2 > b.size()) Malformed(field, "truncated TIFF: the first directory is past the end");
  const std::uint16_t entries = Read16(b, ifd, little);
  if (ifd + 2 + std::size_t{entries} * 12 > b.size())
    Malformed(field, "truncated TIFF: the first directory runs past the end");
  std::uint32_t width = 0, height = 0;
  for (std::uint16_t e = 0; e < entries; ++e) {
    const std::size_t at = ifd + 2 + std::size_t{e} * 12;
    const std::uint16_t tag = Read16(b, at, little), type = Read16(b, at + 2, little);
    const std::uint32_t value = type == 3 ? Read16(b, at + 8, little) : Read32(b, at + 8, little);
    if (tag == 256) width = value;
    if (tag == 257) height = value;
  }
  if (width == 0 || height == 0) Malformed(field, "TIFF without an image width and length");
  return {width, height};
}

bool IsPng(std::string_view b) { return b.size() >= 8 && b.substr(0, 8) == "\x89PNG\r\n\x1a\n"; }
bool IsTiff(std::string_view b) {
  return b.size() >= 4 && (b.substr(0, 4) == std::string_view("II*\0", 4) ||
                           b.substr(0, 4) == std::string_view("MM\0*", 4));
}

void CheckSize(std::uint32_t w, std::uint32_t h, const Limits& limits, const std::string& field) {
  if (w > static_cast<std::uint32_t>(limits.max_image_width) ||
      h > static_cast<std::uint32_t>(limits.max_image_height))
    TooLarge(field,
             std::to_string(w) + " x " + std::to_string(h) + " pixels, above the limit of " +
                 std::to_string(limits.max_image_width) + " x " +
                 std::to_string(limits.max_image_height));
}

cv::Mat DecodeOpenCv(std::string_view bytes, int flags, const std::string& field) {
  cv::Mat image;
  try {
    const cv::Mat buffer(
        1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
    image = cv::imdecode(buffer, flags);
  } catch (const cv::Exception& e) {
    Malformed(field, std::string("could not be decoded: ") + e.what());
  }
  if (image.empty()) Malformed(field, "could not be decoded (truncated or corrupt)");
  return image;
}

// The depth of one image in millimetres (CV_16UC1, 0 = no reading).
cv::Mat DecodeDepth(std::string_view bytes,
                    double depth_scale,
                    const Limits& limits,
                    const std::string& field) {
  if (IsPng(bytes)) {
    if (bytes.size() < 24) Malformed(field, "truncated PNG header");
    CheckSize(Read32(bytes, 16, false), Read32(bytes, 20, false), limits, field);
    cv::Mat counts;
    try {
      counts = DecodeDepthPng(
          std::span(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size()), field);
    } catch (const Error& e) {
      Malformed(field, e.what());
    }
    if (depth_scale == 0.001) return counts;
    cv::Mat mm(counts.size(), CV_16UC1);
    for (int v = 0; v < counts.rows; ++v)
      for (int u = 0; u < counts.cols; ++u) {
        const double m = counts.at<std::uint16_t>(v, u) * depth_scale * 1000.0;
        mm.at<std::uint16_t>(v, u) =
            m >= 0.5 && m < 65535.5 ? static_cast<std::uint16_t>(std::lround(m)) : 0;
      }
    return mm;
  }
  if (IsTiff(bytes)) {
    const auto [w, h] = TiffSize(bytes, field);
    CheckSize(w, h, limits, field);
    const cv::Mat metres = DecodeOpenCv(bytes, cv::IMREAD_UNCHANGED, field);
    if (metres.type() != CV_32FC1)
      Malformed(field,
                "a TIFF depth image must be single-channel 32-bit float metres (OpenCV type " +
                    std::to_string(metres.type()) + ")");
    cv::Mat mm(metres.size(), CV_16UC1);
    for (int v = 0; v < metres.rows; ++v)
      for (int u = 0; u < metres.cols; ++u) {
        const double m = metres.at<float>(v, u) * 1000.0;
        mm.at<std::uint16_t>(v, u) = std::isfinite(m) && m >= 0.5 && m < 65535.5
                                         ? static_cast<std::uint16_t>(std::lround(m))
                                         : 0;
      }
    return mm;
  }
  Malformed(field, "neither a PNG nor a TIFF (" + std::to_string(bytes.size()) + " bytes)");
}

cv::Mat DecodeMask(std::string_view bytes, const Limits& limits, const std::string& field) {
  if (!IsPng(bytes)) Malformed(field, "a mask must be a PNG");
  if (bytes.size() < 24) Malformed(field, "truncated PNG header");
  CheckSize(Read32(bytes, 16, false), Read32(bytes, 20, false), limits, field);
  const cv::Mat m = DecodeOpenCv(bytes, cv::IMREAD_UNCHANGED, field);
  if (m.channels() != 1) Malformed(field, "a mask must be single-channel");
  cv::Mat out;
  cv::compare(m, 0, out, cv::CMP_NE);  // 255 where non-zero
  return out;
}

PinholeIntrinsics ParseCameraInfo(const Json& j, const std::string& path, cv::Mat* K, cv::Mat* D) {
  if (!j.is_object()) Malformed(path, "expected an object (sensor_msgs/CameraInfo fields)");
  PinholeIntrinsics in;
  in.width = Integer(Required(j, "width", path), Join(path, "width"), 1, 1 << 16);
  in.height = Integer(Required(j, "height", path), Join(path, "height"), 1, 1 << 16);
  const std::vector<double> k = Numbers(Required(j, "K", path), Join(path, "K"), 9);
  const std::string kf = Join(path, "K");
  if (!(k[0] > 0) || !(k[4] > 0)) Unprocessable(kf, "focal lengths K[0] and K[4] must be > 0");
  if (k[1] != 0) Unprocessable(kf, "skew K[1] must be 0");
  if (k[3] != 0 || k[6] != 0 || k[7] != 0 || k[8] != 1)
    Unprocessable(kf, "not a camera matrix: expected K[3] = K[6] = K[7] = 0 and K[8] = 1");
  in.fx = k[0];
  in.fy = k[4];
  in.cx = k[2];
  in.cy = k[5];
  *K = (cv::Mat_<double>(3, 3) << k[0], 0, k[2], 0, k[4], k[5], 0, 0, 1);
  std::string model = "none";
  if (const Json* m = Optional(j, "distortion_model"))
    model = String(*m, Join(path, "distortion_model"));
  if (model == "plumb_bob") {
    const std::vector<double> d = Numbers(Required(j, "D", path), Join(path, "D"), 5);
    if (std::any_of(d.begin(), d.end(), [](double x) { return x != 0; })) *D = cv::Mat(d, true);
  } else if (model == "none" || model.empty()) {
    if (const Json* d = Optional(j, "D"); d && d->is_array() && !d->empty())
      Unprocessable(Join(path, "D"), "distortion coefficients without a distortion_model");
  } else {
    Unprocessable(Join(path, "distortion_model"),
                  "'" + model + "' is not supported (none or plumb_bob)");
  }
  try {
    in.Validate();
  } catch (const Error& e) {
    Unprocessable(path, e.what());
  }
  return in;
}

Eigen::Isometry3d ParsePose(const Json& j, const std::string& path) {
  if (!j.is_object()) Malformed(path, "expected {position, orientation} or {matrix}");
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  if (const Json* m = Optional(j, "matrix")) {
    const std::vector<double> v = Numbers(*m, Join(path, "matrix"), 16);
    Eigen::Matrix4d mat = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(v.data());
    if (mat.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
      Unprocessable(Join(path, "matrix"), "the last row must be 0 0 0 1");
    const Eigen::Matrix3d r = mat.topLeftCorner<3, 3>();
    if ((r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-4 || r.determinant() < 0)
      Unprocessable(Join(path, "matrix"),
                    "not a rigid transform (rotation part not orthonormal "
                    "with determinant +1)");
    pose.matrix() = mat;
    // Re-orthonormalise the small rounding of a serialised matrix.
    pose.linear() = Eigen::Quaterniond(r).normalized().toRotationMatrix();
    return pose;
  }
  const std::vector<double> p = Numbers(Required(j, "position", path), Join(path, "position"), 3);
  const std::vector<double> q =
      Numbers(Required(j, "orientation", path), Join(path, "orientation"), 4);
  const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);  // x y z w as ROS gives it
  if (std::abs(quat.norm() - 1.0) > 1e-3)
    Unprocessable(Join(path, "orientation"),
                  "not a unit quaternion (norm " + std::to_string(quat.norm()) + ")");
  pose.linear() = quat.normalized().toRotationMatrix();
  pose.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return pose;
}

// Resolves an image's bytes: multipart parts by name, or base64 in the JSON.
class Bytes {
 public:
  virtual ~Bytes() = default;
  virtual std::string_view Get(const Json& image,
                               const std::string& key_part,
                               const std::string& key_data,
                               const std::string& path,
                               bool required,
                               std::string* storage) const = 0;
};

class MultipartBytes final : public Bytes {
 public:
  explicit MultipartBytes(const std::map<std::string, Part>& parts) : parts_(parts) {}
  std::string_view Get(const Json& image,
                       const std::string& key_part,
                       const std::string& key_data,
                       const std::string& path,
                       bool required,
                       std::string* storage) const override {
    if (const Json* d = Optional(image, key_data))
      return *storage = DecodeBase64(String(*d, Join(path, key_data)), Join(path, key_data));
    const Json* name = Optional(image, key_part);
    if (!name) {
      if (required)
        Malformed(Join(path, key_part), "required field missing (the image's part name)");
      return {};
    }
    const std::string n = String(*name, Join(path, key_part));
    auto it = parts_.find(n);
    if (it == parts_.end()) Malformed(Join(path, key_part), "no body part named '" + n + "'");
    return it->second.bytes;
  }

 private:
  const std::map<std::string, Part>& parts_;
};

class Base64Bytes final : public Bytes {
 public:
  std::string_view Get(const Json& image,
                       const std::string& key_part,
                       const std::string& key_data,
                       const std::string& path,
                       bool required,
                       std::string* storage) const override {
    const Json* d = Optional(image, key_data);
    if (!d) {
      if (Optional(image, key_part))
        Malformed(Join(path, key_part), "a part name needs a multipart/form-data body");
      if (required) Malformed(Join(path, key_data), "required field missing (base64 image)");
      return {};
    }
    return *storage = DecodeBase64(String(*d, Join(path, key_data)), Join(path, key_data));
  }
};

// The undistorted image of a plumb_bob camera (D = k1 k2 p1 p2 k3): each output pixel takes the
// nearest input pixel at its distorted position, so no depth is blended across an edge.
cv::Mat Undistort(const cv::Mat& src, const PinholeIntrinsics& in, const cv::Mat& D) {
  const double k1 = D.at<double>(0), k2 = D.at<double>(1), p1 = D.at<double>(2),
               p2 = D.at<double>(3), k3 = D.at<double>(4);
  cv::Mat out = cv::Mat::zeros(src.size(), src.type());
  for (int v = 0; v < src.rows; ++v)
    for (int u = 0; u < src.cols; ++u) {
      const double x = (u - in.cx) / in.fx, y = (v - in.cy) / in.fy;
      const double r2 = x * x + y * y;
      const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
      const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
      const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
      const long su = std::lround(in.fx * xd + in.cx), sv = std::lround(in.fy * yd + in.cy);
      if (su < 0 || sv < 0 || su >= src.cols || sv >= src.rows) continue;
      if (src.type() == CV_16UC1)
        out.at<std::uint16_t>(v, u) =
            src.at<std::uint16_t>(static_cast<int>(sv), static_cast<int>(su));
      else
        out.at<std::uint8_t>(v, u) =
            src.at<std::uint8_t>(static_cast<int>(sv), static_cast<int>(su));
    }
  return out;
}

plan::ScanImage ParseImage(const Json& j,
                           const std::string& path,
                           const Bytes& bytes,
                           const Limits& limits) {
  if (!j.is_object()) Malformed(path, "expected an object");
  plan::ScanImage image;
  cv::Mat K, D;
  image.frame.intrinsics =
      ParseCameraInfo(Required(j, "camera_info", path), Join(path, "camera_info"), &K, &D);
  double depth_scale = 0.001;
  if (const Json* s = Optional(j, "depth_scale")) {
    depth_scale = Number(*s, Join(path, "depth_scale"));
    if (!(depth_scale > 0) || depth_scale > 1)
      Unprocessable(Join(path, "depth_scale"), "metres per count must be in (0, 1]");
  }
  if (const Json* p = Optional(j, "camera_to_world"))
    image.frame.camera_to_world = ParsePose(*p, Join(path, "camera_to_world"));
  std::string storage;
  const std::string_view depth = bytes.Get(j, "part", "data", path, true, &storage);
  const std::string depth_field = Join(path, Optional(j, "part") ? "part" : "data");
  image.frame.depth_mm = DecodeDepth(depth, depth_scale, limits, depth_field);
  const PinholeIntrinsics& in = image.frame.intrinsics;
  if (image.frame.depth_mm.cols != in.width || image.frame.depth_mm.rows != in.height)
    Unprocessable(Join(path, "camera_info"),
                  "width x height " + std::to_string(in.width) + " x " + std::to_string(in.height) +
                      " differ from the depth image's " +
                      std::to_string(image.frame.depth_mm.cols) + " x " +
                      std::to_string(image.frame.depth_mm.rows));
  std::string mask_storage;
  const std::string_view mask = bytes.Get(j, "mask_part", "mask", path, false, &mask_storage);
  if (!mask.empty()) {
    const std::string field = Join(path, Optional(j, "mask_part") ? "mask_part" : "mask");
    image.mask = DecodeMask(mask, limits, field);
    if (image.mask.size() != image.frame.depth_mm.size())
      Unprocessable(field, "the mask's size differs from the depth image's");
  }
  if (const Json* b = Optional(j, "box")) {
    const std::string bp = Join(path, "box");
    if (!b->is_object()) Malformed(bp, "expected {x, y, width, height}");
    plan::PixelBox box;
    box.x = Integer(Required(*b, "x", bp), Join(bp, "x"), 0, in.width - 1);
    box.y = Integer(Required(*b, "y", bp), Join(bp, "y"), 0, in.height - 1);
    box.width = Integer(Required(*b, "width", bp), Join(bp, "width"), 1, in.width - box.x);
    box.height = Integer(Required(*b, "height", bp), Join(bp, "height"), 1, in.height - box.y);
    image.box = box;
  }
  if (!D.empty()) {
    image.frame.depth_mm = Undistort(image.frame.depth_mm, in, D);
    if (!image.mask.empty()) image.mask = Undistort(image.mask, in, D);
  }
  return image;
}

PlanRequest ParseRequestObject(const Json& j, const Bytes& bytes, const Limits& limits) {
  if (!j.is_object()) Malformed("", "the request must be a JSON object");
  PlanRequest r;
  if (const Json* v = Optional(j, "k")) r.options.k = Integer(*v, "k", 1, 64);
  if (const Json* v = Optional(j, "extend_k")) r.options.extend_k = Integer(*v, "extend_k", 0, 64);
  if (const Json* v = Optional(j, "extend_below_inlier")) {
    r.options.extend_below_inlier = Number(*v, "extend_below_inlier");
    if (!(r.options.extend_below_inlier >= 0 && r.options.extend_below_inlier <= 1))
      Unprocessable("extend_below_inlier", "expected a share in [0, 1]");
  }
  if (const Json* v = Optional(j, "scan_grasps"))
    r.options.scan_grasps = Integer(*v, "scan_grasps", 0, 100);
  if (const Json* v = Optional(j, "scan_grasps_below_inlier")) {
    r.options.scan_grasps_below_inlier = Number(*v, "scan_grasps_below_inlier");
    if (!(r.options.scan_grasps_below_inlier >= 0 && r.options.scan_grasps_below_inlier <= 2))
      Unprocessable("scan_grasps_below_inlier", "expected a share in [0, 2] (above 1: always)");
  }
  if (const Json* v = Optional(j, "top_n")) r.options.top_n = Integer(*v, "top_n", 1, 1000);
  if (const Json* v = Optional(j, "exclude_model_id"))
    r.options.exclude_model_id =
        Integer(*v, "exclude_model_id", 1, std::numeric_limits<int>::max());
  if (const Json* v = Optional(j, "frame_id")) r.frame_id = String(*v, "frame_id");
  if (const Json* v = Optional(j, "hand")) r.hand = String(*v, "hand");
  if (const Json* v = Optional(j, "include")) {
    if (!v->is_array()) Malformed("include", "expected an array of names");
    for (std::size_t i = 0; i < v->size(); ++i) {
      const std::string field = "include[" + std::to_string(i) + "]";
      const std::string s = String((*v)[i], field);
      if (s == "scan_points")
        r.include.scan_points = true;
      else if (s == "hand")
        r.include.hand = true;
      else if (s == "contacts")
        r.include.contacts = true;
      else
        Unprocessable(field, "'" + s + "': expected scan_points, hand or contacts");
    }
  }
  // Geometric verification of the search's top candidates (plan::PlanOptions::verify): on by
  // default; false gives the paper's bag order.
  if (const Json* v = Optional(j, "verify")) {
    if (!v->is_boolean())
      Malformed("verify", "expected true or false, got " + std::string(v->type_name()));
    if (v->get<bool>())
      r.options.verify = align::VerifyOptions{};
    else
      r.options.verify.reset();
  }
  if (const Json* v = Optional(j, "verify_top_k")) {
    const int k = Integer(*v, "verify_top_k", 1, 200);
    if (!r.options.verify) Unprocessable("verify_top_k", "given with verify false");
    r.options.verify->top_k = k;
  }
  // The hub correction's weight (plan::PlanOptions::hub_weight): 0 turns it off.
  if (const Json* v = Optional(j, "hub_weight")) {
    if (!v->is_number())
      Malformed("hub_weight", "expected a number, got " + std::string(v->type_name()));
    const double w = v->get<double>();
    if (!(w >= 0 && w <= 10)) Unprocessable("hub_weight", "must be in [0, 10]");
    if (w > 0 && !r.options.verify) Unprocessable("hub_weight", "given with verify false");
    r.options.hub_weight = w;
  }
  if (const Json* v = Optional(j, "crosstest")) {
    const std::string s = String(*v, "crosstest");
    if (s == "stored")
      r.options.crosstest = plan::CrossTestSource::kStored;
    else if (s == "live")
      r.options.crosstest = plan::CrossTestSource::kLive;
    else
      Unprocessable("crosstest", "'" + s + "': expected stored or live");
  }
  if (const Json* v = Optional(j, "ranking")) {
    const std::string s = String(*v, "ranking");
    if (s == "hedged")
      r.options.ranking = plan::Ranking::kHedged;
    else if (s == "crosstest_fit")
      r.options.ranking = plan::Ranking::kCrossTestFit;
    else if (s == "crosstest")
      r.options.ranking = plan::Ranking::kCrossTest;
    else
      Unprocessable("ranking", "'" + s + "': expected hedged, crosstest_fit or crosstest");
  }
  // The live cross-tests' analysis (plan::PlanOptions::crosstest_analysis): static by default.
  if (const Json* v = Optional(j, "crosstest_analysis")) {
    const std::string s = String(*v, "crosstest_analysis");
    if (s == "static")
      r.options.crosstest_analysis = GraspAnalysis::kStatic;
    else if (s == "dynamic")
      r.options.crosstest_analysis = GraspAnalysis::kDynamic;
    else
      Unprocessable("crosstest_analysis", "'" + s + "': expected static or dynamic");
    if (r.options.crosstest_analysis == GraspAnalysis::kDynamic &&
        r.options.crosstest != plan::CrossTestSource::kLive)
      Unprocessable("crosstest_analysis", "dynamic needs crosstest live");
  }
  if (const Json* v = Optional(j, "scan_check")) {
    const std::string s = String(*v, "scan_check");
    if (s == "drop")
      r.options.scan_check = plan::ScanCheck::kDrop;
    else if (s == "flag")
      r.options.scan_check = plan::ScanCheck::kFlag;
    else if (s == "demote")
      r.options.scan_check = plan::ScanCheck::kDemote;
    else
      Unprocessable("scan_check", "'" + s + "': expected drop, flag or demote");
  }
  if (const Json* v = Optional(j, "seat")) {
    if (!v->is_boolean()) Malformed("seat", "expected true or false");
    r.options.seat_on_scan = v->get<bool>();
  }
  if (const Json* w = Optional(j, "workspace")) {
    if (!w->is_object()) Malformed("workspace", "expected {min_m, max_m}");
    const auto lo = Numbers(Required(*w, "min_m", "workspace"), "workspace.min_m", 3);
    const auto hi = Numbers(Required(*w, "max_m", "workspace"), "workspace.max_m", 3);
    plan::WorkspaceBox box{{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}};
    if ((box.min_m.array() >= box.max_m.array()).any())
      Unprocessable("workspace", "min_m must be below max_m on every axis");
    r.options.workspace = box;
  }
  const Json& images = Required(j, "images", "");
  if (!images.is_array()) Malformed("images", "expected an array");
  if (images.empty()) Malformed("images", "at least one image is required");
  if (static_cast<int>(images.size()) > limits.max_images)
    TooLarge("images",
             std::to_string(images.size()) + " images, above the limit of " +
                 std::to_string(limits.max_images));
  for (std::size_t i = 0; i < images.size(); ++i) {
    const std::string path = "images[" + std::to_string(i) + "]";
    if (images.size() > 1 && images[i].is_object() && !Optional(images[i], "camera_to_world"))
      Malformed(Join(path, "camera_to_world"), "required when there is more than one image");
    r.images.push_back(ParseImage(images[i], path, bytes, limits));
  }
  return r;
}

Json ParseJsonText(std::string_view text, const std::string& field) {
  Json j = Json::parse(text, nullptr, false);
  if (j.is_discarded()) Malformed(field, "not valid JSON");
  return j;
}

}  // namespace

void Limits::Validate() const {
  if (max_body_bytes < 1024) ThrowInvalid("limits: max_body_bytes must be at least 1024");
  if (max_images < 1) ThrowInvalid("limits: max_images must be >= 1");
  if (max_image_width < 2 || max_image_height < 2) ThrowInvalid("limits: image size must be >= 2");
  if (!(request_timeout_s > 0)) ThrowInvalid("limits: request_timeout_s must be > 0");
}

RequestError::RequestError(ProblemClass problem, std::string field, const std::string& detail)
    : Error(ErrorKind::kInvalidInput, (field.empty() ? std::string() : field + ": ") + detail),
      problem_(problem),
      field_(std::move(field)) {}

PlanRequest ParseJsonRequest(std::string_view body, const Limits& limits) {
  const Json j = ParseJsonText(body, "");
  return ParseRequestObject(j, Base64Bytes(), limits);
}

PlanRequest ParseMultipartRequest(const std::map<std::string, Part>& parts, const Limits& limits) {
  auto it = parts.find("request");
  if (it == parts.end())
    Malformed("request", "the multipart body has no 'request' part (the JSON)");
  const Json j = ParseJsonText(it->second.bytes, "request");
  return ParseRequestObject(j, MultipartBytes(parts), limits);
}

std::string DecodeBase64(std::string_view text, const std::string& field) {
  static const auto kTable = [] {
    std::array<int, 256> t{};
    t.fill(-1);
    const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for (int i = 0; i < 64; ++i) t[static_cast<unsigned char>(alphabet[i])] = i;
    return t;
  }();
  std::string out;
  out.reserve(text.size() * 3 / 4);
  std::uint32_t acc = 0;
  int bits = 0, pad = 0;
  std::size_t symbols = 0;
  for (char c : text) {
    if (c == ' ' || c == '\n' || c == '\r' || c == '\t') continue;
    if (c == '=') {
      ++pad;
      ++symbols;
      continue;
    }
    const int v = kTable[static_cast<unsigned char>(c)];
    if (v < 0 || pad > 0) Malformed(field, "not base64 (bad character or data after padding)");
    acc = (acc << 6) | static_cast<std::uint32_t>(v);
    bits += 6;
    ++symbols;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((acc >> bits) & 0xFF));
    }
  }
  if (symbols % 4 != 0 || pad > 2) Malformed(field, "not base64 (length not a multiple of 4)");
  return out;
}

std::string EncodeBase64(std::string_view bytes) {
  const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const std::uint32_t v = (std::uint32_t(static_cast<unsigned char>(bytes[i])) << 16) |
                            (std::uint32_t(static_cast<unsigned char>(bytes[i + 1])) << 8) |
                            static_cast<unsigned char>(bytes[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out.push_back(alphabet[(v >> s) & 63]);
  }
  if (i < bytes.size()) {
    std::uint32_t v = std::uint32_t(static_cast<unsigned char>(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= std::uint32_t(static_cast<unsigned char>(bytes[i + 1])) << 8;
    out.push_back(alphabet[(v >> 18) & 63]);
    out.push_back(alphabet[(v >> 12) & 63]);
    out.push_back(i + 1 < bytes.size() ? alphabet[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

}  // namespace capgrasp::serve
