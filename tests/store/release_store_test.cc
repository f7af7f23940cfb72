#include "capgrasp/store/release_store.h"

#include <gtest/gtest.h>

#include <cmath>

#include "capgrasp/geometry/stats.h"
#include "capgrasp/store/fit_priors_store.h"
#include "capgrasp/util/error.h"
#include "test_support.h"

namespace capgrasp::store {
namespace {

ModelRecord BoxModel(const std::string& name, const Mesh& mesh) {
  ModelRecord m;
  m.name = name;
  m.class_name = "box";
  m.source_path = "/data/" + name + ".off";
  m.units = LengthUnit::kMillimetre;
  m.metres_per_unit = 0.001;
  m.mass_kg = 0.25;
  m.stats = ComputeMeshStats(mesh);
  return m;
}

TEST(ReleaseStore, CreatesTheLatestSchemaAndReopens) {
  const auto dir = testing::ScratchDir("db");
  {
    auto release = ReleaseStore::OpenForWriting(dir / "r.db");
    EXPECT_EQ(release.db().UserVersion(), LatestSchemaVersion());
    release.InitRelease(R"({"a":1})", "[]");
  }
  auto again = ReleaseStore::OpenForWriting(dir / "r.db");  // migrations are idempotent
  EXPECT_EQ(again.Count("release"), 1);
  auto st = again.db().Prepare("PRAGMA journal_mode");
  ASSERT_TRUE(st.Step());
  EXPECT_EQ(st.Text(0), "wal");
  auto fk = again.db().Prepare("PRAGMA foreign_keys");
  ASSERT_TRUE(fk.Step());
  EXPECT_EQ(fk.Int(0), 1);
}

TEST(ReleaseStore, RefusesOtherParametersOnResume) {
  const auto dir = testing::ScratchDir("db");
  auto release = ReleaseStore::OpenForWriting(dir / "r.db");
  release.InitRelease(R"({"scales":[1]})", "[]");
  EXPECT_NO_THROW(release.InitRelease(R"({"scales":[1]})", "[\"x\"]"));
  EXPECT_THROW(release.InitRelease(R"({"scales":[2]})", "[]"), Error);
}

TEST(ReleaseStore, RefusesAFileFromANewerCapgrasp) {
  const auto dir = testing::ScratchDir("db");
  { auto release = ReleaseStore::OpenForWriting(dir / "r.db"); }
  {
    Database db(dir / "r.db", Database::Mode::kReadWrite);
    db.Exec("PRAGMA user_version = " + std::to_string(LatestSchemaVersion() + 1));
  }
  EXPECT_THROW(ReleaseStore::OpenForWriting(dir / "r.db"), Error);
  EXPECT_THROW(ReleaseStore::OpenReadOnly(dir / "r.db"), Error);
}

TEST(ReleaseStore, RepairStatisticsRoundTrip) {
  const auto dir = testing::ScratchDir("db");
  auto release = ReleaseStore::OpenForWriting(dir / "r.db");
  const Mesh mesh = MakeBox({0.1, 0.2, 0.3});
  auto model = BoxModel("plain", mesh);
  const auto plain = release.InsertModel(model, mesh, {1.0}, 0.01);
  EXPECT_FALSE(release.Repair(plain).has_value());
  model.name = "repaired";
  model.source_path = "/repaired.off";
  RepairStats r;
  RepairMesh(FaceReversed(mesh), {}, &r);
  r.vertices_welded = 3;
  r.boundary_loops = 7;
  model.repair = r;
  const auto id = release.InsertModel(model, mesh, {1.0}, 0.01);
  const auto back = release.Repair(id);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->input_triangles, 12u);
  EXPECT_EQ(back->faces_flipped, 12u);
  EXPECT_EQ(back->components_reversed, 1u);
  EXPECT_EQ(back->vertices_welded, 3u);
  EXPECT_EQ(back->boundary_loops, 7u);
  EXPECT_EQ(back->closed_components, 1u);
  EXPECT_DOUBLE_EQ(back->weld_tolerance_m, r.weld_tolerance_m);
  EXPECT_EQ(release.Count("model_repairs"), 1);
}

TEST(ReleaseStore, NotAReleaseIsRejected) {
  const auto dir = testing::ScratchDir("db");
  testing::WriteBytes(dir / "junk.db", "this is not sqlite at all, just text padding.............");
  EXPECT_THROW(ReleaseStore::OpenReadOnly(dir / "junk.db"), Error);
  EXPECT_THROW(ReleaseStore::OpenReadOnly(dir / "missing.db"), Error);
}

TEST(ReleaseStore, ModelMeshInstancesAndViewsRoundTrip) {
  const auto dir = testing::ScratchDir("db");
  auto release = ReleaseStore::OpenForWriting(dir / "r.db");
  const Mesh mesh = MakeBox({0.1, 0.2, 0.3});
  const auto model = BoxModel("box", mesh);
  const auto id = release.InsertModel(model, mesh, {0.75, 1.0, 1.5}, 0.01);
  const ModelRecord back = release.Model(id);
  EXPECT_EQ(back.name, "box");
  EXPECT_EQ(back.class_name.value_or(""), "box");
  EXPECT_EQ(back.units, LengthUnit::kMillimetre);
  EXPECT_DOUBLE_EQ(back.mass_kg.value_or(0), 0.25);
  EXPECT_EQ(back.stats.num_triangles, 12u);
  EXPECT_DOUBLE_EQ(back.stats.volume_m3, model.stats.volume_m3);
  EXPECT_TRUE(back.stats.obb.axes.isApprox(model.stats.obb.axes));
  const Mesh m2 = release.LoadMesh(id);
  ASSERT_EQ(m2.vertices.size(), mesh.vertices.size());
  EXPECT_EQ(m2.vertices[5], mesh.vertices[5]);
  EXPECT_EQ(m2.triangles[11], mesh.triangles[11]);
  const auto inst = release.Instances(id);
  ASSERT_EQ(inst.size(), 3u);
  EXPECT_NEAR(inst[2].sphere_radius_m, 1.5 * model.stats.sphere_radius_m, 1e-12);

  EXPECT_EQ(release.ModelsMissingStage("render"), std::vector<std::int64_t>{id});
  EXPECT_TRUE(release.ModelsMissingStage("ingest").empty());
  std::vector<ViewRecord> views(2);
  for (int i = 0; i < 2; ++i) {
    views[i].view_index = i;
    views[i].direction = Eigen::Vector3d::UnitX();
    views[i].width = views[i].height = 4;
    views[i].camera_distance_m = 1;
    views[i].fov_rad = 0.5;
    views[i].pixels = i;
    views[i].image_png = {1, 2, 3, static_cast<std::uint8_t>(i)};
  }
  views[1].depth_min_m = 0.5;
  views[1].depth_max_m = 0.7;
  std::vector<Eigen::Vector3d> dirs(60, Eigen::Vector3d::UnitX());
  release.EnsureViewpoints(dirs);
  release.InsertViews(id, views, 0.1);
  EXPECT_TRUE(release.ModelsMissingStage("render").empty());
  const auto vb = release.Views(id);
  ASSERT_EQ(vb.size(), 2u);
  EXPECT_FALSE(vb[0].depth_min_m.has_value());
  EXPECT_DOUBLE_EQ(vb[1].depth_max_m.value_or(0), 0.7);
  EXPECT_EQ(vb[1].image_png, views[1].image_png);
  // The same view twice violates the primary key; the transaction leaves nothing behind.
  EXPECT_THROW(release.InsertViews(id, views, 0.1), Error);
  EXPECT_EQ(release.Count("views"), 2);
  EXPECT_EQ(release.Count("model_stages"), 2);
}

TEST(ReleaseStore, FitPriorsRoundTripReplaceAndRefuseBadRows) {
  const auto dir = testing::ScratchDir("db");
  auto release = ReleaseStore::OpenForWriting(dir / "r.db");
  EXPECT_TRUE(LoadFitPriors(release.db()).empty());
  std::vector<std::int64_t> ids;
  for (const char* name : {"a", "b", "c"}) {
    const Mesh mesh = MakeBox({0.1, 0.2, 0.3});
    ids.push_back(release.InsertModel(BoxModel(name, mesh), mesh, {1.0}, 0.01));
  }
  const std::vector<FitPriorRecord> rows = {{ids[0], SolidAngle::k0, ids[1], 3, 1.5, 0.9},
                                            {ids[0], SolidAngle::kPi, ids[2], 2, 0.8, 0.34}};
  InsertFitPriors(release.db(), ids[0], rows, 0.5);
  EXPECT_EQ(LoadFitPriors(release.db()), rows);
  EXPECT_TRUE(release.ModelsMissingStage(kPriorsStage) ==
              (std::vector<std::int64_t>{ids[1], ids[2]}));
  // A rerun for the same model replaces its rows.
  InsertFitPriors(release.db(), ids[0], {rows[1]}, 0.5);
  EXPECT_EQ(LoadFitPriors(release.db()), std::vector<FitPriorRecord>{rows[1]});
  // The view answers the mean per model and solid angle.
  InsertFitPriors(release.db(), ids[1], {{ids[1], SolidAngle::kPi, ids[2], 2, 1.2, 0.74}}, 0.5);
  auto st = release.db().Prepare(
      "SELECT scans, mean_score, stddev_score FROM model_fit_priors WHERE model_id = ?1 AND "
      "omega = 'pi'");
  st.Bind(1, ids[2]);
  ASSERT_TRUE(st.Step());
  EXPECT_EQ(st.Int(0), 4);
  EXPECT_NEAR(st.Double(1), 0.5, 1e-12);
  EXPECT_NEAR(st.Double(2), std::sqrt(1.08 / 4 - 0.25), 1e-12);
  // Bad rows are refused naming them, and leave the stored rows as they were.
  auto refused = [&](FitPriorRecord r, const std::string& named) {
    try {
      InsertFitPriors(release.db(), ids[0], {r}, 0.5);
      ADD_FAILURE() << "accepted: " << named;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(named), std::string::npos) << e.what();
    }
  };
  refused({ids[0], SolidAngle::kPi, ids[0], 1, 0.5, 0.25}, "own scans");
  refused({ids[1], SolidAngle::kPi, ids[2], 1, 0.5, 0.25}, "a row of scan model");
  refused({ids[0], SolidAngle::kPi, ids[2], 0, 0.5, 0.25}, "scans = 0");
  refused({ids[0], SolidAngle::kPi, ids[2], 1, std::nan(""), 0.25}, "not finite");
  EXPECT_EQ(LoadFitPriors(release.db()).size(), 2u);
  release.db().Exec("UPDATE fit_priors SET omega = 'pi' WHERE 0");  // the CHECK holds the names
  EXPECT_THROW(release.db().Exec("UPDATE fit_priors SET omega = 'pi/2'"), Error);
}

TEST(ReleaseStore, DuplicateSourceIsRefusedAndRejectsAreKnownSources) {
  const auto dir = testing::ScratchDir("db");
  auto release = ReleaseStore::OpenForWriting(dir / "r.db");
  const Mesh mesh = MakeBox({1, 1, 1});
  release.InsertModel(BoxModel("a", mesh), mesh, {1.0}, 0);
  EXPECT_THROW(release.InsertModel(BoxModel("a", mesh), mesh, {1.0}, 0), Error);
  EXPECT_EQ(release.Count("models"), 1);
  EXPECT_EQ(release.Count("meshes"), 1);
  release.InsertReject({"/data/bad.off", "bad", "ingest", "/data/bad.off: empty"});
  const auto known = release.KnownSources();
  EXPECT_TRUE(known.count("/data/a.off"));
  EXPECT_TRUE(known.count("/data/bad.off"));
  EXPECT_EQ(release.Rejects().at(0).reason, "/data/bad.off: empty");
}

TEST(ReleaseStore, CorruptMeshBlobIsReported) {
  const auto dir = testing::ScratchDir("db");
  auto release = ReleaseStore::OpenForWriting(dir / "r.db");
  const Mesh mesh = MakeBox({1, 1, 1});
  const auto id = release.InsertModel(BoxModel("a", mesh), mesh, {1.0}, 0);
  release.db().Exec("UPDATE meshes SET vertices = x'0102' WHERE model_id = " + std::to_string(id));
  try {
    release.LoadMesh(id);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kDatabase);
    EXPECT_NE(std::string(e.what()).find("model " + std::to_string(id)), std::string::npos);
  }
}

}  // namespace
}  // namespace capgrasp::store
