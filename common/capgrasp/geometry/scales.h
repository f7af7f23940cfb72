// Model scales, as in the seed paper: each model is planned at several multiples of a
// reference size. Metric models: 1.0 is the real size. Unitless models: at 1.0 the model's
// bounding-sphere radius equals kToyReferenceRadiusM, that of a coffee mug (the YCB 025_mug,
// 11.7 x 9.3 x 8.1 cm, has a bounding-sphere radius of about 8.5 cm): a toy-sized object a
// Barrett hand can grasp.
#pragma once

#include <string_view>
#include <vector>

namespace capgrasp {

inline constexpr double kToyReferenceRadiusM = 0.085;

inline std::vector<double> DefaultScales() { return {0.75, 1.0, 1.25, 1.5}; }

// Parses "0.75,1,1.25,1.5"; throws Error(kInvalidInput) on an empty list, a non-number,
// a value outside (0, 100] or a repeated value. The result is sorted.
std::vector<double> ParseScales(std::string_view text);

}  // namespace capgrasp
