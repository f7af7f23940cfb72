#include "capgrasp/views/viewpoints.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

constexpr double kCapCosTolerance = 1e-9;

std::array<Eigen::Vector3d, kNumViews> MakeViewDirections() {
  const double phi = std::numbers::phi;
  const std::array<std::array<double, 3>, 3> bases = {{
      {0.0, 1.0, 3.0 * phi},
      {1.0, 2.0 + phi, 2.0 * phi},
      {phi, 2.0, 2.0 * phi + 1.0},
  }};
  std::array<Eigen::Vector3d, kNumViews> out;
  int n = 0;
  for (const auto& base : bases) {
    for (int shift = 0; shift < 3; ++shift) {
      for (int signs = 0; signs < 8; ++signs) {
        Eigen::Vector3d v;
        bool skip = false;
        for (int i = 0; i < 3; ++i) {
          const bool negative = (signs >> (2 - i)) & 1;  // first component slowest
          if (negative && base[i] == 0.0) skip = true;
          v[(i + shift) % 3] = negative ? -base[i] : base[i];
        }
        if (skip) continue;
        CAPGRASP_CHECK(n < kNumViews, "truncated icosahedron has 60 vertices");
        out[n++] = v.normalized();
      }
    }
  }
  CAPGRASP_CHECK(n == kNumViews, "truncated icosahedron has 60 vertices");
  return out;
}

void CheckView(int view, const char* what) {
  if (view < 0 || view >= kNumViews) {
    ThrowInvalid(std::string(what) + " must be a view index in [0, 59], got " +
                 std::to_string(view));
  }
}

}  // namespace

const std::array<Eigen::Vector3d, kNumViews>& ViewDirections() {
  static const std::array<Eigen::Vector3d, kNumViews> directions = MakeViewDirections();
  return directions;
}

double Steradians(SolidAngle omega) {
  switch (omega) {
    case SolidAngle::k0:
      return 0.0;
    case SolidAngle::kPiOver3:
      return std::numbers::pi / 3.0;
    case SolidAngle::kPi:
      return std::numbers::pi;
    case SolidAngle::k2Pi:
      return 2.0 * std::numbers::pi;
    case SolidAngle::k4Pi:
      return 4.0 * std::numbers::pi;
  }
  ThrowInvalid("unknown SolidAngle value " + std::to_string(static_cast<int>(omega)));
}

std::string_view SolidAngleName(SolidAngle omega) {
  switch (omega) {
    case SolidAngle::k0:
      return "0";
    case SolidAngle::kPiOver3:
      return "pi/3";
    case SolidAngle::kPi:
      return "pi";
    case SolidAngle::k2Pi:
      return "2pi";
    case SolidAngle::k4Pi:
      return "4pi";
  }
  ThrowInvalid("unknown SolidAngle value " + std::to_string(static_cast<int>(omega)));
}

SolidAngle ParseSolidAngle(std::string_view text) {
  for (SolidAngle omega : kStandardSolidAngles) {
    if (text == SolidAngleName(omega)) return omega;
  }
  ThrowInvalid("unknown solid angle '" + std::string(text) +
               "' (expected one of 0, pi/3, pi, 2pi, 4pi)");
}

double CapHalfAngle(double omega_sr) {
  const double max_sr = 4.0 * std::numbers::pi;
  if (!std::isfinite(omega_sr) || omega_sr < 0.0 || omega_sr > max_sr * (1 + 1e-12)) {
    ThrowInvalid("solid angle must be in [0, 4pi] steradians, got " + std::to_string(omega_sr));
  }
  const double c = std::clamp(1.0 - omega_sr / (2.0 * std::numbers::pi), -1.0, 1.0);
  return std::acos(c);
}

std::vector<int> CapMembers(int center_view, double omega_sr) {
  CheckView(center_view, "cap centre view");
  const double cos_theta = std::cos(CapHalfAngle(omega_sr));
  const auto& dirs = ViewDirections();
  std::vector<int> members;
  for (int i = 0; i < kNumViews; ++i) {
    if (i == center_view || dirs[center_view].dot(dirs[i]) >= cos_theta - kCapCosTolerance) {
      members.push_back(i);
    }
  }
  return members;
}

std::vector<int> CapMembers(int center_view, SolidAngle omega) {
  return CapMembers(center_view, Steradians(omega));
}

int NearestView(const Eigen::Vector3d& direction) {
  const double norm = direction.norm();
  if (!std::isfinite(norm) || norm <= 0.0) {
    ThrowInvalid("nearest view: direction must be finite and non-zero");
  }
  const Eigen::Vector3d d = direction / norm;
  const auto& dirs = ViewDirections();
  int best = 0;
  double best_dot = -2.0;
  for (int i = 0; i < kNumViews; ++i) {
    const double dot = dirs[i].dot(d);
    if (dot > best_dot) {
      best_dot = dot;
      best = i;
    }
  }
  return best;
}

}  // namespace capgrasp
