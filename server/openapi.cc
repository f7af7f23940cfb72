#include "openapi.h"

#include <utility>

namespace capgrasp::server {
namespace {

using Json = nlohmann::json;

Json Ref(const std::string& name) { return {{"$ref", "#/components/schemas/" + name}}; }

Json ProblemResponses(std::initializer_list<int> statuses) {
  Json r = Json::object();
  for (int s : statuses)
    r[std::to_string(s)] = {
        {"description", "error (RFC 9457 problem document)"},
        {"content", {{"application/problem+json", {{"schema", Ref("Problem")}}}}}};
  return r;
}

Json Pose() {
  return {
      {"type", "object"},
      {"properties",
       {{"position_m",
         {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 3}, {"maxItems", 3}}},
        {"orientation_xyzw",
         {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 4}, {"maxItems", 4}}}}}};
}

Json Schemas() {
  const Json number = {{"type", "number"}};
  const Json integer = {{"type", "integer"}};
  const Json str = {{"type", "string"}};
  const Json vec3 = {{"type", "array"}, {"items", number}, {"minItems", 3}, {"maxItems", 3}};
  Json image = {
      {"type", "object"},
      {"required", Json::array({"camera_info"})},
      {"properties",
       {{"part",
         {{"type", "string"},
          {"description", "multipart: the name of the part holding the depth image"}}},
        {"data",
         {{"type", "string"},
          {"format", "byte"},
          {"description", "application/json: the depth image, base64"}}},
        {"camera_info",
         {{"type", "object"},
          {"description", "sensor_msgs/CameraInfo fields"},
          {"required", Json::array({"width", "height", "K"})},
          {"properties",
           {{"width", integer},
            {"height", integer},
            {"K", {{"type", "array"}, {"items", number}, {"minItems", 9}, {"maxItems", 9}}},
            {"distortion_model",
             {{"type", "string"}, {"enum", Json::array({"none", "plumb_bob"})}}},
            {"D", {{"type", "array"}, {"items", number}}}}}}},
        {"depth_scale",
         {{"type", "number"},
          {"default", 0.001},
          {"description", "metres per count of a 16-bit PNG"}}},
        {"camera_to_world",
         {{"type", "object"},
          {"description",
           "{position, orientation (x y z w)} or {matrix: 16 numbers row-major}; required with "
           "more than one image"},
          {"properties",
           {{"position", vec3},
            {"orientation",
             {{"type", "array"}, {"items", number}, {"minItems", 4}, {"maxItems", 4}}},
            {"matrix",
             {{"type", "array"}, {"items", number}, {"minItems", 16}, {"maxItems", 16}}}}}}},
        {"mask_part", str},
        {"mask", {{"type", "string"}, {"format", "byte"}}},
        {"box",
         {{"type", "object"},
          {"properties",
           {{"x", integer}, {"y", integer}, {"width", integer}, {"height", integer}}}}}}}};
  Json request = {
      {"type", "object"},
      {"required", Json::array({"images"})},
      {"properties",
       {{"images", {{"type", "array"}, {"items", image}}},
        {"k", {{"type", "integer"}, {"default", 3}, {"minimum", 1}, {"maximum", 64}}},
        {"extend_k",
         {{"type", "integer"},
          {"default", 0},
          {"minimum", 0},
          {"maximum", 64},
          {"description",
           "when none of the k models fits the scan (best inlier share below "
           "extend_below_inlier), the next models are aligned too, up to extend_k; 0: never"}}},
        {"extend_below_inlier",
         {{"type", "number"}, {"default", 0.25}, {"minimum", 0}, {"maximum", 1}}},
        {"scan_grasps",
         {{"type", "integer"},
          {"default", 5},
          {"minimum", 0},
          {"maximum", 100},
          {"description",
           "grasps planned on the scan's own completed hull (the seen points mirrored, their "
           "convex hull) when the neighbours fit poorly (best inlier share below "
           "scan_grasps_below_inlier), ranked with the neighbours' as from one more neighbour "
           "(model_id -1, \"scan hull\"); 0: none"}}},
        {"scan_grasps_below_inlier",
         {{"type", "number"},
          {"default", 0.5},
          {"minimum", 0},
          {"maximum", 2},
          {"description", "above 1: always"}}},
        {"top_n", {{"type", "integer"}, {"default", 10}, {"minimum", 1}, {"maximum", 1000}}},
        {"exclude_model_id",
         {{"type", "integer"},
          {"minimum", 1},
          {"description",
           "a model of the release the search leaves out (a query of one of its own models as "
           "if it were unseen); 422 when the release has no such model"}}},
        {"hand", str},
        {"verify",
         {{"type", "boolean"},
          {"default", true},
          {"description",
           "re-rank the search's top candidates by the scan's fit to each after a quick "
           "alignment (geometric verification, the default); false: the bag distance's order "
           "(the paper's)"}}},
        {"verify_top_k", {{"type", "integer"}, {"default", 20}, {"minimum", 1}, {"maximum", 200}}},
        {"hub_weight",
         {{"type", "number"},
          {"default", 0},
          {"minimum", 0},
          {"maximum", 10},
          {"description",
           "hub correction of the verified ranking by the release's fit priors (its priors "
           "stage), z-scored, at this weight (0.1: the best measured for retrieval); 0, the "
           "default, turns it off; the answer's hub_corrected says whether it applied"}}},
        {"crosstest",
         {{"type", "string"}, {"enum", Json::array({"stored", "live"})}, {"default", "stored"}}},
        {"ranking",
         {{"type", "string"},
          {"enum", Json::array({"crosstest_fit", "hedged", "crosstest"})},
          {"default", "crosstest_fit"}}},
        {"crosstest_analysis",
         {{"type", "string"},
          {"enum", Json::array({"static", "dynamic"})},
          {"default", "static"},
          {"description",
           "the live cross-tests' analysis: static, or dynamic (the ODE test, the object free "
           "to move; about 0.1 s per test); dynamic needs crosstest live"}}},
        {"scan_check",
         {{"type", "string"},
          {"enum", Json::array({"demote", "drop", "flag"})},
          {"default", "demote"},
          {"description",
           "grasps whose hand would hold seen surface: demote (returned, flagged, after every "
           "clear grasp), drop (not returned) or flag (returned in place, flagged)"}}},
        {"seat",
         {{"type", "boolean"},
          {"default", true},
          {"description",
           "slide each grasp along its approach to where the open hand touches the scan"}}},
        {"workspace", {{"type", "object"}, {"properties", {{"min_m", vec3}, {"max_m", vec3}}}}},
        {"frame_id", {{"type", "string"}, {"default", "world"}}},
        {"include",
         {{"type", "array"},
          {"items",
           {{"type", "string"}, {"enum", Json::array({"scan_points", "hand", "contacts"})}}},
          {"description",
           "optional parts of the answer: scan.points_m, grasps[].hand (link poses, 4 x 4 "
           "row-major, pre and final), grasps[].contacts"}}}}}};
  Json grasp = {
      {"type", "object"},
      {"properties",
       {{"rank", integer},
        {"grasp_pose", Ref("Pose")},
        {"pregrasp_pose", Ref("Pose")},
        {"approach_direction", vec3},
        {"seat",
         {{"type", "object"},
          {"properties",
           {{"seated", {{"type", "boolean"}}},
            {"travel_m", number},
            {"carried_grasp_pose", Ref("Pose")}}}}},
        {"dofs", {{"type", "object"}}},
        {"joints", {{"type", "object"}}},
        {"crosstest",
         {{"type", "object"},
          {"properties",
           {{"closed", integer},
            {"tested", integer},
            {"mean_epsilon", number},
            {"own_epsilon", number}}}}},
        {"source", {{"type", "object"}}},
        {"scan_check", {{"type", "object"}}},
        {"moveit",
         {{"type", "object"}, {"description", "moveit_msgs/Grasp, its own field names"}}}}}};
  Json plan = {{"type", "object"},
               {"properties",
                {{"frame_id", str},
                 {"release_id", str},
                 {"outcome", str},
                 {"grasps", {{"type", "array"}, {"items", grasp}}},
                 {"neighbours", {{"type", "array"}, {"items", {{"type", "object"}}}}},
                 {"scan", {{"type", "object"}}},
                 {"crosstest", str},
                 {"times_ms", {{"type", "object"}}}}}};
  Json problem = {{"type", "object"},
                  {"required", Json::array({"type", "title", "status"})},
                  {"properties",
                   {{"type", str},
                    {"title", str},
                    {"status", integer},
                    {"detail", str},
                    {"field", {{"type", "string"}, {"nullable", true}}}}}};
  return {{"Pose", Pose()},
          {"GraspPlanRequest", request},
          {"GraspPlan", plan},
          {"Problem", problem},
          {"Model", {{"type", "object"}}},
          {"Release", {{"type", "object"}}}};
}

Json Operation(const Route& r) {
  Json op = {{"operationId", r.operation_id}, {"summary", r.summary}};
  if (!r.public_route) op["security"] = Json::array({{{"bearer", Json::array()}}});
  Json params = Json::array();
  if (r.path.find("{id}") != std::string::npos)
    params.push_back(
        {{"name", "id"}, {"in", "path"}, {"required", true}, {"schema", {{"type", "integer"}}}});
  if (r.path.find("{view}") != std::string::npos)
    params.push_back({{"name", "view"},
                      {"in", "path"},
                      {"required", true},
                      {"schema", {{"type", "integer"}, {"minimum", 0}, {"maximum", 59}}}});
  if (r.path.find("{file}") != std::string::npos)
    params.push_back({{"name", "file"},
                      {"in", "path"},
                      {"required", true},
                      {"schema", {{"type", "string"}, {"pattern", "^[A-Za-z0-9._-]+$"}}}});
  const auto query = [&params](const std::string& name, const Json& schema) {
    params.push_back({{"name", name}, {"in", "query"}, {"schema", schema}});
  };
  const auto ok = [](const std::string& type, const Json& schema) {
    return Json{{"description", "OK"}, {"content", {{type, {{"schema", schema}}}}}};
  };
  Json responses;
  if (r.operation_id == "createGraspPlan") {
    op["requestBody"] = {
        {"required", true},
        {"content",
         {{"multipart/form-data",
           {{"schema",
             {{"type", "object"},
              {"description",
               "a 'request' part (the JSON) and one part per image, named by the image's 'part'"},
              {"properties", {{"request", Ref("GraspPlanRequest")}}}}}}},
          {"application/json", {{"schema", Ref("GraspPlanRequest")}}}}}};
    responses = ProblemResponses({400, 401, 413, 415, 422, 503});
    responses["200"] = ok("application/json", Ref("GraspPlan"));
  } else if (r.operation_id == "getViewer" || r.operation_id == "getViewerFile") {
    responses = ProblemResponses({404});
    responses["200"] =
        ok(r.operation_id == "getViewer" ? "text/html" : "text/javascript", {{"type", "string"}});
  } else if (r.operation_id == "getHandLinks" || r.operation_id == "getModelMesh") {
    responses = ProblemResponses({401, 404});
    responses["200"] = ok("model/gltf-binary", {{"type", "string"}, {"format", "binary"}});
  } else if (r.operation_id == "getModelView" || r.operation_id == "getContactSheet") {
    responses = ProblemResponses({401, 404});
    responses["200"] = ok("image/png", {{"type", "string"}, {"format", "binary"}});
  } else if (r.operation_id == "getModelNeighbours") {
    query("limit", {{"type", "integer"}, {"default", 10}, {"minimum", 1}, {"maximum", 100}});
    responses = ProblemResponses({400, 401, 404});
    responses["200"] = ok("application/json", {{"type", "object"}});
  } else if (r.operation_id == "getDemoScan") {
    query("omega", {{"type", "string"}, {"enum", Json::array({"0", "pi"})}, {"default", "pi"}});
    query("seed", {{"type", "integer"}, {"default", 1}, {"minimum", 0}});
    query("noise", {{"type", "boolean"}, {"default", true}});
    responses = ProblemResponses({400, 401, 404});
    responses["200"] = ok("application/json", {{"type", "object"}});
  } else if (r.operation_id == "getModelGrasps") {
    query("include",
          {{"type", "string"},
           {"description", "comma-separated: hand (link poses), contacts (points, normals)"}});
    responses = ProblemResponses({400, 401, 404});
    responses["200"] = ok("application/json", {{"type", "object"}});
  } else if (r.operation_id == "listModels") {
    query("search", {{"type", "string"}, {"description", "name contains (any case)"}});
    params.push_back({{"name", "class"}, {"in", "query"}, {"schema", {{"type", "string"}}}});
    params.push_back(
        {{"name", "offset"}, {"in", "query"}, {"schema", {{"type", "integer"}, {"default", 0}}}});
    params.push_back({{"name", "limit"},
                      {"in", "query"},
                      {"schema", {{"type", "integer"}, {"default", 100}, {"maximum", 1000}}}});
    responses = ProblemResponses({400, 401});
    responses["200"] = ok("application/json", {{"type", "object"}});
  } else if (r.operation_id == "getMetrics") {
    responses = ProblemResponses({401});
    responses["200"] = ok("text/plain", {{"type", "string"}});
  } else {
    responses = ProblemResponses({401, 404});
    responses["200"] = ok("application/json", {{"type", "object"}});
  }
  if (r.public_route) responses.erase("401");
  if (!params.empty()) op["parameters"] = params;
  op["responses"] = responses;
  return op;
}

}  // namespace

const std::vector<Route>& Routes() {
  static const std::vector<Route> routes = {
      {"GET", "/", "getViewer", "The web viewer (a single page; no token asked)", true},
      {"GET",
       "/viewer/{file}",
       "getViewerFile",
       "The viewer's scripts and styles, three.js and its licence",
       true},
      {"GET", "/v1/health", "getHealth", "Alive", true},
      {"GET",
       "/v1/ready",
       "getReady",
       "Release loaded and models prepared (503 until then)",
       false},
      {"GET", "/v1/release", "getRelease", "The release being served", false},
      {"GET", "/v1/models", "listModels", "Models of the release (class filter, paging)", false},
      {"GET", "/v1/models/{id}", "getModel", "One model", false},
      {"GET",
       "/v1/models/{id}/grasps",
       "getModelGrasps",
       "A model's stored grasps per instance",
       false},
      {"GET",
       "/v1/models/{id}/mesh",
       "getModelMesh",
       "A model's mesh at scale 1 (metres, model frame) as binary glTF",
       false},
      {"GET", "/v1/models/{id}/views", "listModelViews", "A model's 60 view directions", false},
      {"GET", "/v1/models/{id}/views/{view}", "getModelView", "One 8-bit view (PNG)", false},
      {"GET",
       "/v1/models/{id}/contact-sheet",
       "getContactSheet",
       "A model's 60 views in one 10 x 6 sheet (PNG)",
       false},
      {"GET",
       "/v1/models/{id}/neighbours",
       "getModelNeighbours",
       "A model's stored neighbours and the cross-test matrix among them",
       false},
      {"GET",
       "/v1/models/{id}/demo-scan",
       "getDemoScan",
       "A sensor scan of the model rendered by the server, as a grasp-plan request to post",
       false},
      {"GET", "/v1/hand", "getHand", "The release's hand: links, joints, DOFs", false},
      {"GET",
       "/v1/hand/links",
       "getHandLinks",
       "The hand's link meshes as binary glTF, node i = link i in its own frame",
       false},
      {"POST",
       "/v1/grasp-plans",
       "createGraspPlan",
       "Depth images of an object in, ranked grasps out",
       false},
      {"GET", "/metrics", "getMetrics", "Prometheus metrics", false},
      {"GET", "/v1/openapi.json", "getOpenApi", "This document", false},
  };
  return routes;
}

std::string RoutePattern(const Route& route) {
  std::string p = route.path;
  for (const auto& [name, pattern] : {std::pair<std::string, std::string>{"{id}", R"((\d+))"},
                                      {"{view}", R"((\d+))"},
                                      {"{file}", R"(([A-Za-z0-9._-]+))"}})
    if (const auto at = p.find(name); at != std::string::npos) p.replace(at, name.size(), pattern);
  return p;
}

Json OpenApiDocument() {
  Json paths = Json::object();
  for (const Route& r : Routes()) {
    std::string method = r.method;
    for (char& c : method) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    paths[r.path][method] = Operation(r);
  }
  return {
      {"openapi", "3.0.3"},
      {"info",
       {{"title", "capgrasp query server"},
        {"version", CAPGRASP_VERSION},
        {"description", "Depth images of an unseen object in, aligned and ranked grasps out."}}},
      {"servers", Json::array({{{"url", "http://127.0.0.1:8080"}}})},
      {"paths", paths},
      {"components",
       {{"schemas", Schemas()},
        {"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}}}}};
}

}  // namespace capgrasp::server
