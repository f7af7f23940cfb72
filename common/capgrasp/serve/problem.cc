#include "capgrasp/serve/problem.h"

#include "capgrasp/plan/pipeline.h"
#include "capgrasp/serve/request.h"
#include "capgrasp/util/error.h"

namespace capgrasp::serve {
namespace {

Problem Make(
    int status, const char* kind, const char* title, std::string detail, std::string field) {
  Problem p;
  p.status = status;
  p.type = std::string("urn:capgrasp:problem:") + kind;
  p.title = title;
  p.detail = std::move(detail);
  p.field = std::move(field);
  return p;
}

}  // namespace

nlohmann::json Problem::ToJson() const {
  nlohmann::json j = {{"type", type}, {"title", title}, {"status", status}, {"detail", detail}};
  j["field"] = field.empty() ? nlohmann::json(nullptr) : nlohmann::json(field);
  return j;
}

Problem ProblemFor(const std::exception& error) {
  if (const auto* r = dynamic_cast<const RequestError*>(&error)) {
    switch (r->problem()) {
      case ProblemClass::kMalformed:
        return Make(400, "malformed", "Malformed request", r->what(), r->field());
      case ProblemClass::kTooLarge:
        return Make(413, "too-large", "Request above a limit", r->what(), r->field());
      case ProblemClass::kUnprocessable:
        return Make(422, "unprocessable", "Request cannot be processed", r->what(), r->field());
    }
  }
  if (dynamic_cast<const plan::DeadlineError*>(&error))
    return Make(503, "timeout", "Request time limit reached", error.what(), "");
  if (const auto* e = dynamic_cast<const Error*>(&error)) {
    const std::string what = e->what();
    switch (e->kind()) {
      case ErrorKind::kInvalidInput:
        return Make(422, "unprocessable", "Request cannot be processed", what, "images");
      default:
        break;
    }
  }
  Problem p = Make(500,
                   "internal",
                   "Internal server error",
                   "the server failed on this request; the log has the details",
                   "");
  p.log = error.what();
  return p;
}

Problem HttpProblem(int status, const std::string& detail, const std::string& field) {
  switch (status) {
    case 400:
      return Make(400, "malformed", "Malformed request", detail, field);
    case 401:
      return Make(401, "unauthorized", "Bearer token missing or wrong", detail, field);
    case 404:
      return Make(404, "not-found", "No such resource", detail, field);
    case 405:
      return Make(405, "method-not-allowed", "Method not allowed", detail, field);
    case 413:
      return Make(413, "too-large", "Request above a limit", detail, field);
    case 415:
      return Make(415, "unsupported-media-type", "Unsupported media type", detail, field);
    case 503:
      return Make(503, "unavailable", "Service unavailable", detail, field);
    default:
      return Make(status, "http", "HTTP error", detail, field);
  }
}

}  // namespace capgrasp::serve
