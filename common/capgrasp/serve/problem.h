// Errors as HTTP answers: one mapping from an exception to a status and an RFC 9457 problem
// document ({"type", "title", "status", "detail", "field"}; served as application/problem+json).
// The caller's faults are 4xx: a malformed request 400, a limit 413, a well-formed but
// unusable one 422 (including a pipeline Error(kInvalidInput), e.g. an empty segmentation),
// a deadline 503; capgrasp's own faults (I/O, database, device, internal) and anything
// unexpected are 500 with a generic detail (the message goes to the log only).
// Pure functions: thread-safe.
#pragma once

#include <exception>
#include <nlohmann/json.hpp>
#include <string>

namespace capgrasp::serve {

struct Problem {
  int status = 500;
  std::string type;   // a URI naming the problem kind, e.g. "urn:capgrasp:problem:malformed"
  std::string title;  // short, the same for every problem of the type
  std::string detail;
  std::string field;  // the offending field (a JSON path); empty when none
  std::string log;    // what the server logs (the full message of a 5xx)
  nlohmann::json ToJson() const;
};

Problem ProblemFor(const std::exception& error);
// A problem without an exception: 401, 404, 405, 413, 415 from the HTTP layer.
Problem HttpProblem(int status, const std::string& detail, const std::string& field = "");

inline constexpr const char* kProblemContentType = "application/problem+json";

}  // namespace capgrasp::serve
