// Length units of source meshes and their conversion to metres.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace capgrasp {

enum class LengthUnit { kMetre, kCentimetre, kMillimetre, kInch, kUnitless };

// Parses "m", "cm", "mm", "in", "unitless" (also "metre(s)", "meter(s)", "inch", "none", "").
// Throws Error(kInvalidInput) naming the text otherwise.
LengthUnit ParseLengthUnit(std::string_view text);
std::string_view LengthUnitName(LengthUnit unit);
// Metres per unit; 1.0 for unitless (such meshes are rescaled to a reference size instead).
double MetresPerUnit(LengthUnit unit);
inline bool IsMetric(LengthUnit unit) { return unit != LengthUnit::kUnitless; }

}  // namespace capgrasp
