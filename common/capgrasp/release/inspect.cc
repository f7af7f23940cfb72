#include "capgrasp/release/inspect.h"

#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "capgrasp/release/builder.h"
#include "capgrasp/store/release_store.h"
#include "capgrasp/util/error.h"

namespace capgrasp::release {
namespace {

using store::Database;

std::int64_t Scalar(Database& db, const std::string& sql) {
  auto st = db.Prepare(sql);
  return st.Step() && !st.IsNull(0) ? st.Int(0) : 0;
}

// model id -> value of a two-column query.
std::map<std::int64_t, std::int64_t> PerModel(Database& db, const std::string& sql) {
  std::map<std::int64_t, std::int64_t> out;
  auto st = db.Prepare(sql);
  while (st.Step()) out[st.Int(0)] = st.Int(1);
  return out;
}

std::int64_t Get(const std::map<std::int64_t, std::int64_t>& m, std::int64_t id) {
  const auto it = m.find(id);
  return it == m.end() ? 0 : it->second;
}

}  // namespace

ReleaseStatus ReadStatus(const std::filesystem::path& path) {
  auto release = store::ReleaseStore::OpenReadOnly(path);
  Database& db = release.db();
  ReleaseStatus s;
  s.models = static_cast<std::size_t>(release.Count("models"));
  s.has_codebook = Scalar(db, "SELECT COUNT(*) FROM codebook") > 0;
  {
    auto st = db.Prepare("SELECT COALESCE(release_id, '') FROM release");
    if (st.Step()) s.release_id = st.Text(0);
  }
  s.complete = s.models > 0 && s.has_codebook;
  for (const auto& stage : AllStages()) {
    StageStatus t;
    t.stage = stage;
    auto rejected = db.Prepare("SELECT COUNT(*) FROM rejects WHERE stage = ?1");
    rejected.Bind(1, stage);
    t.rejected = rejected.Step() ? static_cast<std::size_t>(rejected.Int(0)) : 0;
    if (stage == "ingest") {
      t.done = s.models;
    } else {
      auto done = db.Prepare(
          "SELECT COUNT(*) FROM model_stages s JOIN models m ON m.model_id = s.model_id WHERE "
          "s.stage = ?1");
      done.Bind(1, stage);
      t.done = done.Step() ? static_cast<std::size_t>(done.Int(0)) : 0;
      // Left: neither done nor rejected at any stage (a reject stops a model's later stages).
      auto left = db.Prepare(
          "SELECT COUNT(*) FROM models m WHERE m.model_id NOT IN (SELECT model_id FROM "
          "model_stages WHERE stage = ?1) AND m.source_path NOT IN (SELECT source_path FROM "
          "rejects)");
      left.Bind(1, stage);
      t.left = left.Step() ? static_cast<std::size_t>(left.Int(0)) : 0;
    }
    if (t.left > 0) s.complete = false;
    s.stages.push_back(t);
  }
  return s;
}

std::string ReleaseStatus::Text() const {
  std::ostringstream o;
  o << "release " << (release_id.empty() ? "(no id)" : release_id) << ": " << models << " models\n";
  char line[160];
  std::snprintf(line, sizeof line, "  %-11s %8s %9s %7s\n", "stage", "done", "rejected", "left");
  o << line;
  for (const auto& t : stages) {
    std::snprintf(
        line, sizeof line, "  %-11s %8zu %9zu %7zu\n", t.stage.c_str(), t.done, t.rejected, t.left);
    o << line;
  }
  if (!has_codebook) o << "  no codebook stored\n";
  o << (complete ? "release complete\n" : "release INCOMPLETE\n");
  return o.str();
}

std::vector<std::string> VerifyRelease(const std::filesystem::path& path) {
  auto release = store::ReleaseStore::OpenReadOnly(path);
  Database& db = release.db();
  std::vector<std::string> problems;
  auto problem = [&](std::string p) { problems.push_back(std::move(p)); };

  {
    auto st = db.Prepare("PRAGMA integrity_check");
    while (st.Step())
      if (st.Text(0) != "ok") problem("integrity_check: " + st.Text(0));
  }
  {
    auto st = db.Prepare("PRAGMA foreign_key_check");
    while (st.Step())
      problem("foreign key: " + st.Text(0) + " row " + (st.IsNull(1) ? "?" : st.Text(1)) +
              " names a missing " + st.Text(2) + " row");
  }
  const int version = db.UserVersion();
  if (version != store::LatestSchemaVersion())
    problem("schema version " + std::to_string(version) + ", this capgrasp writes " +
            std::to_string(store::LatestSchemaVersion()));

  // Release parameters: the limits the rows are checked against.
  int grasps_per_instance = 0, neighbour_count = 0, crosstest_neighbours = 0;
  {
    auto st = db.Prepare("SELECT parameters_json, COALESCE(release_id, '') FROM release");
    if (!st.Step()) {
      problem("release: no release row");
    } else {
      const auto j = nlohmann::json::parse(st.Text(0), nullptr, false);
      if (j.is_discarded() || !j.is_object()) {
        problem("release.parameters_json is not a JSON object");
      } else {
        grasps_per_instance = j.value("/grasps/grasps_per_instance"_json_pointer, 0);
        neighbour_count = j.value("/neighbours/count"_json_pointer, 0);
        crosstest_neighbours = j.value("/crosstests/neighbours"_json_pointer, 0);
      }
      if (st.Text(1).empty()) problem("release.release_id is empty");
    }
  }

  // Blobs against their count columns (a truncated or padded blob names its row).
  struct BlobCheck {
    const char* what;
    const char* sql;  // rows: a description of the row at fault, actual bytes, expected
  };
  const BlobCheck blobs[] = {
      {"models.obb_axes",
       "SELECT 'model ' || model_id, length(obb_axes), 72 FROM models WHERE length(obb_axes) <> "
       "72"},
      {"meshes.vertices",
       "SELECT 'model ' || model_id, length(vertices), num_vertices * 12 FROM meshes WHERE "
       "length(vertices) <> num_vertices * 12"},
      {"meshes.triangles",
       "SELECT 'model ' || model_id, length(triangles), num_triangles * 12 FROM meshes WHERE "
       "length(triangles) <> num_triangles * 12"},
      {"views.image_png (not a whole PNG)",
       "SELECT 'model ' || model_id || ' view ' || view_index, length(image_png), -1 FROM views "
       "WHERE substr(image_png, 1, 8) <> X'89504E470D0A1A0A' OR substr(image_png, -8) <> "
       "X'49454E44AE426082'"},
      {"view_features.keypoints",
       "SELECT 'model ' || model_id || ' view ' || view_index, length(keypoints), count * 16 "
       "FROM view_features WHERE length(keypoints) <> count * 16"},
      {"view_features.descriptors",
       "SELECT 'model ' || model_id || ' view ' || view_index, length(descriptors), count * "
       "dims FROM view_features WHERE length(descriptors) <> count * dims"},
      {"view_bags.bits",
       "SELECT 'model ' || model_id || ' view ' || view_index, length(bits), ((num_bits + 63) / "
       "64) * 8 FROM view_bags WHERE length(bits) <> ((num_bits + 63) / 64) * 8"},
      {"codebook.vectors",
       "SELECT 'codebook', length(vectors), words * dims * 4 FROM codebook WHERE length(vectors) "
       "<> words * dims * 4"},
      {"grasps.palm_pose",
       "SELECT 'instance ' || instance_id || ' rank ' || rank, length(palm_pose), 56 FROM grasps "
       "WHERE length(palm_pose) <> 56"},
      {"grasps DOF blobs",
       "SELECT 'instance ' || instance_id || ' rank ' || rank, length(pregrasp_dofs) + "
       "length(final_dofs) + length(breakaway_at), num_dofs * 24 FROM grasps WHERE "
       "length(pregrasp_dofs) <> num_dofs * 8 OR length(final_dofs) <> num_dofs * 8 OR "
       "length(breakaway_at) <> num_dofs * 8"},
      {"grasps.final_joints",
       "SELECT 'instance ' || instance_id || ' rank ' || rank, length(final_joints), num_joints "
       "* 8 FROM grasps WHERE length(final_joints) <> num_joints * 8"},
      {"grasps.contacts",
       "SELECT 'instance ' || instance_id || ' rank ' || rank, length(contacts), num_contacts * "
       "48 FROM grasps WHERE length(contacts) <> num_contacts * 48 OR length(contact_links) <> "
       "num_contacts * 4"},
      {"neighbours.transform",
       "SELECT 'model ' || model_id || ' rank ' || rank, length(transform), 56 FROM neighbours "
       "WHERE length(transform) <> 56"},
  };
  for (const auto& b : blobs) {
    auto st = db.Prepare(std::string(b.sql) + " LIMIT 20");
    while (st.Step()) {
      std::string p = std::string(b.what) + " of " + st.Text(0) + ": " + st.Text(1) + " bytes";
      if (st.Int(2) >= 0) p += ", expected " + st.Text(2);
      problem(p);
    }
  }

  // Stage marks against rows, per model.
  const std::int64_t codebook_words = Scalar(db, "SELECT COALESCE(MAX(words), 0) FROM codebook");
  std::map<std::int64_t, std::set<std::string>> marks;
  {
    auto st = db.Prepare("SELECT model_id, stage FROM model_stages");
    while (st.Step()) marks[st.Int(0)].insert(st.Text(1));
  }
  const auto views = PerModel(db, "SELECT model_id, COUNT(*) FROM views GROUP BY 1");
  const auto features = PerModel(db, "SELECT model_id, COUNT(*) FROM view_features GROUP BY 1");
  const auto bags = PerModel(db, "SELECT model_id, COUNT(*) FROM view_bags GROUP BY 1");
  const auto wrong_width = PerModel(db,
                                    "SELECT model_id, COUNT(*) FROM view_bags WHERE num_bits <> " +
                                        std::to_string(codebook_words) + " GROUP BY 1");
  const auto grasps = PerModel(db,
                               "SELECT i.model_id, COUNT(*) FROM grasps g JOIN model_instances i "
                               "ON i.instance_id = g.instance_id GROUP BY 1");
  const auto fullest = PerModel(db,
                                "SELECT model_id, MAX(n) FROM (SELECT i.model_id, COUNT(*) AS n "
                                "FROM grasps g JOIN model_instances i ON i.instance_id = "
                                "g.instance_id GROUP BY g.instance_id) GROUP BY 1");
  const auto neighbours = PerModel(db, "SELECT model_id, COUNT(*) FROM neighbours GROUP BY 1");
  const auto tests = PerModel(db,
                              "SELECT i.model_id, COUNT(*) FROM crosstests c JOIN "
                              "model_instances i ON i.instance_id = c.instance_id GROUP BY 1");
  const bool has_priors_table =
      Scalar(db,
             "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = 'fit_priors'") > 0;
  const auto priors =
      has_priors_table ? PerModel(db, "SELECT scan_model_id, COUNT(*) FROM fit_priors GROUP BY 1")
                       : std::map<std::int64_t, std::int64_t>{};
  const std::int64_t bagged = Scalar(db, "SELECT COUNT(*) FROM model_stages WHERE stage = 'bags'");
  const std::int64_t expected_neighbours =
      std::min<std::int64_t>(neighbour_count, std::max<std::int64_t>(bagged - 1, 0));

  auto st = db.Prepare("SELECT model_id FROM models ORDER BY model_id");
  while (st.Step()) {
    const std::int64_t id = st.Int(0);
    const auto& m = marks[id];
    const std::string model = "model " + std::to_string(id);
    auto has = [&](const char* s) { return m.count(s) > 0; };
    auto rows_match =
        [&](const char* stage, std::int64_t rows, std::int64_t want, const char* what) {
          if (has(stage) && rows != want)
            problem(model + ": stage " + stage + " marked done with " + std::to_string(rows) + " " +
                    what + ", expected " + std::to_string(want));
          if (!has(stage) && rows != 0)
            problem(model + ": " + std::to_string(rows) + " " + what + " without its " + stage +
                    " stage mark");
        };
    if (!has("ingest")) problem(model + ": no ingest stage mark");
    rows_match("render", Get(views, id), kNumViews, "views");
    rows_match("features", Get(features, id), kNumViews, "view_features rows");
    rows_match("bags", Get(bags, id), kNumViews, "view_bags rows");
    if (Get(wrong_width, id) > 0)
      problem(model + ": " + std::to_string(Get(wrong_width, id)) +
              " view bags not of the codebook's width (" + std::to_string(codebook_words) +
              " words)");
    if (has("codebook") && codebook_words == 0)
      problem(model + ": codebook stage marked but no codebook stored");
    if (!has("grasps") && Get(grasps, id) > 0)
      problem(model + ": " + std::to_string(Get(grasps, id)) +
              " grasps without its grasps stage mark");
    if (grasps_per_instance > 0 && Get(fullest, id) > grasps_per_instance)
      problem(model + ": an instance holds " + std::to_string(Get(fullest, id)) +
              " grasps, more than the release's " + std::to_string(grasps_per_instance));
    if (!has("priors") && Get(priors, id) > 0)
      problem(model + ": " + std::to_string(Get(priors, id)) +
              " fit_priors rows without its priors stage mark");
    rows_match("neighbours", Get(neighbours, id), expected_neighbours, "neighbours");
    const std::int64_t tested = std::min<std::int64_t>(Get(neighbours, id), crosstest_neighbours);
    rows_match("crosstests", Get(tests, id), Get(grasps, id) * tested, "cross-tests");
  }
  return problems;
}

}  // namespace capgrasp::release
