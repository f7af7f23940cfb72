#include "capgrasp/geometry/scales.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "capgrasp/util/error.h"
#include "capgrasp/util/strings.h"

namespace capgrasp {

std::vector<double> ParseScales(std::string_view text) {
  std::vector<double> scales;
  for (const std::string& item : SplitString(text, ',')) {
    const double v = ParseDouble(item, "scales");
    if (!(v > 0 && v <= 100)) ThrowInvalid("scales: scale " + item + " is outside (0, 100]");
    scales.push_back(v);
  }
  if (scales.empty()) ThrowInvalid("scales: empty list");
  std::sort(scales.begin(), scales.end());
  for (std::size_t i = 1; i < scales.size(); ++i) {
    if (std::abs(scales[i] - scales[i - 1]) < 1e-12)
      ThrowInvalid("scales: scale " + std::to_string(scales[i]) + " is repeated");
  }
  return scales;
}

}  // namespace capgrasp
