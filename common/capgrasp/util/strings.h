// Small string helpers: splitting, trimming and strict number parsing with errors that name
// the field being parsed.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace capgrasp {

std::vector<std::string> SplitString(std::string_view text, char sep);  // trims each item
std::string Trim(std::string_view text);
std::string ToLower(std::string_view text);
// Whole-string parses; throw Error(kInvalidInput) "<field>: '<text>' is not a number".
double ParseDouble(std::string_view text, std::string_view field);
long long ParseInt(std::string_view text, std::string_view field);
// Current UTC time as ISO 8601, e.g. 2026-12-14T16:30:00Z.
std::string UtcNowIso8601();

}  // namespace capgrasp
