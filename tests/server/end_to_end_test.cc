// End to end over real HTTP on loopback: a small release built from generated meshes, sensor
// views of a can left out of it posted to capgrasp-serve, the neighbours' classes checked, the
// top grasps of 8 scans tested on the left-out can's true geometry; the API document against the
// routes; metrics; SIGTERM draining a request in flight.
#include <gtest/gtest.h>

#include <future>
#include <map>

#include "capgrasp/grasp/autograsp.h"
#include "capgrasp/hand/hand_model.h"
#include "capgrasp/plan/ranking.h"
#include "capgrasp/store/grasp_database.h"
#include "openapi.h"
#include "server_harness.h"

namespace capgrasp::testing {
namespace {

class EndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { db_ = new fs::path(SharedRelease()); }
  static void TearDownTestSuite() { delete db_; }
  static fs::path* db_;
};
fs::path* EndToEnd::db_ = nullptr;

TEST_F(EndToEnd, LeftOutCanGetsCanNeighboursAndGraspsThatCloseOnIt) {
  ServerProcess server(*db_);
  ASSERT_GT(server.port(), 0);
  const Eigen::Isometry3d pose = ObjectPose();
  const Mesh truth = Posed(LeftOutCan(), pose);
  // Seen from the side, a little above (a robot's view of a can standing on its base).
  const Eigen::Vector3d centre = pose.linear() * Eigen::Vector3d(1, 0.3, 0.4).normalized();
  Scan scan = RenderScan(truth, centre);
  scan.request["crosstest"] = "live";
  auto res = server.Client().Post("/v1/grasp-plans", ServerProcess::Auth(), Items(scan));
  ASSERT_TRUE(res) << "no answer";
  ASSERT_EQ(res->status, 200) << res->body;
  const Json a = Json::parse(res->body);
  EXPECT_EQ(a["outcome"], "ok");
  EXPECT_EQ(a["frame_id"], "world");
  EXPECT_EQ(a["scan"]["images_used"], 5);
  // The hub correction is off by default (a request's hub_weight turns it on).
  EXPECT_FALSE(a["hub_corrected"].get<bool>()) << res->body.substr(0, 400);
  // Neighbours: the three nearest models, each at the two scales bracketing the scan's size.
  std::map<std::string, int> classes;
  std::set<std::int64_t> models;
  for (const auto& n : a["neighbours"])
    if (models.insert(n["model_id"].get<std::int64_t>()).second) ++classes[n["class"]];
  EXPECT_EQ(models.size(), 3u);
  // Cans among the k nearest, no ball; the share of cans is reported. On these 8 primitive
  // shapes with a 60-word codebook eq. 1 alone separates cans from boxes poorly (measured: 1 can
  // of the 3 nearest, ranked first or third by the mesh tessellation), balls clearly; the
  // default geometric verification re-ranks by the scan's fit (measured: 2 cans of 3).
  EXPECT_GE(classes["can"], 2) << a["neighbours"].dump();
  EXPECT_EQ(classes["ball"], 0) << a["neighbours"].dump();
  RecordProperty("can_neighbours", classes["can"]);
  // The scan's size estimate is near the can's bounding radius (0.065 m).
  EXPECT_NEAR(a["scan"]["size_m"].get<double>(), ComputeMeshStats(truth).sphere_radius_m, 0.02);

  // The top grasps on the true geometry: static analysis of each returned pre-grasp.
  const HandModel hand = LoadHand("barrett");
  const GraspObject object(truth);
  AutoGraspOptions options;
  const GraspSimulator sim(hand, object, options);
  // How many of an answer's grasps, executed as returned, close on the can.
  auto closed_on_truth = [&](const Json& answer) {
    int n = 0;
    for (const auto& g : answer["grasps"]) {
      Eigen::VectorXd dofs(hand.num_dofs());
      for (int d = 0; d < hand.num_dofs(); ++d) dofs[d] = g["dofs"]["pre"][hand.dofs()[d].name];
      const AutoGraspResult r = sim.Run(PoseOf(g["grasp_pose"]), dofs);
      if (!r.pregrasp_collides && r.quality.state == ClosureState::kClosed) ++n;
    }
    return n;
  };
  ASSERT_GE(a["grasps"].size(), 3u);
  const int closed = closed_on_truth(a);
  for (const auto& g : a["grasps"]) {
    // The moveit_msgs/Grasp shape, with the same pose.
    const Json& m = g["moveit"];
    EXPECT_EQ(m["grasp_pose"]["header"]["frame_id"], "world");
    EXPECT_NEAR(m["grasp_pose"]["pose"]["position"]["x"].get<double>(),
                g["grasp_pose"]["position_m"][0].get<double>(),
                1e-12);
    EXPECT_EQ(m["grasp_posture"]["joint_names"].size(), hand.joints().size());
    EXPECT_TRUE(m.contains("pre_grasp_posture") && m.contains("pre_grasp_approach") &&
                m.contains("grasp_quality") && m.contains("post_grasp_retreat"));
  }
  std::cout << "end-to-end: " << classes["can"] << " of " << models.size()
            << " nearest models are cans\n"
            << "end-to-end: " << closed << " of the top " << a["grasps"].size()
            << " grasps close on the left-out can; times " << a["times_ms"].dump() << "\n";

  // The share of top grasps that close as returned (no approach), pooled over this scan and 7
  // more around the can: one scan's 5 grasps do not resolve a share near 0.4. Measured without
  // verification on releases of these 8 meshes built with grasp seeds 1-6, 8 scans each: 0 to 5
  // of 5 per scan, 12 to 23 of 40 per release (mean 0.45), the same whether ingest repaired the
  // meshes or not (the repair only reorders these meshes' vertices and faces, which the seeded
  // samplers see); with verification (the default), seed 1: 14 of 40 against 17 of 40 without
  // (more can neighbours, whose grasps executed as returned close less often on this can). The
  // floor catches a broken transfer (a wrong frame closes none), not the ranking's quality,
  // which the grasp experiment measures.
  const std::vector<Eigen::Vector3d> more = {{0, 1, 0.4},
                                             {-1, 0.3, 0.4},
                                             {0, -1, 0.4},
                                             {1, 1, 0.2},
                                             {-1, -1, 0.2},
                                             {1, -1, 0.6},
                                             {-1, 1, 0.6}};
  int pooled_closed = closed, pooled = static_cast<int>(a["grasps"].size());
  std::string per_scan = std::to_string(closed);
  for (const Eigen::Vector3d& d : more) {
    Scan other = RenderScan(truth, pose.linear() * d.normalized());
    other.request["crosstest"] = "live";
    auto r = server.Client().Post("/v1/grasp-plans", ServerProcess::Auth(), Items(other));
    ASSERT_TRUE(r) << "no answer";
    ASSERT_EQ(r->status, 200) << r->body;
    const Json answer = Json::parse(r->body);
    const int c = closed_on_truth(answer);
    pooled_closed += c;
    pooled += static_cast<int>(answer["grasps"].size());
    per_scan += ' ';
    per_scan += std::to_string(c);
  }
  const double rate = static_cast<double>(pooled_closed) / pooled;
  std::cout << "end-to-end: " << pooled_closed << " of the top " << pooled
            << " grasps of 8 scans close on the left-out can (rate " << rate << "; per scan "
            << per_scan << ")\n";
  RecordProperty("top_grasps_closed", pooled_closed);
  RecordProperty("top_grasps", pooled);
  EXPECT_GE(rate, 0.3);
}

// The default ranking reads the release's stored cross-tests (each grasp on its own model's
// nearest neighbours, approach-to-contact) instead of simulating them per query: every answered
// grasp carries its stored closed count and mean epsilon, best first by the cross-test share
// times its neighbour's inlier share (plan/ranking.h); `"ranking": "hedged"` in the hedged
// order of those keys, `"ranking": "crosstest"` by the closed count. (The scan check drops, so
// no demoted grasp follows the ranked ones.)
TEST_F(EndToEnd, DefaultRankingUsesTheStoredCrossTests) {
  const store::GraspDatabase release = store::GraspDatabase::Load(*db_);
  ASSERT_GT(release.crosstest_count(), 0);
  ServerProcess server(*db_);
  Scan scan = RenderScan(Posed(LeftOutCan(), ObjectPose()), Eigen::Vector3d(1, 0.2, 0.3));
  scan.request["scan_check"] = "drop";
  auto plan = [&](const char* ranking) {
    if (ranking) scan.request["ranking"] = ranking;
    auto res = server.Client().Post("/v1/grasp-plans", ServerProcess::Auth(), Items(scan));
    EXPECT_TRUE(res) << "no answer";
    EXPECT_EQ(res ? res->status : 0, 200) << (res ? res->body : "");
    return res ? Json::parse(res->body) : Json();
  };
  auto inlier_share = [&](const Json& answer, const Json& source) {
    for (const Json& n : answer["neighbours"])
      if (n["instance_id"] == source["instance_id"]) return n["inlier_share"].get<double>();
    ADD_FAILURE() << "no neighbour for " << source.dump();
    return 0.0;
  };
  // The answer is a prefix of the hedge over every candidate, so the hedge over the answered
  // grasps alone takes them in the answer's order.
  const Json a = plan(nullptr);
  EXPECT_EQ(a["crosstest"], "stored") << a.value("crosstest_note", "");
  ASSERT_FALSE(a["grasps"].empty());
  double previous_score = 1e30;
  for (const Json& g : a["grasps"]) {
    const Json& source = g["source"];
    const store::GraspTransfer* t =
        release.transfer(source["instance_id"].get<std::int64_t>(), source["grasp_id"].get<int>());
    ASSERT_NE(t, nullptr) << source.dump();
    EXPECT_EQ(g["crosstest"]["closed"], t->closed_on);
    EXPECT_EQ(g["crosstest"]["tested"], t->tested);
    EXPECT_EQ(t->tested, 7);  // the release's 7 other models, one instance each
    const double score = (t->closed_on + 1.0) / (t->tested + 2.0) * inlier_share(a, source);
    EXPECT_LE(score, previous_score + 1e-12) << g.dump();
    previous_score = score;
  }
  const Json hedged = plan("hedged");
  ASSERT_FALSE(hedged["grasps"].empty());
  std::vector<plan::HedgeItem> items;
  for (const Json& g : hedged["grasps"]) {
    const Json& source = g["source"];
    items.push_back({plan::RankKey{g["crosstest"]["closed"].get<int>(),
                                   g["crosstest"]["tested"].get<int>(),
                                   inlier_share(hedged, source),
                                   g["crosstest"]["mean_epsilon"].get<double>()},
                     source["model_id"].get<std::int64_t>()});
  }
  std::vector<std::size_t> in_order(items.size());
  for (std::size_t i = 0; i < in_order.size(); ++i) in_order[i] = i;
  EXPECT_EQ(plan::HedgedOrder(items, items.size()), in_order);
  const Json paper = plan("crosstest");
  ASSERT_FALSE(paper["grasps"].empty());
  int previous_closed = 1 << 30;
  for (const Json& g : paper["grasps"]) {
    EXPECT_LE(g["crosstest"]["closed"].get<int>(), previous_closed);
    previous_closed = g["crosstest"]["closed"].get<int>();
  }
}

// One request's alignments, live cross-tests and scan checks on the shared plan pool: the
// same answer as on the request's own thread (everything but the times).
TEST_F(EndToEnd, PlanPoolGivesTheSameAnswerAsOneThread) {
  Scan scan = RenderScan(Posed(LeftOutCan(), ObjectPose()), Eigen::Vector3d(1, 0.2, 0.3));
  std::vector<Json> answers;
  for (const char* threads : {"1", "2", "3"})
    for (const char* crosstest : {"stored", "live"}) {
      ServerProcess server(*db_, {"--plan-threads", threads});
      scan.request["crosstest"] = crosstest;
      scan.request["top_n"] = 7;
      auto res = server.Client().Post("/v1/grasp-plans", ServerProcess::Auth(), Items(scan));
      ASSERT_TRUE(res) << "no answer";
      ASSERT_EQ(res->status, 200) << res->body;
      Json a = Json::parse(res->body);
      a.erase("times_ms");
      ASSERT_FALSE(a["grasps"].empty()) << crosstest;
      answers.push_back(std::move(a));
    }
  for (std::size_t i = 2; i < answers.size(); ++i)
    EXPECT_EQ(answers[i], answers[i % 2])
        << "plan threads " << 1 + i / 2 << ", " << answers[i]["crosstest"];
}

TEST_F(EndToEnd, OpenApiDocumentMatchesTheServedRoutes) {
  ServerProcess server(*db_);
  auto client = server.Client();
  auto doc = client.Get("/v1/openapi.json", ServerProcess::Auth());
  ASSERT_TRUE(doc);
  ASSERT_EQ(doc->status, 200);
  const Json j = Json::parse(doc->body);
  EXPECT_EQ(j["openapi"].get<std::string>().substr(0, 2), "3.");
  auto models = client.Get("/v1/models?limit=1", ServerProcess::Auth());
  ASSERT_TRUE(models && models->status == 200);
  const std::string id =
      std::to_string(Json::parse(models->body)["models"][0]["model_id"].get<int>());
  int operations = 0;
  for (const auto& [path, methods] : j["paths"].items())
    for (const auto& [method, op] : methods.items()) {
      ++operations;
      std::string url = path;
      if (auto at = url.find("{id}"); at != std::string::npos) url.replace(at, 4, id);
      if (auto at = url.find("{view}"); at != std::string::npos) url.replace(at, 6, "0");
      if (auto at = url.find("{file}"); at != std::string::npos) url.replace(at, 6, "app.js");
      httplib::Result r =
          method == "get"
              ? client.Get(url.c_str(), ServerProcess::Auth())
              : client.Post(url.c_str(), ServerProcess::Auth(), "{}", "application/json");
      ASSERT_TRUE(r) << method << " " << url;
      // Served: a GET answers 200, the POST refuses the empty request as malformed.
      EXPECT_EQ(r->status, method == "get" ? 200 : 400) << method << " " << url << ": " << r->body;
      const auto& responses = op["responses"];
      EXPECT_TRUE(responses.contains(std::to_string(r->status))) << method << " " << url;
      // Documented as public or guarded, and served so.
      auto unauthorised = method == "get" ? client.Get(url.c_str())
                                          : client.Post(url.c_str(), "{}", "application/json");
      ASSERT_TRUE(unauthorised);
      EXPECT_EQ(unauthorised->status == 401, op.contains("security")) << url;
    }
  EXPECT_EQ(operations, static_cast<int>(server::Routes().size()));
  // Undocumented: 404; documented path, other method: 405 naming the allowed one.
  auto missing = client.Get("/v1/nothing-here", ServerProcess::Auth());
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  auto wrong = client.Delete("/v1/models", ServerProcess::Auth());
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 405);
  EXPECT_EQ(wrong->get_header_value("Allow"), "GET");
  EXPECT_EQ(Json::parse(wrong->body)["status"], 405);
  // Paging and the class filter.
  auto cans = client.Get("/v1/models?class=can&limit=2&offset=1", ServerProcess::Auth());
  ASSERT_TRUE(cans && cans->status == 200);
  const Json c = Json::parse(cans->body);
  EXPECT_EQ(c["total"], 3);
  EXPECT_EQ(c["models"].size(), 2u);
  auto bad_page = client.Get("/v1/models?limit=zero", ServerProcess::Auth());
  ASSERT_TRUE(bad_page);
  EXPECT_EQ(bad_page->status, 400);
  EXPECT_EQ(Json::parse(bad_page->body)["field"], "limit");
  auto no_model = client.Get("/v1/models/999999", ServerProcess::Auth());
  ASSERT_TRUE(no_model);
  EXPECT_EQ(no_model->status, 404);
}

TEST_F(EndToEnd, MetricsCountRequestsAndStages) {
  ServerProcess server(*db_);
  auto client = server.Client();
  const Scan scan = RenderScan(
      Posed(LeftOutCan(), ObjectPose()), Eigen::Vector3d(1, 0, 0.3), SolidAngle::k0, 320, 240);
  auto res = client.Post("/v1/grasp-plans", ServerProcess::Auth(), Items(scan));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200) << res->body;
  auto m = client.Get("/metrics", ServerProcess::Auth());
  ASSERT_TRUE(m && m->status == 200);
  EXPECT_NE(
      m->body.find("capgrasp_http_requests_total{route=\"/v1/grasp-plans\",status=\"200\"} 1"),
      std::string::npos)
      << m->body;
  EXPECT_NE(m->body.find("capgrasp_pipeline_stage_seconds_count{stage=\"align\"} 1"),
            std::string::npos);
  EXPECT_NE(m->body.find("# TYPE capgrasp_pipeline_stage_seconds histogram"), std::string::npos);
  EXPECT_NE(m->body.find("capgrasp_model_cache_resident_models 8"), std::string::npos);
}

// Live cross-tests by the dynamic analysis ("crosstest_analysis": "dynamic"): the same scan
// ranks the same candidates, each tested on the same neighbours, but the closed results carry
// the dynamic test's epsilons (taken at the contacts where the free object came to rest), so
// the grasps' mean epsilons differ from the static ranking's; with stored cross-tests the field
// is refused.
TEST_F(EndToEnd, LiveCrossTestsRunTheDynamicAnalysisWhenAsked) {
  // Some hundred dynamic tests in one request: more than the default time limit on a loaded
  // machine.
  ServerProcess server(*db_, {"--request-timeout-s", "600"});
  Scan scan = RenderScan(Posed(LeftOutCan(), ObjectPose()), Eigen::Vector3d(1, 0.3, 0.4));
  scan.request["k"] = 2;
  scan.request["top_n"] = 10;
  scan.request["crosstest"] = "live";
  auto answer = [&](const Scan& s) {
    auto res = server.Client().Post("/v1/grasp-plans", ServerProcess::Auth(), Items(s));
    EXPECT_TRUE(res) << "no answer";
    EXPECT_EQ(res->status, 200) << res->body;
    return Json::parse(res->body);
  };
  const Json statics = answer(scan);
  scan.request["crosstest_analysis"] = "dynamic";
  const Json dynamics = answer(scan);
  ASSERT_EQ(statics["candidates"], dynamics["candidates"]);
  ASSERT_FALSE(dynamics["grasps"].empty());
  std::map<std::pair<std::int64_t, int>, double> static_mean;
  int tested = 0;
  for (const auto& g : statics["grasps"])
    static_mean[{g["source"]["instance_id"], g["source"]["grasp_id"]}] =
        g["crosstest"]["mean_epsilon"];
  int differ = 0, closed = 0;
  for (const auto& g : dynamics["grasps"]) {
    tested += g["crosstest"]["tested"].get<int>();
    closed += g["crosstest"]["closed"].get<int>();
    const auto it = static_mean.find({g["source"]["instance_id"], g["source"]["grasp_id"]});
    if (it != static_mean.end() && it->second != g["crosstest"]["mean_epsilon"].get<double>())
      ++differ;
  }
  EXPECT_GT(tested, 0);
  EXPECT_GT(closed, 0);
  EXPECT_GT(differ, 0) << dynamics["grasps"].dump().substr(0, 600);
  scan.request["crosstest"] = "stored";
  auto refused = server.Client().Post("/v1/grasp-plans", ServerProcess::Auth(), Items(scan));
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 422) << refused->body;
}

TEST_F(EndToEnd, SigtermDrainsTheRequestInFlightAndExitsZero) {
  ServerProcess server(*db_);
  Scan scan = RenderScan(Posed(LeftOutCan(), ObjectPose()), Eigen::Vector3d(0, 1, 0.2));
  scan.request["crosstest"] = "live";  // a request of about a second
  auto pending = std::async(std::launch::async, [&] {
    return server.Client().Post("/v1/grasp-plans", ServerProcess::Auth(), Items(scan));
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ::kill(server.pid(), SIGTERM);
  auto res = pending.get();
  ASSERT_TRUE(res) << "the request in flight was dropped";
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(server.Wait(), 0);
}

}  // namespace
}  // namespace capgrasp::testing
