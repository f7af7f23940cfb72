// The query server's routes, one table, and the OpenAPI 3 document generated from it. The HTTP
// layer registers exactly these routes (a handler per operation id, checked at start-up), so
// the document cannot drift from what is served; a test also walks the document against a
// running server. Pure data and functions: thread-safe.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace capgrasp::server {

struct Route {
  std::string method;        // "GET", "POST"
  std::string path;          // OpenAPI template, e.g. "/v1/models/{id}"
  std::string operation_id;  // handler key
  std::string summary;
  bool public_route = false;  // served without the bearer token
};

const std::vector<Route>& Routes();
// The path template as a regular expression for cpp-httplib ("{id}", "{view}" -> "(\d+)",
// "{file}" -> a file name of letters, digits, dots, dashes and underscores).
std::string RoutePattern(const Route& route);
nlohmann::json OpenApiDocument();

}  // namespace capgrasp::server
