// The complete release end to end on six small primitives of four classes: every stage from
// ingest to crosstests (the fit priors among them); --jobs 1 and --jobs 2 give identical rows;
// status says complete and counts per stage; verify passes, then names each fault of a damaged copy
// (rows deleted, a mesh blob and a PNG truncated, a stage mark without its rows); the release row
// holds the release id, inputs by content hash, per-stage timings and cores; a rerun naming the
// inputs by other spellings resumes, a changed input is refused; every example of schema/README.md
// runs.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "builder_process.h"
#include "capgrasp/release/builder.h"
#include "capgrasp/store/release_store.h"
#include "release_content.h"
#include "test_support.h"

namespace capgrasp {
namespace {

using testing::BuildBinary;

std::int64_t Query(const std::filesystem::path& db, const std::string& sql) {
  store::Database d(db, store::Database::Mode::kReadOnly);
  auto st = d.Prepare(sql);
  return st.Step() ? st.Int(0) : -1;
}

void Exec(const std::filesystem::path& db, const std::string& sql) {
  store::Database d(db, store::Database::Mode::kReadWrite);
  d.Exec(sql);
}

// Six models in four classes, and their .cla file.
void WriteInputs(const std::filesystem::path& dir) {
  testing::WriteOff(MakeBox({0.08, 0.05, 0.03}), dir / "box_a.off");
  testing::WriteOff(MakeBox({0.09, 0.05, 0.035}), dir / "box_b.off");
  testing::WriteOff(MakeCylinder(0.03, 0.1, 32), dir / "can_a.off");
  testing::WriteOff(MakeCylinder(0.033, 0.11, 32), dir / "can_b.off");
  testing::WriteOff(MakeSphere(0.04, 32, 16), dir / "ball.off");
  Mesh l = MakeBox({0.1, 0.02, 0.02});
  Mesh arm = MakeBox({0.02, 0.08, 0.02});
  arm.Transform(Eigen::Affine3d(Eigen::Translation3d(0.04, 0.03, 0)));
  l.Append(arm);
  testing::WriteOff(l, dir / "ell.off");
  std::filesystem::create_directories(dir / "classes");
  testing::WriteBytes(dir / "classes/six.cla",
                      "PSB 1\n4 6\n\nbox 0 2\nbox_a\nbox_b\n\ncan 0 2\ncan_a\ncan_b\n\n"
                      "ball 0 1\nball\n\nell 0 1\nell\n");
}

std::string Args(const std::filesystem::path& in, const std::filesystem::path& cla) {
  return " --input " + in.string() + " --classes " + cla.string() +
         " --units m --view-size 64 --codebook-method kmeans --codebook-words 16"
         " --scales 1,1.25 --grasp-trials 80 --grasps-per-instance 4 --neighbours 3"
         " --crosstest-neighbours 2 --quiet";
}

std::vector<std::string> SqlExamples(const std::filesystem::path& readme) {
  std::ifstream in(readme);
  std::stringstream text;
  text << in.rdbuf();
  const std::string s = text.str();
  std::vector<std::string> out;
  const std::regex block("```sql\n([\\s\\S]*?)```");
  for (std::sregex_iterator it(s.begin(), s.end(), block), end; it != end; ++it)
    out.push_back((*it)[1].str());
  return out;
}

TEST(CompleteRelease, EveryStageStatusVerifyMetadataResumeAndTheSqlExamples) {
  const auto dir = testing::ScratchDir("complete");
  const auto in = dir / "meshes";
  std::filesystem::create_directories(in);
  WriteInputs(in);
  const auto a = dir / "a.db", b = dir / "b.db";
  const std::string args = Args(in, in / "classes/six.cla");
  std::string out;
  ASSERT_EQ(testing::RunCommand(BuildBinary() + args + " --jobs 2 --out " + a.string(), &out), 0)
      << out;
  EXPECT_NE(out.find("stage crosstests"), std::string::npos) << out;
  ASSERT_EQ(testing::RunCommand(BuildBinary() + args + " --jobs 1 --out " + b.string(), &out), 0)
      << out;

  // Rows: 3 neighbours per model, each grasp on 2 of them, at the instance nearest in radius.
  EXPECT_EQ(Query(a, "SELECT COUNT(*) FROM neighbours"), 6 * 3);
  const std::int64_t grasps = Query(a, "SELECT COUNT(*) FROM grasps");
  EXPECT_GE(grasps, 6 * 2 * 2) << "too few grasps planned to test anything";
  EXPECT_EQ(Query(a, "SELECT COUNT(*) FROM crosstests"), grasps * 2);
  EXPECT_EQ(Query(a,
                  "SELECT COUNT(*) FROM crosstests c JOIN model_instances s ON s.instance_id = "
                  "c.instance_id JOIN model_instances t ON t.instance_id = c.target_instance_id "
                  "JOIN neighbours n ON n.model_id = s.model_id AND n.neighbour_id = t.model_id "
                  "AND n.rank = c.neighbour_rank WHERE n.rank < 2 AND NOT EXISTS (SELECT 1 FROM "
                  "model_instances o WHERE o.model_id = t.model_id AND abs(o.sphere_radius_m - "
                  "s.sphere_radius_m) < abs(t.sphere_radius_m - s.sphere_radius_m))"),
            grasps * 2);
  // Nearest first, ties by model id.
  EXPECT_EQ(Query(a,
                  "SELECT COUNT(*) FROM neighbours x JOIN neighbours y ON y.model_id = x.model_id "
                  "AND y.rank = x.rank + 1 WHERE y.distance < x.distance OR (y.distance = "
                  "x.distance AND y.neighbour_id < x.neighbour_id)"),
            0);
  // Fit priors: every model's simulated scans (2 solid angles x 6 face directions) verified
  // against the other five, never against itself; each score in [0, 2] (fit + bag distance),
  // at most one per scan; a box's or can's classmate fits its scans best.
  EXPECT_EQ(Query(a, "SELECT COUNT(*) FROM model_stages WHERE stage = 'priors'"), 6);
  EXPECT_EQ(Query(a, "SELECT COUNT(DISTINCT scan_model_id) FROM fit_priors"), 6);
  EXPECT_EQ(
      Query(a, "SELECT COUNT(*) FROM fit_priors WHERE score_sum < 0 OR score_sum > 2 * scans"), 0);
  EXPECT_LE(Query(a, "SELECT MAX(scans) FROM fit_priors"), 12);
  EXPECT_GE(Query(a, "SELECT SUM(scans) FROM fit_priors"), 6 * 10 * 4);
  EXPECT_EQ(Query(a,
                  "SELECT COUNT(*) FROM models s WHERE s.class IN ('box', 'can') AND (SELECT "
                  "m.class FROM fit_priors p JOIN models m ON m.model_id = p.model_id WHERE "
                  "p.scan_model_id = s.model_id AND p.omega = 'pi' ORDER BY p.score_sum / p.scans "
                  "LIMIT 1) = s.class"),
            4);
  // Most grasps close on something after approach-to-contact (premise of the release).
  EXPECT_GT(Query(a, "SELECT SUM(state = 3) FROM crosstests"), grasps / 2);
  EXPECT_TRUE(testing::ReleaseContent(a) == testing::ReleaseContent(b))
      << "--jobs 1 and --jobs 2 differ";

  // Status and verify.
  ASSERT_EQ(testing::RunCommand(BuildBinary() + " status " + a.string(), &out), 0) << out;
  EXPECT_NE(out.find("release complete"), std::string::npos) << out;
  EXPECT_TRUE(std::regex_search(out, std::regex("crosstests +6 +0 +0"))) << out;
  EXPECT_TRUE(std::regex_search(out, std::regex("priors +6 +0 +0"))) << out;
  ASSERT_EQ(testing::RunCommand(BuildBinary() + " verify " + a.string(), &out), 0) << out;
  EXPECT_NE(out.find("no problems"), std::string::npos) << out;
  struct Damage {
    std::string sql, named;
  };
  const Damage damages[] = {
      {"DELETE FROM neighbours WHERE model_id = 2 AND rank = 2",
       "model 2: stage neighbours marked done with 2 neighbours, expected 3"},
      {"UPDATE meshes SET vertices = substr(vertices, 1, 24) WHERE model_id = 3",
       "meshes.vertices of model 3: 24 bytes, expected"},
      {"UPDATE views SET image_png = substr(image_png, 1, 100) WHERE model_id = 1 AND "
       "view_index = 5",
       "views.image_png (not a whole PNG) of model 1 view 5"},
      {"DELETE FROM crosstests WHERE instance_id = (SELECT MIN(instance_id) FROM grasps)",
       "stage crosstests marked done with"},
      {"DELETE FROM view_bags WHERE model_id = 4 AND view_index = 0",
       "model 4: stage bags marked done with 59 view_bags rows, expected 60"},
      {"DELETE FROM model_stages WHERE model_id = 5 AND stage = 'priors'",
       "fit_priors rows without its priors stage mark"},
  };
  for (const auto& d : damages) {
    const auto copy = dir / "damaged.db";
    std::filesystem::copy_file(a, copy, std::filesystem::copy_options::overwrite_existing);
    Exec(copy, d.sql);
    EXPECT_EQ(testing::RunCommand(BuildBinary() + " verify " + copy.string(), &out), 1) << d.sql;
    EXPECT_NE(out.find(d.named), std::string::npos) << d.sql << "\n" << out;
  }
  {
    const auto copy = dir / "partial.db";
    std::filesystem::copy_file(a, copy, std::filesystem::copy_options::overwrite_existing);
    Exec(copy,
         "DELETE FROM crosstests; DELETE FROM model_stages WHERE stage = 'crosstests' AND "
         "model_id > 2");
    EXPECT_EQ(testing::RunCommand(BuildBinary() + " status " + copy.string(), &out), 1);
    EXPECT_TRUE(std::regex_search(out, std::regex("crosstests +2 +0 +4"))) << out;
    EXPECT_NE(out.find("INCOMPLETE"), std::string::npos) << out;
  }

  // Release metadata.
  {
    store::Database d(a, store::Database::Mode::kReadOnly);
    auto st = d.Prepare("SELECT release_id, inputs_json, stage_timings_json, cores FROM release");
    ASSERT_TRUE(st.Step());
    EXPECT_TRUE(std::regex_match(st.Text(0), std::regex("[0-9a-f]{64}"))) << st.Text(0);
    const auto inputs = nlohmann::json::parse(st.Text(1));
    ASSERT_EQ(inputs.size(), 1u);
    EXPECT_EQ(inputs[0]["files"], 6);
    EXPECT_EQ(inputs[0]["sha256"].get<std::string>().size(), 64u);
    const auto timings = nlohmann::json::parse(st.Text(2));
    for (const std::string& stage : release::AllStages())  // every stage of the registry
      EXPECT_TRUE(timings.contains(stage)) << stage << " in " << st.Text(2);
    EXPECT_GE(st.Int(3), 1);
  }
  EXPECT_EQ(Query(a,
                  "SELECT COUNT(*) FROM release r, (SELECT release_id FROM release) x WHERE "
                  "r.release_id = x.release_id"),
            1);

  // Other spellings of the same inputs resume; the id is unchanged.
  const std::string other = " --input " + (in / "classes/..").string() + " --classes " +
                            (in / "classes/../classes/six.cla").string();
  std::string respelled = Args(in, in / "classes/six.cla");
  respelled.replace(0, respelled.find(" --units"), other);
  ASSERT_EQ(testing::RunCommand(BuildBinary() + respelled + " --out " + a.string(), &out), 0)
      << out;
  EXPECT_TRUE(testing::ReleaseContent(a) == testing::ReleaseContent(b));

  // The SQL examples of schema/README.md, each with rows.
  const auto examples =
      SqlExamples(std::filesystem::path(CAPGRASP_SOURCE_DIR) / "schema/README.md");
  ASSERT_GE(examples.size(), 7u);
  {
    store::Database d(a, store::Database::Mode::kReadOnly);
    for (const auto& sql : examples) {
      auto st = d.Prepare(sql);
      EXPECT_TRUE(st.Step()) << "no rows from:\n" << sql;
    }
  }

  // A mesh file changed under its name is refused, naming it.
  testing::WriteOff(MakeSphere(0.05, 32, 16), in / "ball.off");
  EXPECT_EQ(testing::RunCommand(BuildBinary() + args + " --out " + a.string(), &out), 1) << out;
  EXPECT_NE(out.find("changed since this release was built"), std::string::npos) << out;
  EXPECT_NE(out.find("changed: ball.off"), std::string::npos) << out;
}

}  // namespace
}  // namespace capgrasp
