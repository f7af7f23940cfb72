// The 60 view directions of the seed paper (section II-C) and the spherical caps over them.
//
// Views are the vertices of a truncated icosahedron, normalised to unit length; they point from
// the object's centre towards the camera. The order is fixed (indices are stored in releases,
// never renumber): the unnormalised vertices are the cyclic permutations of
//   A = (0, ±1, ±3φ),  B = (±1, ±(2+φ), ±2φ),  C = (±φ, ±2, ±(2φ+1)),   φ = (1+√5)/2,
// enumerated group A, B, C; within a group shift k = 0, 1, 2 places component i of the base
// triple at position (i+k) mod 3 (k=0: (a,b,c), k=1: (c,a,b), k=2: (b,c,a)); within a shift
// the signs of the three base components run (+,+,+), (+,+,-), (+,-,+), (+,-,-), (-,+,+), ...
// (first component slowest), skipping sign changes of a zero. View 0 = (0, 1, 3φ)/|.|.
// Nearest neighbours are 23.28 deg apart; no view is parallel to ±z (max |z| = 0.979).
//
// A cap of solid angle Ω around view v holds the views within θ = arccos(1 - Ω/2π) of v,
// compared on cosines with a tolerance of 1e-9 so a boundary view is decided the same way on
// every call (no view lies within 0.5 deg of the standard caps' boundaries).
// Everything here is pure and thread-safe; the direction table is a function-local constant.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string_view>
#include <vector>

namespace capgrasp {

inline constexpr int kNumViews = 60;

// The 60 unit view directions in the fixed order above.
const std::array<Eigen::Vector3d, kNumViews>& ViewDirections();

// The standard solid angles of the evaluation. Stored values: never renumber.
enum class SolidAngle : int { k0 = 0, kPiOver3 = 1, kPi = 2, k2Pi = 3, k4Pi = 4 };
inline constexpr std::array<SolidAngle, 5> kStandardSolidAngles = {
    SolidAngle::k0, SolidAngle::kPiOver3, SolidAngle::kPi, SolidAngle::k2Pi, SolidAngle::k4Pi};

// Steradians of a standard solid angle (0, π/3, π, 2π, 4π).
double Steradians(SolidAngle omega);
// "0", "pi/3", "pi", "2pi", "4pi".
std::string_view SolidAngleName(SolidAngle omega);
// Parses the names above; throws Error(kInvalidInput) naming the text otherwise.
SolidAngle ParseSolidAngle(std::string_view text);

// Cap half-angle θ = arccos(1 - Ω/2π) in radians; Ω in [0, 4π] steradians, else throws.
double CapHalfAngle(double omega_sr);

// Indices of the views within the cap of Ω steradians around view `center_view`, ascending
// (the centre itself included). Throws Error(kInvalidInput) for a bad index or Ω.
std::vector<int> CapMembers(int center_view, double omega_sr);
std::vector<int> CapMembers(int center_view, SolidAngle omega);

// Index of the view closest in angle to `direction` (any non-zero length); ties go to the
// lower index. Throws Error(kInvalidInput) for a zero or non-finite direction.
int NearestView(const Eigen::Vector3d& direction);

}  // namespace capgrasp
