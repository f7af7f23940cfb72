// The bad-request suite over real HTTP: each kind of bad input gets its 4xx and an RFC 9457
// problem document naming the field; 1,000 seeded random byte mutations of a valid request
// each get a 4xx problem (or a 200 when the mutation left a valid request), never a 5xx or a
// dropped connection; the server answers a valid request afterwards.
#include <gtest/gtest.h>

#include <random>

#include "capgrasp/serve/request.h"
#include "server_harness.h"

namespace capgrasp::testing {
namespace {

class BadRequests : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const fs::path db = SharedRelease();
    server_ = new ServerProcess(
        db, {"--max-body-mib", "2", "--max-images", "6", "--max-image-size", "1024x1024"});
    // One view of the left-out can, small, so that a request runs in tens of milliseconds.
    scan_ = new Scan(RenderScan(
        Posed(LeftOutCan(), ObjectPose()), Eigen::Vector3d(1, 0.2, 0.3), SolidAngle::k0, 160, 120));
    scan_->request["k"] = 1;
    scan_->request["top_n"] = 2;
  }
  static void TearDownTestSuite() {
    delete server_;
    delete scan_;
  }
  // Posts a multipart body; returns (status, parsed body).
  static std::pair<int, Json> Post(const httplib::MultipartFormDataItems& items,
                                   const httplib::Headers& headers = ServerProcess::Auth()) {
    auto res = server_->Client().Post("/v1/grasp-plans", headers, items);
    if (!res) return {-1, Json()};
    return {res->status, Json::parse(res->body, nullptr, false)};
  }
  static void ExpectProblem(const std::pair<int, Json>& answer,
                            int status,
                            const std::string& field,
                            const std::string& what) {
    EXPECT_EQ(answer.first, status) << what << ": " << answer.second.dump();
    const Json& j = answer.second;
    ASSERT_TRUE(j.is_object()) << what;
    EXPECT_EQ(j["status"], status) << what;
    EXPECT_TRUE(j["type"].is_string() && j["title"].is_string() && j["detail"].is_string()) << what;
    if (!field.empty()) {
      EXPECT_EQ(j["field"], field) << what << ": " << j.dump();
    }
  }
  static httplib::MultipartFormDataItems With(const Json& request,
                                              const std::vector<std::string>& pngs) {
    httplib::MultipartFormDataItems items = {{"request", request.dump(), "", "application/json"}};
    for (std::size_t i = 0; i < pngs.size(); ++i)
      items.push_back({"depth" + std::to_string(i), pngs[i], "d.png", "image/png"});
    return items;
  }
  static ServerProcess* server_;
  static Scan* scan_;
};
ServerProcess* BadRequests::server_ = nullptr;
Scan* BadRequests::scan_ = nullptr;

TEST_F(BadRequests, EachKindGetsItsStatusAndField) {
  const Json valid = scan_->request;
  const std::vector<std::string>& pngs = scan_->pngs;
  ASSERT_EQ(Post(With(valid, pngs)).first, 200);

  ExpectProblem(Post({{"request", "{\"images\": [", "", "application/json"}}),
                400,
                "request",
                "malformed JSON");
  {
    // A byte that is not UTF-8 inside a string: the parser's message quotes it, and the answer
    // must still be a problem document (it was a 500 when serialising that message threw).
    std::string text = valid.dump();
    const std::size_t at = text.find("\"images\"");
    ASSERT_NE(at, std::string::npos);
    text.insert(at + 2, "\xff");
    ExpectProblem(Post({{"request", text, "", "application/json"}}, ServerProcess::Auth()),
                  400,
                  "request",
                  "invalid UTF-8");
  }
  {
    std::vector<unsigned char> eight;
    cv::imencode(".png", cv::Mat(120, 160, CV_8UC1, cv::Scalar(100)), eight);
    ExpectProblem(Post(With(valid, {std::string(eight.begin(), eight.end())})),
                  400,
                  "images[0].part",
                  "8-bit PNG");
  }
  ExpectProblem(Post(With(valid, {pngs[0].substr(0, pngs[0].size() - 20)})),
                400,
                "images[0].part",
                "truncated PNG");
  Json j = valid;
  j["images"][0].erase("camera_info");
  ExpectProblem(Post(With(j, pngs)), 400, "images[0].camera_info", "missing intrinsics");
  j = valid;
  j["images"][0]["camera_info"]["K"][0] = nullptr;  // what a serialiser writes for NaN
  ExpectProblem(Post(With(j, pngs)), 400, "images[0].camera_info.K[0]", "non-finite intrinsics");
  j = valid;
  j["images"][0]["camera_info"]["K"][0] = 0.0;
  ExpectProblem(Post(With(j, pngs)), 422, "images[0].camera_info.K", "zero focal length");
  j = valid;
  j["images"][0]["camera_to_world"]["matrix"][0] = 1.5;
  ExpectProblem(Post(With(j, pngs)), 422, "images[0].camera_to_world.matrix", "non-rigid pose");
  j = valid;
  j["workspace"] = {{"min_m", {5, 5, 5}}, {"max_m", {6, 6, 6}}};
  ExpectProblem(Post(With(j, pngs)), 422, "images", "empty segmentation (workspace)");
  j = valid;
  j["images"][0]["box"] = {{"x", 0}, {"y", 0}, {"width", 3}, {"height", 3}};
  ExpectProblem(Post(With(j, pngs)), 422, "images", "empty segmentation (box)");
  j = valid;
  j["hub_weight"] = 0.1;  // the shared release ran its priors stage
  {
    const auto answer = Post(With(j, pngs));
    EXPECT_EQ(answer.first, 200) << answer.second.dump();
    EXPECT_TRUE(answer.second["hub_corrected"].get<bool>()) << answer.second.dump();
  }
  j = valid;
  j["hub_weight"] = -1;
  ExpectProblem(Post(With(j, pngs)), 422, "hub_weight", "a negative hub weight");
  j = valid;
  j["hub_weight"] = "strong";
  ExpectProblem(Post(With(j, pngs)), 400, "hub_weight", "a hub weight that is no number");
  j = valid;
  j["verify"] = false;
  j["hub_weight"] = 0.5;
  ExpectProblem(Post(With(j, pngs)), 422, "hub_weight", "a hub weight without verification");
  j = valid;
  j["exclude_model_id"] = 1 << 30;
  ExpectProblem(Post(With(j, pngs)), 422, "exclude_model_id", "a model the release lacks");
  j = valid;
  for (int i = 0; i < 6; ++i) j["images"].push_back(valid["images"][0]);
  for (auto& image : j["images"]) image["part"] = "depth0";
  ExpectProblem(Post(With(j, pngs)), 413, "images", "too many images");
  {
    cv::Mat big(1100, 1100, CV_16UC1, cv::Scalar(0));
    std::vector<unsigned char> bytes;
    cv::imencode(".png", big, bytes);
    j = valid;
    j["images"][0]["camera_info"]["width"] = 1100;
    j["images"][0]["camera_info"]["height"] = 1100;
    ExpectProblem(Post(With(j, {std::string(bytes.begin(), bytes.end())})),
                  413,
                  "images[0].part",
                  "image too large");
  }
  ExpectProblem(Post({{"request", valid.dump(), "", "application/json"},
                      {"depth0", std::string(3 << 20, 'x'), "d.png", "image/png"}}),
                413,
                "",
                "body too large");
  j = valid;
  j["images"][0]["part"] = "nope";
  ExpectProblem(Post(With(j, pngs)), 400, "images[0].part", "missing part");
  ExpectProblem(Post(With(valid, pngs), {}), 401, "Authorization", "no token");
  ExpectProblem(Post(With(valid, pngs), {{"Authorization", "Bearer wrong"}}),
                401,
                "Authorization",
                "wrong token");
  {
    auto r = server_->Client().Post("/v1/grasp-plans", ServerProcess::Auth(), "x", "text/plain");
    ASSERT_TRUE(r);
    ExpectProblem(
        {r->status, Json::parse(r->body, nullptr, false)}, 415, "Content-Type", "text body");
    r = server_->Client().Post(
        "/v1/grasp-plans", ServerProcess::Auth(), "{\"images\": 5}", "application/json");
    ASSERT_TRUE(r);
    ExpectProblem({r->status, Json::parse(r->body, nullptr, false)}, 400, "images", "JSON body");
    httplib::Headers gz = ServerProcess::Auth();
    gz.emplace("Content-Encoding", "gzip");
    r = server_->Client().Post("/v1/grasp-plans", gz, "xx", "application/json");
    ASSERT_TRUE(r);
    ExpectProblem(
        {r->status, Json::parse(r->body, nullptr, false)}, 415, "Content-Encoding", "gzip");
  }
  // The JSON body form works too (base64 image).
  j = valid;
  j["images"][0].erase("part");
  j["images"][0]["data"] = serve::EncodeBase64(pngs[0]);
  auto r = server_->Client().Post(
      "/v1/grasp-plans", ServerProcess::Auth(), j.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  auto health = server_->Client().Get("/v1/health");  // no token needed
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
}

TEST_F(BadRequests, ThousandRandomByteMutationsGetProblemsNeverAFailure) {
  // One valid multipart body, raw, with a fixed boundary; mutations: 1-8 bytes replaced,
  // inserted or deleted, half of them inside the request JSON.
  const std::string boundary = "capgrasp-test-boundary-93c1";
  const std::string json = scan_->request.dump();
  std::string body = "--" + boundary +
                     "\r\nContent-Disposition: form-data; name=\"request\"\r\n"
                     "Content-Type: application/json\r\n\r\n";
  const std::size_t json_at = body.size();
  body += json + "\r\n--" + boundary +
          "\r\nContent-Disposition: form-data; name=\"depth0\"; "
          "filename=\"d.png\"\r\nContent-Type: image/png\r\n\r\n" +
          scan_->pngs[0] + "\r\n--" + boundary + "--\r\n";
  const std::string type = "multipart/form-data; boundary=" + boundary;
  auto client = server_->Client();
  auto first = client.Post("/v1/grasp-plans", ServerProcess::Auth(), body, type.c_str());
  ASSERT_TRUE(first);
  ASSERT_EQ(first->status, 200) << first->body;

  std::mt19937_64 rng(20261217);
  std::map<int, int> statuses;
  for (int i = 0; i < 1000; ++i) {
    std::string m = body;
    const int edits = 1 + static_cast<int>(rng() % 8);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = (i % 2 == 0) ? json_at + rng() % json.size() : rng() % m.size();
      const int kind = static_cast<int>(rng() % 3);
      if (kind == 0)
        m[at] = static_cast<char>(rng() & 0xFF);
      else if (kind == 1)
        m.insert(m.begin() + static_cast<std::ptrdiff_t>(at), static_cast<char>(rng() & 0xFF));
      else
        m.erase(at, 1);
    }
    auto r = client.Post("/v1/grasp-plans", ServerProcess::Auth(), m, type.c_str());
    ASSERT_TRUE(r) << "mutation " << i << ": no answer (" << httplib::to_string(r.error()) << ")";
    ++statuses[r->status];
    ASSERT_TRUE(r->status == 200 || r->status == 400 || r->status == 413 || r->status == 422)
        << "mutation " << i << ": " << r->status << " " << r->body;
    if (r->status != 200) {
      const Json p = Json::parse(r->body, nullptr, false);
      ASSERT_TRUE(p.is_object() && p["status"] == r->status && p.contains("type") &&
                  p.contains("title"))
          << "mutation " << i << ": " << r->body;
    }
  }
  std::string summary;
  for (const auto& [s, n] : statuses) {
    summary += ' ';
    summary += std::to_string(s);
    summary += ": ";
    summary += std::to_string(n);
  }
  std::cout << "1000 mutations:" << summary << "\n";
  EXPECT_GE(statuses[400] + statuses[422], 800);  // nearly all of them are bad requests
  EXPECT_TRUE(server_->Alive());
  auto after = client.Post("/v1/grasp-plans", ServerProcess::Auth(), body, type.c_str());
  ASSERT_TRUE(after);
  EXPECT_EQ(after->status, 200);
}

}  // namespace
}  // namespace capgrasp::testing
