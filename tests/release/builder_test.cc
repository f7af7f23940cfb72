// End-to-end tests of capgrasp-build: bad inputs are rejected with reasons while the rest of
// the build completes; a build killed with SIGKILL resumes to the same content as a clean one.
#include "capgrasp/release/builder.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "builder_process.h"
#include "capgrasp/store/release_store.h"
#include "capgrasp/util/error.h"
#include "release_content.h"
#include "test_support.h"

namespace capgrasp {
namespace {

using testing::BuildBinary;
using testing::CountRows;
using testing::StartBuild;

TEST(Builder, RejectsBadFilesWithReasonsAndBuildsTheRest) {
  const auto dir = testing::ScratchDir("in");
  testing::WriteOff(MakeBox({0.1, 0.05, 0.02}), dir / "box.off");
  testing::WriteOff(MakeSphere(0.04), dir / "sphere.off");
  testing::WriteOff(MakeCylinder(0.03, 0.1), dir / "sub/cylinder.off");
  std::filesystem::create_directories(dir / "sub");
  testing::WriteOff(MakeCylinder(0.03, 0.1), dir / "sub/cylinder.off");
  testing::WriteBytes(dir / "truncated.off", "OFF\n8 12 0\n0 0 0\n1 0 0\n");
  testing::WriteBytes(dir / "empty.obj", "");
  testing::WriteBytes(dir / "nan.off", "OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n");
  testing::WriteBytes(dir / "garbage.ply", std::string("\x01\x02\xff\xfe\x00garbage", 13));
  testing::WriteBytes(dir / "image.stl", std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16));
  testing::WriteBytes(dir / "notes.txt", "not a mesh, ignored");
  const auto db = testing::ScratchDir("out") / "release.db";
  std::string out;
  const std::string cmd = BuildBinary() + " --input " + dir.string() + " --out " + db.string() +
                          " --units m --jobs 2 --view-size 64 --stages ingest,render --quiet";
  ASSERT_EQ(testing::RunCommand(cmd, &out), 0) << out;
  for (const char* name : {"truncated.off", "empty.obj", "nan.off", "garbage.ply", "image.stl"})
    EXPECT_NE(out.find(name), std::string::npos) << name << " not reported in:\n" << out;
  EXPECT_NE(out.find("3 models"), std::string::npos) << out;
  EXPECT_NE(out.find("5 rejected"), std::string::npos) << out;
  EXPECT_NE(out.find("release complete"), std::string::npos) << out;
  {
    auto release = store::ReleaseStore::OpenReadOnly(db);
    EXPECT_EQ(release.Count("models"), 3);
    EXPECT_EQ(release.Count("views"), 180);
    EXPECT_EQ(release.Count("model_instances"), 12);
    EXPECT_EQ(release.Count("rejects"), 5);
    for (const auto& r : release.Rejects()) EXPECT_FALSE(r.reason.empty());
  }
  // A rerun adds nothing and stays complete.
  ASSERT_EQ(testing::RunCommand(cmd, &out), 0) << out;
  EXPECT_NE(out.find("0 added"), std::string::npos) << out;
  auto release = store::ReleaseStore::OpenReadOnly(db);
  EXPECT_EQ(release.Count("models"), 3);
  EXPECT_EQ(release.Count("views"), 180);
}

TEST(Builder, NothingUsableIsAFailure) {
  const auto dir = testing::ScratchDir("in");
  testing::WriteBytes(dir / "empty.off", "");
  std::string out;
  EXPECT_EQ(testing::RunCommand(BuildBinary() + " --input " + dir.string() + " --out " +
                                    (dir / "r.db").string() + " --quiet",
                                &out),
            1)
      << out;
  EXPECT_NE(out.find("no usable model"), std::string::npos) << out;
}

TEST(Builder, UsageErrorsNameTheOption) {
  std::string out;
  EXPECT_EQ(testing::RunCommand(BuildBinary() + " --input x --out y --stages ingest,paint", &out),
            2);
  EXPECT_NE(out.find("paint"), std::string::npos) << out;
  EXPECT_EQ(testing::RunCommand(BuildBinary() + " --input x --out y --scales 1,abc", &out), 2);
  EXPECT_NE(out.find("abc"), std::string::npos) << out;
  EXPECT_EQ(testing::RunCommand(BuildBinary() + " --input x", &out), 2);
  EXPECT_NE(out.find("--out"), std::string::npos) << out;
}

// A flag whose value BuildOptions::Validate refuses is reported naming the flag and the field;
// the library's own message names the field only.
TEST(Builder, FlagErrorsNameTheFlagAndValidateNamesTheField) {
  struct Case {
    std::string args, flag, field;
  };
  const std::vector<Case> cases = {
      {"--view-size 8", "--view-size", "BuildOptions.view_resolution = 8"},
      {"--mu -1", "--mu", "BuildOptions.mu = -1"},
      {"--grasp-trials 0", "--grasp-trials", "BuildOptions.grasp_trials = 0"},
      {"--grasp-candidates 3", "--grasp-candidates", "BuildOptions.grasp_enough_candidates = 3"},
      {"--transfer-backoff-m 2", "--transfer-backoff-m", "BuildOptions.transfer.backoff_m = 2"},
      {"--codebook-knn 0", "--codebook-knn", "CodebookOptions.knn = 0"},
      {"--neighbours 0", "--neighbours", "NeighbourOptions.count = 0"},
      {"--jobs 0", "--jobs", "--jobs: 0"},
      {"--grasp-seed -3", "--grasp-seed", "--grasp-seed: -3"},
      {"--neighbour-distance cosine", "--neighbour-distance", "neighbours.distance"},
      {"--scales 0.5,0.5", "--scales", "scales: scale"},
  };
  for (const Case& c : cases) {
    std::string out;
    EXPECT_EQ(testing::RunCommand(BuildBinary() + " --input a --input b --out y " + c.args, &out),
              2)
        << c.args;
    EXPECT_NE(out.find(c.flag), std::string::npos) << c.args << ": " << out;
    EXPECT_NE(out.find(c.field), std::string::npos) << c.args << ": " << out;
  }
  std::string out;
  EXPECT_EQ(testing::RunCommand(BuildBinary() + " --out y --out z", &out), 2);
  EXPECT_NE(out.find("--out given twice"), std::string::npos) << out;

  release::BuildOptions options;
  options.inputs = {"a"};
  options.out = "y";
  EXPECT_NO_THROW(options.Validate());
  options.view_resolution = 8;
  try {
    release::RunBuild(options);  // refused before the release file is opened
    ADD_FAILURE() << "view_resolution 8 accepted";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("BuildOptions.view_resolution = 8"), std::string::npos) << what;
    EXPECT_EQ(what.find("--"), std::string::npos) << what;
  }
  EXPECT_FALSE(std::filesystem::exists("y"));
  options.view_resolution = 256;
  options.inputs.clear();
  EXPECT_THROW(options.Validate(), Error);
  options.stages = {"bags"};  // no ingest: no input needed
  EXPECT_NO_THROW(options.Validate());
}

TEST(Builder, StagesRunOneAtATime) {
  const auto dir = testing::ScratchDir("in");
  testing::WriteOff(MakeBox({0.1, 0.05, 0.02}), dir / "box.off");
  const auto db = dir / "r.db";
  const std::string base = BuildBinary() + " --input " + dir.string() + " --out " + db.string() +
                           " --units m --view-size 32 --quiet";
  std::string out;
  ASSERT_EQ(testing::RunCommand(base + " --stages ingest", &out), 0) << out;
  EXPECT_EQ(store::ReleaseStore::OpenReadOnly(db).Count("models"), 1);
  EXPECT_EQ(store::ReleaseStore::OpenReadOnly(db).Count("views"), 0);
  ASSERT_EQ(testing::RunCommand(base + " --stages render", &out), 0) << out;
  EXPECT_EQ(store::ReleaseStore::OpenReadOnly(db).Count("views"), 60);
  // Other parameters on a resumed release are refused, naming both.
  EXPECT_EQ(testing::RunCommand(base + " --scales 1,2", &out), 1) << out;
  EXPECT_NE(out.find("other parameters"), std::string::npos) << out;
}

using testing::ReleaseContent;

TEST(Builder, KilledBuildResumesToTheContentOfACleanBuild) {
  CAPGRASP_REQUIRE_SHARED_DATA("psb-subset/psb_subset_20class.cla");
  const auto dir = testing::ScratchDir("kill");
  const std::string input = (testing::SharedData() / "psb-subset/psb_subset_20class.cla").string();
  const std::string args =
      " --input " + input + " --jobs 2 --view-size 96 --stages ingest,render --quiet";
  const auto killed = dir / "killed.db";
  const auto clean = dir / "clean.db";

  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string bin = BuildBinary();
    const std::string out = killed.string();
    execl(bin.c_str(),
          bin.c_str(),
          "--input",
          input.c_str(),
          "--out",
          out.c_str(),
          "--jobs",
          "2",
          "--view-size",
          "96",
          "--stages",
          "ingest,render",
          "--quiet",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Kill it halfway through rendering.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  std::int64_t rendered = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    rendered = CountRows(killed, "SELECT COUNT(*) FROM model_stages WHERE stage = 'render'");
    if (rendered >= 100) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the build finished before it could be killed";
  ASSERT_GE(rendered, 100);
  ASSERT_LT(rendered, 200) << "killed too late to test resuming";

  std::string out;
  ASSERT_EQ(testing::RunCommand(BuildBinary() + args + " --out " + killed.string(), &out), 0)
      << out;
  ASSERT_EQ(testing::RunCommand(BuildBinary() + args + " --out " + clean.string(), &out), 0) << out;
  for (const char* table : {"models",
                            "meshes",
                            "model_instances",
                            "views",
                            "model_stages",
                            "rejects",
                            "viewpoints",
                            "release"}) {
    const std::string sql = std::string("SELECT COUNT(*) FROM ") + table;
    EXPECT_EQ(CountRows(killed, sql), CountRows(clean, sql)) << table;
  }
  EXPECT_EQ(CountRows(clean, "SELECT COUNT(*) FROM views"), 200 * 60);
  EXPECT_TRUE(ReleaseContent(killed) == ReleaseContent(clean))
      << "resumed release differs from the clean build";
  store::Database db(killed, store::Database::Mode::kReadOnly);
  auto check = db.Prepare("PRAGMA integrity_check");
  ASSERT_TRUE(check.Step());
  EXPECT_EQ(check.Text(0), "ok");
}

}  // namespace
}  // namespace capgrasp

namespace capgrasp {
namespace {

TEST(Builder, EveryModelOfTheSharedDatasetsIngests) {
  CAPGRASP_REQUIRE_SHARED_DATA("ycb/manifest.csv");
  CAPGRASP_REQUIRE_SHARED_DATA("psb-subset/psb_subset_20class.cla");
  CAPGRASP_REQUIRE_SHARED_DATA("capod/CAPOD.cla");
  const auto dir = testing::ScratchDir("all");
  const auto db = dir / "all.db";
  const auto data = testing::SharedData();
  std::string out;
  ASSERT_EQ(
      testing::RunCommand(BuildBinary() + " --input " + (data / "ycb/manifest.csv").string() +
                              " --input " + (data / "psb-subset/psb_subset_20class.cla").string() +
                              " --input " + (data / "capod/CAPOD.cla").string() + " --out " +
                              db.string() + " --stages ingest --quiet",
                          &out),
      0)
      << out;
  auto release = store::ReleaseStore::OpenReadOnly(db);
  EXPECT_EQ(release.Count("models"), 78 + 200 + 180);
  EXPECT_EQ(release.Count("rejects"), 0) << out;
  EXPECT_EQ(release.Count("model_instances"), 4 * (78 + 200 + 180));
  bool found_mug = false;
  for (const auto& m : release.Models()) {
    EXPECT_GT(m.stats.surface_area_m2, 0) << m.name;
    EXPECT_GT(m.stats.sphere_radius_m, 0) << m.name;
    if (m.units == LengthUnit::kUnitless) {
      // Unitless models are brought to the toy reference size.
      EXPECT_NEAR(m.stats.sphere_radius_m, 0.085, 1e-6) << m.name;
      EXPECT_TRUE(m.class_name.has_value()) << m.name;
    }
    if (m.name == "025_mug") {
      found_mug = true;
      EXPECT_DOUBLE_EQ(m.mass_kg.value_or(0), 0.118);
      EXPECT_NEAR(m.stats.aabb_size().maxCoeff(), 0.117, 0.004);
    }
  }
  EXPECT_TRUE(found_mug);
}

}  // namespace
}  // namespace capgrasp

namespace capgrasp {
namespace {

TEST(Builder, ShapeMatchingStagesAndAStaleCodebookIsRefused) {
  const auto dir = testing::ScratchDir("in");
  testing::WriteOff(MakeBox({0.1, 0.05, 0.02}), dir / "box.off");
  testing::WriteOff(MakeCylinder(0.03, 0.1, 24), dir / "cylinder.off");
  Mesh l = MakeBox({0.1, 0.02, 0.02});
  Mesh arm = MakeBox({0.02, 0.08, 0.02});
  arm.Transform(Eigen::Affine3d(Eigen::Translation3d(0.04, 0.03, 0)));
  l.Append(arm);
  testing::WriteOff(l, dir / "ell.off");
  const auto db = testing::ScratchDir("out") / "r.db";
  const std::string base = BuildBinary() + " --input " + dir.string() + " --out " + db.string() +
                           " --units m --view-size 128 --codebook-method kmeans"
                           " --codebook-words 16 --quiet"
                           " --stages ingest,render,features,codebook,bags";
  std::string out;
  ASSERT_EQ(testing::RunCommand(base, &out), 0) << out;
  {
    store::Database d(db, store::Database::Mode::kReadOnly);
    auto count = [&](const char* sql) {
      auto st = d.Prepare(sql);
      return st.Step() ? st.Int(0) : -1;
    };
    EXPECT_EQ(count("SELECT COUNT(*) FROM view_features"), 180);
    EXPECT_GT(count("SELECT SUM(count) FROM view_features"), 180);  // features were found
    EXPECT_EQ(count("SELECT COUNT(*) FROM codebook"), 1);
    EXPECT_EQ(count("SELECT COUNT(*) FROM view_bags"), 180);
    EXPECT_EQ(count("SELECT COUNT(*) FROM model_stages WHERE stage = 'codebook'"), 3);
  }
  // A model added later would be bagged against words trained without it: refused.
  testing::WriteOff(MakeSphere(0.04, 24, 12), dir / "sphere.off");
  EXPECT_EQ(testing::RunCommand(base, &out), 1) << out;
  EXPECT_NE(out.find("after this release's codebook was built"), std::string::npos) << out;
}

}  // namespace
}  // namespace capgrasp

namespace capgrasp {
namespace {

TEST(Builder, RotatedViewLatticesKeepTheirAnglesAndDifferPerModel) {
  const auto dir = testing::ScratchDir("in");
  testing::WriteOff(MakeBox({0.1, 0.05, 0.02}), dir / "a.off");
  testing::WriteOff(MakeBox({0.05, 0.1, 0.02}), dir / "b.off");
  const auto db = testing::ScratchDir("out") / "r.db";
  std::string out;
  ASSERT_EQ(
      testing::RunCommand(BuildBinary() + " --input " + dir.string() + " --out " + db.string() +
                              " --units m --view-size 32 --stages ingest,render"
                              " --rotate-views 7 --quiet",
                          &out),
      0)
      << out;
  auto release = store::ReleaseStore::OpenReadOnly(db);
  const auto a = release.Views(1), b = release.Views(2);
  ASSERT_EQ(a.size(), 60u);
  ASSERT_EQ(b.size(), 60u);
  // A rotation keeps every angle between views (so caps are unchanged)...
  for (int i = 0; i < 60; i += 7)
    for (int j = 0; j < 60; j += 5)
      EXPECT_NEAR(a[i].direction.dot(a[j].direction), b[i].direction.dot(b[j].direction), 1e-9);
  // ...and each model has its own.
  EXPECT_LT(a[0].direction.dot(b[0].direction), 0.999);
  EXPECT_NEAR(a[3].direction.norm(), 1.0, 1e-9);
}

}  // namespace
}  // namespace capgrasp

namespace capgrasp {
namespace {

// Eight small primitives of assorted sizes (no shared data needed).
void WriteEight(const std::filesystem::path& dir) {
  for (int k = 0; k < 4; ++k) {
    const double s = 1.0 + 0.1 * k;
    testing::WriteOff(MakeBox({0.08 * s, 0.05, 0.03 * s}),
                      dir / ("box" + std::to_string(k) + ".off"));
    testing::WriteOff(MakeCylinder(0.025 * s, 0.1, 24), dir / ("can" + std::to_string(k) + ".off"));
  }
}

// Starts the build and kills it (SIGKILL) once `stage` is marked done for some but not all of
// the 8 models; returns how many were done then (-1: it finished first).
int KillDuring(const std::vector<std::string>& args,
               const std::filesystem::path& db,
               const std::string& stage) {
  return testing::KillWhen(
      args, db, "SELECT COUNT(*) FROM model_stages WHERE stage = '" + stage + "'");
}

TEST(Builder, KilledInGraspsNeighboursAndCrosstestsResumesToTheContentOfACleanBuild) {
  const auto dir = testing::ScratchDir("kill3");
  const auto in = dir / "meshes";
  std::filesystem::create_directories(in);
  WriteEight(in);
  const auto killed = dir / "killed.db", clean = dir / "clean.db";
  const std::vector<std::string> common = {"--input",
                                           in.string(),
                                           "--units",
                                           "m",
                                           "--jobs",
                                           "2",
                                           "--view-size",
                                           "64",
                                           "--codebook-method",
                                           "kmeans",
                                           "--codebook-words",
                                           "16",
                                           "--scales",
                                           "1",
                                           "--grasp-trials",
                                           "60",
                                           "--grasps-per-instance",
                                           "5",
                                           "--neighbours",
                                           "4",
                                           "--crosstest-neighbours",
                                           "3",
                                           "--quiet"};
  auto with = [&](const std::filesystem::path& out) {
    auto args = common;
    args.insert(args.end(), {"--out", out.string()});
    return args;
  };
  // Each kill lands inside its stage: some models done, not all.
  for (const char* stage : {"grasps", "neighbours", "crosstests"}) {
    const int done = KillDuring(with(killed), killed, stage);
    ASSERT_GE(done, 0) << "the build finished before it could be killed in " << stage;
    EXPECT_LT(done, 8) << "killed too late in " << stage;
  }
  std::string out, cmd = BuildBinary();
  for (const auto& a : with(killed)) cmd += " " + a;
  ASSERT_EQ(testing::RunCommand(cmd, &out), 0) << out;
  cmd = BuildBinary();
  for (const auto& a : with(clean)) cmd += " " + a;
  ASSERT_EQ(testing::RunCommand(cmd, &out), 0) << out;
  EXPECT_EQ(CountRows(clean, "SELECT COUNT(*) FROM neighbours"), 8 * 4);
  EXPECT_GT(CountRows(clean, "SELECT COUNT(*) FROM crosstests"), 8 * 3);
  EXPECT_TRUE(ReleaseContent(killed) == ReleaseContent(clean))
      << "resumed release differs from the clean build";
  ASSERT_EQ(testing::RunCommand(BuildBinary() + " verify " + killed.string(), &out), 0) << out;
}

}  // namespace
}  // namespace capgrasp
