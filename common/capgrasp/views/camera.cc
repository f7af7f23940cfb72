#include "capgrasp/views/camera.h"

#include <cmath>
#include <sstream>
#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

constexpr int kMaxImageSide = 16384;

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

void PinholeIntrinsics::Validate() const {
  auto bad = [](const char* field, const std::string& value, const char* expected) {
    ThrowInvalid(std::string("intrinsics: ") + field + " = " + value + " is invalid (expected " +
                 expected + ")");
  };
  if (width < 1 || width > kMaxImageSide) bad("width", std::to_string(width), "1..16384 pixels");
  if (height < 1 || height > kMaxImageSide) {
    bad("height", std::to_string(height), "1..16384 pixels");
  }
  if (!std::isfinite(fx) || fx <= 0) bad("fx", Num(fx), "a finite focal length > 0 pixels");
  if (!std::isfinite(fy) || fy <= 0) bad("fy", Num(fy), "a finite focal length > 0 pixels");
  if (!std::isfinite(cx)) bad("cx", Num(cx), "a finite principal point");
  if (!std::isfinite(cy)) bad("cy", Num(cy), "a finite principal point");
}

Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye,
                         const Eigen::Vector3d& target,
                         const Eigen::Vector3d& up) {
  if (!eye.allFinite() || !target.allFinite() || !up.allFinite()) {
    ThrowInvalid("look-at: eye, target and up must be finite");
  }
  const Eigen::Vector3d forward = target - eye;
  const double distance = forward.norm();
  if (!(distance > 0)) ThrowInvalid("look-at: eye and target are the same point");
  const Eigen::Vector3d z = forward / distance;

  Eigen::Vector3d x = z.cross(up);
  const double up_norm = up.norm();
  if (!(up_norm > 0) || x.norm() < 1e-6 * up_norm) {
    int axis = 0;
    for (int i = 1; i < 3; ++i) {
      if (std::abs(z[i]) < std::abs(z[axis])) axis = i;
    }
    x = z.cross(Eigen::Vector3d::Unit(axis));
  }
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);  // down

  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear().col(0) = x;
  pose.linear().col(1) = y;
  pose.linear().col(2) = z;
  pose.translation() = eye;
  return pose;
}

}  // namespace capgrasp
