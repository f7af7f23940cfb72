// docs/api.md checked against the OpenAPI document the server serves: every route's path and
// every field of the grasp-plan request and of a returned grasp is named in the page.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "openapi.h"

namespace capgrasp::server {
namespace {

std::string ApiPage() {
  std::ifstream in(std::filesystem::path(CAPGRASP_SOURCE_DIR) / "docs" / "api.md");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Named as code: `name`, `name[]` or `name.field`.
bool Names(const std::string& page, const std::string& name) {
  for (std::size_t at = page.find("`" + name); at != std::string::npos;
       at = page.find("`" + name, at + 1)) {
    const char next = at + 1 + name.size() < page.size() ? page[at + 1 + name.size()] : ' ';
    if (next == '`' || next == '[' || next == '.') return true;
  }
  return false;
}

// The schema's property names the page does not name.
std::vector<std::string> Unnamed(const std::string& page, const nlohmann::json& schema) {
  std::vector<std::string> missing;
  for (const auto& [name, sub] : schema.at("properties").items())
    if (!Names(page, name)) missing.push_back(name);
  return missing;
}

TEST(ApiDoc, NamesEveryRouteAndEveryRequestAndGraspField) {
  const std::string page = ApiPage();
  ASSERT_FALSE(page.empty()) << "docs/api.md not found";
  for (const Route& r : Routes())
    EXPECT_NE(page.find(r.path), std::string::npos) << r.method << " " << r.path;
  const nlohmann::json doc = OpenApiDocument();
  const nlohmann::json& schemas = doc.at("components").at("schemas");
  const nlohmann::json& request = schemas.at("GraspPlanRequest");
  const nlohmann::json& grasp = schemas.at("GraspPlan").at("properties").at("grasps").at("items");
  EXPECT_GE(request.at("properties").size() + grasp.at("properties").size(), 20u);
  EXPECT_EQ(Unnamed(page, request), std::vector<std::string>{}) << "request fields";
  EXPECT_EQ(Unnamed(page, grasp), std::vector<std::string>{}) << "grasp fields";
  // The check itself: a planted field the page does not name is reported.
  const nlohmann::json planted = {{"properties", {{"k", {}}, {"no_such_field_planted", {}}}}};
  EXPECT_EQ(Unnamed(page, planted), std::vector<std::string>{"no_such_field_planted"});
}

}  // namespace
}  // namespace capgrasp::server
