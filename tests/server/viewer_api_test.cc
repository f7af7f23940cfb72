// The viewer's routes over real HTTP against the small test release: the page and its files,
// the model mesh and hand links as GLB checked against the release's own meshes and the hand's
// kinematics, stored grasps and a plan answer with link poses and contacts checked against
// the stored grasps they come from, views and the contact sheet, neighbours and the cross-test
// matrix against the release's tables, the demo scan (deterministic, postable), and bad input:
// unknown ids and views 404 naming them, bad parameters 400 naming them.
#include <gtest/gtest.h>

#include <cstring>
#include <opencv2/imgcodecs.hpp>

#include "capgrasp/hand/hand_model.h"
#include "capgrasp/store/grasp_database.h"
#include "capgrasp/store/sqlite.h"
#include "server_harness.h"
#include "viewer_files.h"

namespace capgrasp::testing {
namespace {

Eigen::Matrix4d Matrix16(const Json& m) {
  Eigen::Matrix4d out;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out(r, c) = m.at(4 * r + c).get<double>();
  return out;
}

Eigen::Vector3d Vec(const Json& v) {
  return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

// A GLB as serve/gltf.h writes it: node i -> its positions (empty for a node without mesh)
// and indices.
struct GlbNode {
  std::string name;
  std::vector<float> positions;
  std::vector<std::uint32_t> indices;
};

std::vector<GlbNode> ParseGlb(const std::string& bytes) {
  auto u32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    std::memcpy(&v, bytes.data() + at, 4);
    return v;
  };
  EXPECT_GE(bytes.size(), 20u);
  EXPECT_EQ(u32(0), 0x46546C67u);  // "glTF"
  EXPECT_EQ(u32(4), 2u);
  EXPECT_EQ(u32(8), bytes.size());
  const std::uint32_t json_length = u32(12);
  EXPECT_EQ(u32(16), 0x4E4F534Au);
  const Json doc = Json::parse(bytes.substr(20, json_length));
  const std::size_t bin = 20 + json_length + 8;
  std::vector<GlbNode> out;
  for (const Json& node : doc.at("nodes")) {
    GlbNode n{node.at("name"), {}, {}};
    if (node.contains("mesh")) {
      const Json& prim = doc["meshes"][node["mesh"].get<int>()]["primitives"][0];
      const Json& pa = doc["accessors"][prim["attributes"]["POSITION"].get<int>()];
      const Json& pv = doc["bufferViews"][pa["bufferView"].get<int>()];
      n.positions.resize(3 * pa["count"].get<std::size_t>());
      std::memcpy(n.positions.data(),
                  bytes.data() + bin + pv["byteOffset"].get<std::size_t>(),
                  4 * n.positions.size());
      const Json& ia = doc["accessors"][prim["indices"].get<int>()];
      const Json& iv = doc["bufferViews"][ia["bufferView"].get<int>()];
      n.indices.resize(ia["count"].get<std::size_t>());
      std::memcpy(n.indices.data(),
                  bytes.data() + bin + iv["byteOffset"].get<std::size_t>(),
                  4 * n.indices.size());
    }
    out.push_back(std::move(n));
  }
  return out;
}

class ViewerApi : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    db_ = new fs::path(SharedRelease());
    server_ = new ServerProcess(*db_);
  }
  static void TearDownTestSuite() {
    delete server_;
    delete db_;
  }
  static httplib::Result Get(const std::string& path) {
    return server_->Client().Get(path.c_str(), ServerProcess::Auth());
  }
  static Json GetJson(const std::string& path) {
    auto r = Get(path);
    EXPECT_TRUE(r) << path;
    if (!r) return {};
    EXPECT_EQ(r->status, 200) << path << ": " << r->body;
    return Json::parse(r->body);
  }
  // Status and the problem document's field and detail.
  static void ExpectProblem(const std::string& path,
                            int status,
                            const std::string& field,
                            const std::string& detail_part) {
    auto r = Get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, status) << path << ": " << r->body;
    const Json p = Json::parse(r->body, nullptr, false);
    ASSERT_TRUE(p.is_object()) << r->body;
    EXPECT_EQ(p.value("field", ""), field) << path;
    EXPECT_NE(p.value("detail", "").find(detail_part), std::string::npos)
        << path << ": " << p.dump();
  }
  static fs::path* db_;
  static ServerProcess* server_;
};
fs::path* ViewerApi::db_ = nullptr;
ServerProcess* ViewerApi::server_ = nullptr;

TEST_F(ViewerApi, ThePageAndItsFilesAreServedWithoutTheToken) {
  auto client = server_->Client();
  auto page = client.Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_EQ(page->get_header_value("Content-Type").rfind("text/html", 0), 0u);
  EXPECT_NE(page->body.find(R"("three": "/viewer/three.module.js")"), std::string::npos);
  for (const std::string file : {"app.js", "api.js", "scene.js", "style.css"}) {
    auto r = client.Get(("/viewer/" + file).c_str());
    ASSERT_TRUE(r) << file;
    EXPECT_EQ(r->status, 200) << file;
    // Byte for byte the source file (the embedding round-trips).
    std::ifstream source(fs::path(CAPGRASP_SOURCE_DIR) / "server" / "viewer" / file,
                         std::ios::binary);
    const std::string bytes{std::istreambuf_iterator<char>(source), {}};
    EXPECT_FALSE(bytes.empty()) << file;
    EXPECT_TRUE(r->body == bytes) << file << ": " << r->body.size() << " bytes served, "
                                  << bytes.size() << " in the source";
  }
  auto missing = client.Get("/viewer/nothing.js");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_NE(missing->body.find("no viewer file 'nothing.js'"), std::string::npos) << missing->body;
  auto climbing = client.Get("/viewer/..%2Fmain.cc");
  ASSERT_TRUE(climbing);
  EXPECT_EQ(climbing->status, 404);
  // The API behind it still asks for the token.
  auto release = client.Get("/v1/hand");
  ASSERT_TRUE(release);
  EXPECT_EQ(release->status, 401);
  if (!server::ViewerHasThree())
    GTEST_SKIP() << "three.js is not installed in server/viewer/node_modules (make deps)";
  auto three = client.Get("/viewer/three.module.js");
  ASSERT_TRUE(three);
  EXPECT_EQ(three->status, 200);
  EXPECT_NE(three->body.find("three.core.js"), std::string::npos);
  auto licence = client.Get("/viewer/three-LICENSE.txt");
  ASSERT_TRUE(licence);
  EXPECT_NE(licence->body.find("The MIT License"), std::string::npos);
}

TEST_F(ViewerApi, ModelMeshIsTheStoredMeshAsGlb) {
  const store::GraspDatabase db = store::GraspDatabase::Load(*db_);
  const store::ModelRecord& model = db.models().at(3);
  auto r = Get("/v1/models/" + std::to_string(model.model_id) + "/mesh");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "model/gltf-binary");
  const auto nodes = ParseGlb(r->body);
  ASSERT_EQ(nodes.size(), 1u);
  EXPECT_EQ(nodes[0].name, model.name);
  const Mesh& mesh = db.mesh(model.model_id);
  ASSERT_EQ(nodes[0].positions.size(), 3 * mesh.num_vertices());
  ASSERT_EQ(nodes[0].indices.size(), 3 * mesh.num_triangles());
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v)
    for (int k = 0; k < 3; ++k) ASSERT_EQ(nodes[0].positions[3 * v + k], mesh.vertices[v][k]);
  for (std::size_t t = 0; t < mesh.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k)
      ASSERT_EQ(nodes[0].indices[3 * t + k], static_cast<std::uint32_t>(mesh.triangles[t][k]));
  ExpectProblem("/v1/models/999999/mesh", 404, "id", "no model 999999 in the release");
  ExpectProblem("/v1/models/99999999999999999999/mesh", 404, "id", "no model 9999");
}

TEST_F(ViewerApi, HandLinksAndDescriptionFollowTheHandModel) {
  const HandModel hand = HandModel::Load(fs::path(CAPGRASP_SOURCE_DIR) / "hands" / "barrett.json");
  const Json j = GetJson("/v1/hand");
  EXPECT_EQ(j["name"], hand.name());
  ASSERT_EQ(j["links"].size(), hand.links().size());
  ASSERT_EQ(j["joints"].size(), hand.joints().size());
  EXPECT_EQ(j["dofs"].size(), static_cast<std::size_t>(hand.num_dofs()));
  auto r = Get("/v1/hand/links");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const auto nodes = ParseGlb(r->body);
  ASSERT_EQ(nodes.size(), hand.links().size());
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    EXPECT_EQ(nodes[i].name, hand.links()[i].name);
    EXPECT_EQ(nodes[i].positions.empty(), hand.links()[i].collision.empty()) << i;
  }
}

TEST_F(ViewerApi, StoredGraspsCarryLinkPosesAndContacts) {
  const store::GraspDatabase db = store::GraspDatabase::Load(*db_);
  const HandModel hand = HandModel::Load(fs::path(CAPGRASP_SOURCE_DIR) / "hands" / "barrett.json");
  const std::int64_t id = db.models().front().model_id;
  const Json j = GetJson("/v1/models/" + std::to_string(id) + "/grasps?include=hand,contacts");
  ASSERT_FALSE(j["grasps"].empty());
  for (const Json& g : j["grasps"]) {
    const store::StoredGrasp& stored =
        db.grasps(g["instance_id"].get<std::int64_t>()).at(g["grasp_id"].get<int>());
    const auto poses = hand.ForwardKinematics(stored.grasp.result.final_dofs);
    ASSERT_EQ(g["hand"]["final"].size(), hand.links().size());
    // The palm link is the palm frame; every link at the stored palm pose and final joints.
    for (std::size_t l = 0; l < poses.size(); ++l)
      EXPECT_LT(
          (Matrix16(g["hand"]["final"][l]) -
           (stored.grasp.palm_pose * hand.LinkPosesFromJoints(stored.grasp.result.final_joints)[l])
               .matrix())
              .norm(),
          1e-9);
    EXPECT_LT(
        (PoseOf(g["palm_pose"]).matrix() - Matrix16(g["hand"]["final"][hand.palm_link()])).norm(),
        1e-9);
    ASSERT_EQ(g["contact_points"].size(), stored.grasp.result.contacts.size());
    for (std::size_t c = 0; c < stored.grasp.result.contacts.size(); ++c)
      EXPECT_LT((Vec(g["contact_points"][c]["position_m"]) -
                 stored.grasp.result.contacts[c].contact.point)
                    .norm(),
                1e-12);
  }
  ExpectProblem(
      "/v1/models/" + std::to_string(id) + "/grasps?include=hand,wrist", 400, "include", "'wrist'");
}

TEST_F(ViewerApi, PlanAnswerIncludesScanPointsLinkPosesAndContactsInTheWorld) {
  Scan scan = RenderScan(Posed(LeftOutCan(), ObjectPose()), Eigen::Vector3d(1, 0.3, 0.4));
  scan.request["include"] = {"scan_points", "hand", "contacts"};
  auto res = server_->Client().Post("/v1/grasp-plans", ServerProcess::Auth(), Items(scan));
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const Json a = Json::parse(res->body);
  ASSERT_FALSE(a["grasps"].empty());
  const auto& points = a["scan"]["points_m"];
  EXPECT_EQ(points.size() % 3, 0u);
  // Every point of the scan when there are at most the 20,000 kept.
  const auto all = a["scan"]["points"].get<std::size_t>();
  if (all <= 20000) {
    EXPECT_EQ(points.size() / 3, all);
  }
  EXPECT_GT(points.size(), 300u);
  // Every scan point within the left-out can's bounding sphere (it is all the scan sees).
  const Eigen::Vector3d centre = ObjectPose().translation();
  for (std::size_t i = 0; i < points.size(); i += 3)
    ASSERT_LT(
        (Eigen::Vector3d(
             points[i].get<double>(), points[i + 1].get<double>(), points[i + 2].get<double>()) -
         centre)
            .norm(),
        0.08);
  const store::GraspDatabase db = store::GraspDatabase::Load(*db_);
  const HandModel hand = HandModel::Load(fs::path(CAPGRASP_SOURCE_DIR) / "hands" / "barrett.json");
  for (const Json& g : a["grasps"]) {
    EXPECT_LT(
        (Matrix16(g["hand"]["final"][hand.palm_link()]) - PoseOf(g["grasp_pose"]).matrix()).norm(),
        1e-9);
    EXPECT_LT(
        (Matrix16(g["hand"]["pre"][hand.palm_link()]) - PoseOf(g["pregrasp_pose"]).matrix()).norm(),
        1e-9);
    // The contacts are the stored grasp's, carried by its neighbour's alignment.
    Eigen::Isometry3d alignment = Eigen::Isometry3d::Identity();
    for (const Json& n : a["neighbours"])
      if (n["instance_id"] == g["source"]["instance_id"]) alignment = PoseOf(n["alignment"]);
    const store::StoredGrasp& stored = db.grasps(g["source"]["instance_id"].get<std::int64_t>())
                                           .at(g["source"]["grasp_id"].get<int>());
    ASSERT_EQ(g["contacts"].size(), stored.grasp.result.contacts.size());
    for (std::size_t c = 0; c < stored.grasp.result.contacts.size(); ++c) {
      const auto& contact = stored.grasp.result.contacts[c].contact;
      EXPECT_LT((Vec(g["contacts"][c]["position_m"]) - alignment * contact.point).norm(), 1e-6);
      EXPECT_LT((Vec(g["contacts"][c]["normal"]) - alignment.linear() * contact.normal.normalized())
                    .norm(),
                1e-6);
    }
  }
  scan.request["include"] = {"scan_points", "meshes"};
  auto bad = server_->Client().Post("/v1/grasp-plans", ServerProcess::Auth(), Items(scan));
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 422);
  EXPECT_EQ(Json::parse(bad->body)["field"], "include[1]");
}

TEST_F(ViewerApi, ViewsAndContactSheetAreTheStoredViews) {
  const std::int64_t id = store::GraspDatabase::Load(*db_).models().at(1).model_id;
  const std::string base = "/v1/models/" + std::to_string(id);
  const Json views = GetJson(base + "/views");
  ASSERT_EQ(views["views"].size(), 60u);
  auto v0 = Get(base + "/views/0");
  ASSERT_TRUE(v0 && v0->status == 200);
  EXPECT_EQ(v0->get_header_value("Content-Type"), "image/png");
  const cv::Mat view = cv::imdecode(std::vector<unsigned char>(v0->body.begin(), v0->body.end()),
                                    cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(view.empty());
  EXPECT_EQ(view.type(), CV_8UC1);
  EXPECT_GT(cv::countNonZero(view), 100);
  auto sheet = Get(base + "/contact-sheet");
  ASSERT_TRUE(sheet && sheet->status == 200);
  const cv::Mat s = cv::imdecode(std::vector<unsigned char>(sheet->body.begin(), sheet->body.end()),
                                 cv::IMREAD_UNCHANGED);
  // 10 x 6 tiles with 2-pixel gaps and 14-pixel label strips (ContactSheetOptions' defaults).
  EXPECT_EQ(s.cols, 10 * view.cols + 11 * 2);
  EXPECT_EQ(s.rows, 6 * (view.rows + 14) + 7 * 2);
  ExpectProblem(base + "/views/60", 404, "id", "no view 60 of model " + std::to_string(id));
  ExpectProblem("/v1/models/424242/contact-sheet", 404, "id", "no model 424242");
}

TEST_F(ViewerApi, NeighboursAndTheCrossTestMatrixAreTheStoredRows) {
  const store::GraspDatabase release = store::GraspDatabase::Load(*db_);
  const std::int64_t id = release.models().at(0).model_id;
  const Json j = GetJson("/v1/models/" + std::to_string(id) + "/neighbours?limit=4");
  ASSERT_EQ(j["neighbours"].size(), 4u);
  const auto& m = j["matrix"];
  ASSERT_EQ(m["models"].size(), 5u);
  EXPECT_EQ(m["models"][0], id);
  store::Database db(*db_, store::Database::Mode::kReadOnly);
  for (std::size_t r = 0; r < 5; ++r) {
    const std::int64_t source = m["models"][r];
    EXPECT_EQ(m["tested"][r][r], 0) << "a model is not its own neighbour";
    for (std::size_t c = 0; c < 5; ++c) {
      auto st = db.Prepare(
          "SELECT count(*), coalesce(sum(c.state = 3), 0) FROM crosstests c "
          "JOIN model_instances s ON s.instance_id = c.instance_id "
          "JOIN model_instances t ON t.instance_id = c.target_instance_id "
          "WHERE s.model_id = ? AND t.model_id = ?");
      st.Bind(1, source).Bind(2, m["models"][c].get<std::int64_t>());
      ASSERT_TRUE(st.Step());
      EXPECT_EQ(m["tested"][r][c], st.Int(0)) << r << "," << c;
      EXPECT_EQ(m["closed"][r][c], st.Int(1)) << r << "," << c;
    }
  }
  // Row 0 holds tests: the release's crosstests stage ran on its nearest neighbours.
  int tested = 0;
  for (const auto& t : m["tested"][0]) tested += t.get<int>();
  EXPECT_GT(tested, 0);
  ExpectProblem("/v1/models/" + std::to_string(id) + "/neighbours?limit=0", 400, "limit", "1..100");
  ExpectProblem("/v1/models/77777/neighbours", 404, "id", "no model 77777");
}

TEST_F(ViewerApi, DemoScanIsDeterministicAndPlansWhenPosted) {
  const std::int64_t id = store::GraspDatabase::Load(*db_).models().at(4).model_id;
  const std::string base = "/v1/models/" + std::to_string(id) + "/demo-scan";
  const Json one = GetJson(base + "?omega=0&seed=3");
  ASSERT_EQ(one["request"]["images"].size(), 1u);
  EXPECT_EQ(GetJson(base + "?omega=0&seed=3"), one);
  EXPECT_NE(GetJson(base + "?omega=0&seed=4")["request"], one["request"]);
  const Json ring = GetJson(base);
  ASSERT_EQ(ring["request"]["images"].size(), 5u);
  EXPECT_EQ(ring["omega"], "pi");
  auto res = server_->Client().Post(
      "/v1/grasp-plans", ServerProcess::Auth(), ring["request"].dump(), "application/json");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body.substr(0, 400);
  const Json a = Json::parse(res->body);
  EXPECT_EQ(a["scan"]["images_used"], 5);
  EXPECT_FALSE(a["grasps"].empty());
  EXPECT_TRUE(a["scan"].contains("points_m"));
  ExpectProblem(base + "?omega=2pi", 400, "omega", "'2pi'");
  ExpectProblem(base + "?seed=-1", 400, "seed", "expected an integer");
  ExpectProblem(base + "?noise=maybe", 400, "noise", "'maybe'");
  ExpectProblem("/v1/models/31337/demo-scan", 404, "id", "no model 31337");
}

}  // namespace
}  // namespace capgrasp::testing
