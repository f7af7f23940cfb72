// capgrasp-eval grasping and grasping-report end to end on the shared small release (3 cans,
// 3 boxes, 2 balls): with its own model kept searchable, its own database cap finds the model
// itself and the grasps close on it; left out, the model never appears among its neighbours; a
// dynamic re-test of the JSON reproduces its figures; bad flags are refused naming them.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "release_fixture.h"
#include "test_support.h"

namespace capgrasp::testing {
namespace {

using Json = nlohmann::json;

fs::path Tool() { return BinaryDir() / "eval" / "capgrasp-eval"; }

Json ReadJson(const fs::path& p) {
  std::ifstream in(p);
  return Json::parse(in);
}

const Json* Record(const Json& out, const std::string& variant, const std::string& analysis) {
  for (const Json& r : out["records"])
    if (r["variant"] == variant && r["analysis"] == analysis) return &r;
  return nullptr;
}

class GraspingTool : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { db_ = new fs::path(SharedRelease()); }
  static void TearDownTestSuite() {
    delete db_;
    db_ = nullptr;
  }
  void SetUp() override {
    if (!fs::exists(Tool())) GTEST_SKIP() << "capgrasp-eval not built at " << Tool();
  }
  static fs::path* db_;
};
fs::path* GraspingTool::db_ = nullptr;

TEST_F(GraspingTool, OwnModelKeptIsFoundAndGraspedLeftOutNeverAppears) {
  const fs::path dir = ScratchDir("grasping_tool");
  std::string log;
  const std::string common = Tool().string() + " grasping --db " + db_->string() +
                             " --view-sets 1 --ablation-view-sets 1 --ablations "
                             "crosstest,own-epsilon,random,exact --jobs 2 --quiet";
  ASSERT_EQ(RunCommand(common + " --keep-own-model --json " + (dir / "kept.json").string() +
                           " --plot " + (dir / "kept.png").string(),
                       &log),
            0)
      << log;
  const Json kept = ReadJson(dir / "kept.json");
  ASSERT_EQ(kept["queries"].size(), 8u);
  // The exact variant searches with the model's own stored cap: with the model kept, it is
  // among its nearest (distance 0; the two balls tie, their caps are the same) whatever the
  // scan looks like.
  for (const Json& q : kept["queries"]) {
    bool self = false;
    for (const Json& n : q["runs"]["exact"]["neighbours"]) self |= n["model_id"] == q["model_id"];
    EXPECT_TRUE(self) << q["name"];
  }
  const std::string main_variant = kept["main_variant"].get<std::string>();
  EXPECT_NE(main_variant.find("(default)"), std::string::npos) << main_variant;
  const Json* kept_static = Record(kept, main_variant, "static");
  ASSERT_NE(kept_static, nullptr);
  // Its own grasps, carried by the alignment onto the same geometry, close on it.
  EXPECT_GE((*kept_static)["within_first"][4].get<double>(), 0.75) << kept_static->dump();

  ASSERT_EQ(RunCommand(common + " --json " + (dir / "out.json").string() + " --plot " +
                           (dir / "out.png").string(),
                       &log),
            0)
      << log;
  const Json out = ReadJson(dir / "out.json");
  EXPECT_EQ(out["sensor_model"], "structured-light");  // the scans' sensor, recorded
  ASSERT_EQ(out["queries"].size(), 8u);
  for (const Json& q : out["queries"])
    for (const char* run : {"main", "exact"}) {
      ASSERT_TRUE(q["runs"].contains(run)) << q["name"] << " " << run;
      // 3 x 2 scales; 5 x 2 when none of the 3 fitted (never with the exact cap's neighbours);
      // then the scan's hull (model_id -1), planned in every run for the variants to choose.
      const bool extended = q["runs"][run]["neighbours_extended"].get<bool>();
      std::size_t stored = 0, hulls = 0;
      for (const Json& n : q["runs"][run]["neighbours"]) (n["model_id"] == -1 ? hulls : stored)++;
      EXPECT_EQ(stored, extended ? 10u : 6u) << q["name"] << " " << run;
      EXPECT_EQ(hulls, 1u) << q["name"] << " " << run;
      EXPECT_EQ(q["runs"][run]["neighbours"].back()["name"].get<std::string>(), "scan hull");
      EXPECT_GT(q["runs"][run]["scan_grasps"].get<int>(), 0) << q["name"] << " " << run;
      if (std::string(run) == "exact") {
        EXPECT_FALSE(extended) << q["name"];
      }
      for (const Json& n : q["runs"][run]["neighbours"])
        EXPECT_NE(n["model_id"], q["model_id"]) << q["name"] << " found itself in " << run;
    }
  for (const char* analysis : {"static", "dynamic", "static-direct"}) {
    const Json* r = Record(out, main_variant, analysis);
    ASSERT_NE(r, nullptr) << analysis;
    EXPECT_EQ((*r)["queries"].get<int>(), 8) << analysis;
    double last = 0;
    for (const Json& v : (*r)["within_first"]) {  // a share, never falling with n
      EXPECT_GE(v.get<double>(), last - 1e-12);
      EXPECT_LE(v.get<double>(), 1.0);
      last = v.get<double>();
    }
  }
  ASSERT_NE(Record(out, "cross-test", "static"), nullptr);        // the paper's ranking
  EXPECT_EQ(Record(out, "cross-test x fit", "static"), nullptr);  // "fit" not asked for
  EXPECT_EQ(Record(out, "cross-test", "dynamic"), nullptr);
  ASSERT_NE(Record(out, "random", "static"), nullptr);
  EXPECT_EQ(Record(out, "random", "dynamic"), nullptr);  // dynamic for the main variant only
  const cv::Mat png = cv::imread((dir / "out.png").string());
  ASSERT_FALSE(png.empty());

  // --names: only the named model's queries.
  const std::string first = out["queries"][0]["name"];
  ASSERT_EQ(RunCommand(Tool().string() + " grasping --db " + db_->string() + " --names " + first +
                           " --view-sets 1 --ablations none --dynamic none --quiet --json " +
                           (dir / "one.json").string() + " --plot " + (dir / "one.png").string(),
                       &log),
            0)
      << log;
  const Json one = ReadJson(dir / "one.json");
  ASSERT_EQ(one["queries"].size(), 1u);
  EXPECT_EQ(one["queries"][0]["name"], first);
  EXPECT_EQ(one["models"], 1);
  // The same scan gives the same neighbours and the same candidates for the main variant.
  EXPECT_EQ(one["queries"][0]["runs"]["main"]["neighbours"],
            out["queries"][0]["runs"]["main"]["neighbours"]);
  EXPECT_EQ(one["queries"][0]["chosen"][main_variant], out["queries"][0]["chosen"][main_variant]);

  // The dynamic re-test of the same candidates gives the same records.
  ASSERT_EQ(
      RunCommand(Tool().string() + " grasping --db " + db_->string() + " --retest-dynamic " +
                     (dir / "out.json").string() + " --json " + (dir / "retest.json").string() +
                     " --plot " + (dir / "retest.png").string() + " --quiet",
                 &log),
      0)
      << log;
  EXPECT_EQ(ReadJson(dir / "retest.json")["records"], out["records"]);

  // The report: the paper's figures beside the run's.
  ASSERT_EQ(
      RunCommand(Tool().string() + " grasping-report --inputs " + (dir / "out.json").string() +
                     " --labels small --plots small.png --markdown " + (dir / "report.md").string(),
                 &log),
      0)
      << log;
  std::ifstream md(dir / "report.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("| paper (CGDB, 1,814 models) | static |  | 0.770 |"), std::string::npos)
      << text;
  EXPECT_NE(text.find("| small | static |"), std::string::npos) << text;
  EXPECT_NE(text.find("(small.png)"), std::string::npos) << text;
  EXPECT_FALSE(cv::imread((dir / "small.png").string()).empty());
}

TEST_F(GraspingTool, RefusesBadFlagsNamingThem) {
  std::string log;
  EXPECT_EQ(RunCommand(Tool().string() + " grasping --db /nonexistent/r.db --json /tmp/x.json "
                                         "--plot /tmp/x.png",
                       &log),
            2);
  EXPECT_NE(log.find("/nonexistent/r.db"), std::string::npos) << log;
  EXPECT_EQ(RunCommand(Tool().string() + " grasping --db " + db_->string() +
                           " --json /tmp/x.json --plot /tmp/x.png --ablations bogus",
                       &log),
            2);
  EXPECT_NE(log.find("bogus"), std::string::npos) << log;
  EXPECT_EQ(RunCommand(Tool().string() + " grasping --db " + db_->string() +
                           " --json /tmp/x.json --plot /tmp/x.png --names no_such_model",
                       &log),
            2);
  EXPECT_NE(log.find("no_such_model"), std::string::npos) << log;
  EXPECT_EQ(RunCommand(Tool().string() + " grasping-report --inputs a.json,b.json --labels one "
                                         "--markdown /tmp/x.md",
                       &log),
            2);
  EXPECT_NE(log.find("--labels"), std::string::npos) << log;
}

}  // namespace
}  // namespace capgrasp::testing
