#include "capgrasp/store/release_store.h"

#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>

#include "capgrasp/store/blob.h"
#include "capgrasp/store/schema_sql.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/strings.h"

namespace capgrasp::store {
namespace {

constexpr const char* kModelColumns =
    "model_id, name, class, source_path, units, metres_per_unit, mass_kg, num_vertices, "
    "num_triangles, surface_area_m2, volume_m3, closed, com_solid, com_x_m, com_y_m, com_z_m, "
    "aabb_min_x_m, aabb_min_y_m, aabb_min_z_m, aabb_max_x_m, aabb_max_y_m, aabb_max_z_m, "
    "obb_center_x_m, obb_center_y_m, obb_center_z_m, obb_axes, obb_size_x_m, obb_size_y_m, "
    "obb_size_z_m, sphere_center_x_m, sphere_center_y_m, sphere_center_z_m, sphere_radius_m, "
    "max_vertex_distance_m";

ModelRecord ReadModel(const Statement& st) {
  ModelRecord m;
  int c = 0;
  m.model_id = st.Int(c++);
  m.name = st.Text(c++);
  m.class_name = st.OptText(c++);
  m.source_path = st.Text(c++);
  m.units = ParseLengthUnit(st.Text(c++));
  m.metres_per_unit = st.Double(c++);
  m.mass_kg = st.OptDouble(c++);
  MeshStats& s = m.stats;
  s.num_vertices = static_cast<std::size_t>(st.Int(c++));
  s.num_triangles = static_cast<std::size_t>(st.Int(c++));
  s.surface_area_m2 = st.Double(c++);
  s.volume_m3 = st.Double(c++);
  s.closed = st.Int(c++) != 0;
  s.solid_center_of_mass = st.Int(c++) != 0;
  auto vec = [&](Eigen::Vector3d& v) {
    for (int k = 0; k < 3; ++k) v[k] = st.Double(c++);
  };
  vec(s.center_of_mass);
  vec(s.aabb_min);
  vec(s.aabb_max);
  vec(s.obb.center);
  const auto axes = FromBlob<double>(st.Blob(c++), 9, "models.obb_axes");
  s.obb.axes = Eigen::Map<const Eigen::Matrix3d>(axes.data());
  vec(s.obb.size);
  vec(s.sphere_center);
  s.sphere_radius_m = st.Double(c++);
  s.max_vertex_distance_m = st.Double(c++);
  return m;
}

}  // namespace

int LatestSchemaVersion() {
  int v = 0;
  for (const auto& m : generated::kMigrations) v = std::max(v, m.version);
  return v;
}

void ApplyMigrations(Database& db) {
  const int current = db.UserVersion();
  if (current > LatestSchemaVersion())
    ThrowDatabase(db.path().string() + ": schema version " + std::to_string(current) +
                  " is newer than this capgrasp (" + std::to_string(LatestSchemaVersion()) +
                  "); use a newer build");
  for (const auto& m : generated::kMigrations) {
    if (m.version <= current) continue;
    Transaction tx(db);
    db.Exec(m.sql);
    db.Exec("PRAGMA user_version = " + std::to_string(m.version));
    tx.Commit();
  }
}

ReleaseStore ReleaseStore::OpenForWriting(const std::filesystem::path& path) {
  Database db(path, Database::Mode::kCreate);
  // WAL: readers never block the writer, and a killed writer leaves a valid file.
  db.Exec("PRAGMA journal_mode = WAL");
  // NORMAL is safe with WAL (no corruption on a crash; at worst the last commit is lost).
  db.Exec("PRAGMA synchronous = NORMAL");
  ApplyMigrations(db);
  return ReleaseStore(std::move(db));
}

ReleaseStore ReleaseStore::OpenReadOnly(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    ThrowIo(path.string() + ": no such release file");
  Database db(path, Database::Mode::kReadOnly);
  int version = 0;
  try {
    version = db.UserVersion();
  } catch (const Error& e) {
    ThrowDatabase(path.string() + ": not a capgrasp release (" + e.what() + ")");
  }
  if (version == 0) ThrowDatabase(path.string() + ": not a capgrasp release (no schema)");
  if (version > LatestSchemaVersion())
    ThrowDatabase(path.string() + ": schema version " + std::to_string(version) +
                  " is newer than this capgrasp");
  return ReleaseStore(std::move(db));
}

std::optional<std::string> ReleaseStore::ParametersJson() {
  auto st = db_.Prepare("SELECT parameters_json FROM release WHERE id = 1");
  if (!st.Step()) return std::nullopt;
  return st.Text(0);
}

void ReleaseStore::InitRelease(const std::string& parameters_json,
                               const std::string& sources_json) {
  const auto existing = ParametersJson();
  const std::string now = UtcNowIso8601();
  if (existing) {
    if (*existing != parameters_json)
      ThrowInvalid(db_.path().string() +
                   ": this release was built with other parameters; resume with the same "
                   "options or choose a new --out.\n  stored: " +
                   *existing + "\n  given:  " + parameters_json);
    // Keep every input the release was ever built from, in first-seen order.
    std::string stored;
    {
      auto st = db_.Prepare("SELECT sources_json FROM release WHERE id = 1");
      if (st.Step()) stored = st.Text(0);
    }
    auto merged = nlohmann::json::parse(stored.empty() ? "[]" : stored, nullptr, false);
    const auto given = nlohmann::json::parse(sources_json, nullptr, false);
    if (merged.is_array() && given.is_array()) {
      for (const auto& g : given)
        if (std::find(merged.begin(), merged.end(), g) == merged.end()) merged.push_back(g);
    } else {
      merged = given;
    }
    db_.Prepare("UPDATE release SET updated_at = ?1, sources_json = ?2 WHERE id = 1")
        .Bind(1, now)
        .Bind(2, merged.dump())
        .Run();
    return;
  }
  db_.Prepare(
         "INSERT INTO release (id, builder_version, created_at, updated_at, parameters_json, "
         "sources_json) VALUES (1, ?1, ?2, ?2, ?3, ?4)")
      .Bind(1, CAPGRASP_VERSION)
      .Bind(2, now)
      .Bind(3, parameters_json)
      .Bind(4, sources_json)
      .Run();
}

std::set<std::string> ReleaseStore::KnownSources() {
  std::set<std::string> out;
  auto st = db_.Prepare("SELECT source_path FROM models UNION SELECT source_path FROM rejects");
  while (st.Step()) out.insert(st.Text(0));
  return out;
}

std::int64_t ReleaseStore::InsertModel(const ModelRecord& model,
                                       const Mesh& mesh,
                                       const std::vector<double>& scales,
                                       double seconds,
                                       std::span<const std::int64_t> instance_ids) {
  Transaction tx(db_);
  const MeshStats& s = model.stats;
  // Built explicitly to keep the column list in one place.
  // ?35: the model id, NULL (the next free one) unless the caller fixes it.
  std::string placeholders = "?35";
  for (int i = 2; i <= 35; ++i) placeholders += ", ?" + std::to_string(i - 1);
  auto ins = db_.Prepare(std::string("INSERT INTO models (") + kModelColumns +
                         ", ingested_at) VALUES (" + placeholders + ")");
  int c = 1;
  ins.Bind(c++, model.name);
  ins.Bind(c++, model.class_name);
  ins.Bind(c++, model.source_path);
  ins.Bind(c++, LengthUnitName(model.units));
  ins.Bind(c++, model.metres_per_unit);
  ins.Bind(c++, model.mass_kg);
  ins.Bind(c++, static_cast<std::int64_t>(s.num_vertices));
  ins.Bind(c++, static_cast<std::int64_t>(s.num_triangles));
  ins.Bind(c++, s.surface_area_m2);
  ins.Bind(c++, s.volume_m3);
  ins.Bind(c++, s.closed ? 1 : 0);
  ins.Bind(c++, s.solid_center_of_mass ? 1 : 0);
  auto vec = [&](const Eigen::Vector3d& v) {
    for (int k = 0; k < 3; ++k) ins.Bind(c++, v[k]);
  };
  vec(s.center_of_mass);
  vec(s.aabb_min);
  vec(s.aabb_max);
  vec(s.obb.center);
  ins.BindBlob(c++, ToBlob(s.obb.axes.data(), 9));
  vec(s.obb.size);
  vec(s.sphere_center);
  ins.Bind(c++, s.sphere_radius_m);
  ins.Bind(c++, s.max_vertex_distance_m);
  ins.Bind(c++, UtcNowIso8601());
  if (model.model_id > 0)
    ins.Bind(35, model.model_id);
  else
    ins.BindNull(35);
  ins.Run();
  const std::int64_t id = db_.LastInsertId();

  std::vector<float> vertices;
  vertices.reserve(mesh.vertices.size() * 3);
  for (const auto& v : mesh.vertices) vertices.insert(vertices.end(), {v.x(), v.y(), v.z()});
  std::vector<std::int32_t> triangles;
  triangles.reserve(mesh.triangles.size() * 3);
  for (const auto& t : mesh.triangles) triangles.insert(triangles.end(), {t[0], t[1], t[2]});
  db_.Prepare(
         "INSERT INTO meshes (model_id, num_vertices, num_triangles, vertices, triangles) "
         "VALUES (?1, ?2, ?3, ?4, ?5)")
      .Bind(1, id)
      .Bind(2, static_cast<std::int64_t>(mesh.vertices.size()))
      .Bind(3, static_cast<std::int64_t>(mesh.triangles.size()))
      .BindBlob(4, ToBlob(vertices.data(), vertices.size()))
      .BindBlob(5, ToBlob(triangles.data(), triangles.size()))
      .Run();
  if (model.repair) {
    const RepairStats& r = *model.repair;
    auto rep = db_.Prepare(
        "INSERT INTO model_repairs (model_id, input_vertices, input_triangles, "
        "weld_tolerance_m, vertices_welded, unused_vertices, degenerate_faces, duplicate_faces, "
        "faces_flipped, components, closed_components, components_reversed, "
        "components_made_consistent, boundary_edges, boundary_loops, non_manifold_edges, "
        "conflicting_edges, seconds) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, "
        "?13, ?14, ?15, ?16, ?17, ?18)");
    int k = 1;
    auto count = [&](std::size_t n) { rep.Bind(k++, static_cast<std::int64_t>(n)); };
    rep.Bind(k++, id);
    count(r.input_vertices);
    count(r.input_triangles);
    rep.Bind(k++, r.weld_tolerance_m);
    for (std::size_t n : {r.vertices_welded,
                          r.unused_vertices,
                          r.degenerate_faces,
                          r.duplicate_faces,
                          r.faces_flipped,
                          r.components,
                          r.closed_components,
                          r.components_reversed,
                          r.components_made_consistent,
                          r.boundary_edges,
                          r.boundary_loops,
                          r.non_manifold_edges,
                          r.conflicting_edges})
      count(n);
    rep.Bind(k++, r.seconds);
    rep.Run();
  }
  if (!instance_ids.empty() && instance_ids.size() != scales.size())
    ThrowInternal(__FILE__, __LINE__, "InsertModel: one instance id per scale");
  auto inst = db_.Prepare(
      "INSERT INTO model_instances (instance_id, model_id, scale, sphere_radius_m) VALUES (?4, "
      "?1, ?2, ?3)");
  for (std::size_t j = 0; j < scales.size(); ++j) {
    inst.Bind(1, id).Bind(2, scales[j]).Bind(3, scales[j] * s.sphere_radius_m);
    if (instance_ids.empty())
      inst.BindNull(4);
    else
      inst.Bind(4, instance_ids[j]);
    inst.Run();
  }
  db_.Prepare(
         "INSERT INTO model_stages (model_id, stage, finished_at, seconds) VALUES (?1, 'ingest', "
         "?2, ?3)")
      .Bind(1, id)
      .Bind(2, UtcNowIso8601())
      .Bind(3, seconds)
      .Run();
  tx.Commit();
  return id;
}

void ReleaseStore::InsertReject(const RejectRecord& r) {
  db_.Prepare(
         "INSERT OR REPLACE INTO rejects (source_path, name, stage, reason, rejected_at) VALUES "
         "(?1, ?2, ?3, ?4, ?5)")
      .Bind(1, r.source_path)
      .Bind(2, r.name)
      .Bind(3, r.stage)
      .Bind(4, r.reason)
      .Bind(5, UtcNowIso8601())
      .Run();
}

std::vector<RejectRecord> ReleaseStore::Rejects() {
  std::vector<RejectRecord> out;
  auto st =
      db_.Prepare("SELECT source_path, name, stage, reason FROM rejects ORDER BY source_path");
  while (st.Step()) out.push_back({st.Text(0), st.Text(1), st.Text(2), st.Text(3)});
  return out;
}

void ReleaseStore::MarkStageDone(const std::vector<std::int64_t>& model_ids,
                                 const std::string& stage,
                                 double seconds) {
  Transaction tx(db_);
  auto mark = db_.Prepare(
      "INSERT OR REPLACE INTO model_stages (model_id, stage, finished_at, seconds) VALUES "
      "(?1, ?2, ?3, ?4)");
  for (auto id : model_ids)
    mark.Bind(1, id).Bind(2, stage).Bind(3, UtcNowIso8601()).Bind(4, seconds).Run();
  tx.Commit();
}

std::vector<std::int64_t> ReleaseStore::ModelsMissingStage(const std::string& stage) {
  std::vector<std::int64_t> out;
  auto st = db_.Prepare(
      "SELECT model_id FROM models WHERE model_id NOT IN (SELECT model_id FROM model_stages "
      "WHERE stage = ?1) ORDER BY model_id");
  st.Bind(1, stage);
  while (st.Step()) out.push_back(st.Int(0));
  return out;
}

std::vector<ModelRecord> ReleaseStore::Models() {
  std::vector<ModelRecord> out;
  auto st = db_.Prepare(std::string("SELECT ") + kModelColumns + " FROM models ORDER BY model_id");
  while (st.Step()) out.push_back(ReadModel(st));
  return out;
}

ModelRecord ReleaseStore::Model(std::int64_t model_id) {
  auto st =
      db_.Prepare(std::string("SELECT ") + kModelColumns + " FROM models WHERE model_id = ?1");
  st.Bind(1, model_id);
  if (!st.Step()) ThrowInvalid("model " + std::to_string(model_id) + " is not in the release");
  return ReadModel(st);
}

std::optional<RepairStats> ReleaseStore::Repair(std::int64_t model_id) {
  auto st = db_.Prepare(
      "SELECT input_vertices, input_triangles, weld_tolerance_m, vertices_welded, "
      "unused_vertices, degenerate_faces, duplicate_faces, faces_flipped, components, "
      "closed_components, components_reversed, components_made_consistent, boundary_edges, "
      "boundary_loops, non_manifold_edges, conflicting_edges, seconds FROM model_repairs WHERE "
      "model_id = ?1");
  st.Bind(1, model_id);
  if (!st.Step()) return std::nullopt;
  RepairStats r;
  int c = 0;
  auto count = [&](std::size_t& n) {
    const std::int64_t v = st.Int(c++);
    if (v < 0)
      ThrowDatabase("model_repairs row of model " + std::to_string(model_id) +
                    " holds a negative count");
    n = static_cast<std::size_t>(v);
  };
  count(r.input_vertices);
  count(r.input_triangles);
  r.weld_tolerance_m = st.Double(c++);
  for (std::size_t* n : {&r.vertices_welded,
                         &r.unused_vertices,
                         &r.degenerate_faces,
                         &r.duplicate_faces,
                         &r.faces_flipped,
                         &r.components,
                         &r.closed_components,
                         &r.components_reversed,
                         &r.components_made_consistent,
                         &r.boundary_edges,
                         &r.boundary_loops,
                         &r.non_manifold_edges,
                         &r.conflicting_edges})
    count(*n);
  r.seconds = st.Double(c++);
  return r;
}

Mesh ReleaseStore::LoadMesh(std::int64_t model_id) {
  auto st = db_.Prepare(
      "SELECT num_vertices, num_triangles, vertices, triangles FROM meshes WHERE model_id = ?1");
  st.Bind(1, model_id);
  if (!st.Step()) ThrowDatabase("mesh of model " + std::to_string(model_id) + " is missing");
  const auto nv = static_cast<std::size_t>(st.Int(0));
  const auto nt = static_cast<std::size_t>(st.Int(1));
  const std::string what = "meshes row of model " + std::to_string(model_id);
  const auto v = FromBlob<float>(st.Blob(2), nv * 3, what + " (vertices)");
  const auto t = FromBlob<std::int32_t>(st.Blob(3), nt * 3, what + " (triangles)");
  Mesh mesh;
  mesh.vertices.resize(nv);
  for (std::size_t i = 0; i < nv; ++i) mesh.vertices[i] = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
  mesh.triangles.resize(nt);
  for (std::size_t i = 0; i < nt; ++i) {
    mesh.triangles[i] = {t[3 * i], t[3 * i + 1], t[3 * i + 2]};
    if (mesh.triangles[i].minCoeff() < 0 || mesh.triangles[i].maxCoeff() >= static_cast<int>(nv))
      ThrowDatabase(what + ": triangle " + std::to_string(i) + " refers to a missing vertex");
  }
  return mesh;
}

std::vector<InstanceRecord> ReleaseStore::Instances(std::int64_t model_id) {
  std::vector<InstanceRecord> out;
  auto st = db_.Prepare(
      "SELECT instance_id, model_id, scale, sphere_radius_m FROM model_instances WHERE model_id "
      "= ?1 ORDER BY scale");
  st.Bind(1, model_id);
  while (st.Step()) out.push_back({st.Int(0), st.Int(1), st.Double(2), st.Double(3)});
  return out;
}

void ReleaseStore::EnsureViewpoints(const std::vector<Eigen::Vector3d>& directions) {
  Transaction tx(db_);
  auto st =
      db_.Prepare("INSERT OR IGNORE INTO viewpoints (view_index, x, y, z) VALUES (?1, ?2, ?3, ?4)");
  for (std::size_t i = 0; i < directions.size(); ++i)
    st.Bind(1, static_cast<std::int64_t>(i))
        .Bind(2, directions[i].x())
        .Bind(3, directions[i].y())
        .Bind(4, directions[i].z())
        .Run();
  tx.Commit();
}

void ReleaseStore::InsertViews(std::int64_t model_id,
                               const std::vector<ViewRecord>& views,
                               double seconds) {
  Transaction tx(db_);
  auto st = db_.Prepare(
      "INSERT INTO views (model_id, view_index, dir_x, dir_y, dir_z, width, height, "
      "camera_distance_m, fov_rad, depth_min_m, depth_max_m, pixels, image_png) VALUES (?1, ?2, "
      "?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)");
  for (const auto& v : views) {
    st.Bind(1, model_id)
        .Bind(2, v.view_index)
        .Bind(3, v.direction.x())
        .Bind(4, v.direction.y())
        .Bind(5, v.direction.z())
        .Bind(6, v.width)
        .Bind(7, v.height)
        .Bind(8, v.camera_distance_m)
        .Bind(9, v.fov_rad)
        .Bind(10, v.depth_min_m)
        .Bind(11, v.depth_max_m)
        .Bind(12, v.pixels)
        .BindBlob(13, v.image_png)
        .Run();
  }
  db_.Prepare(
         "INSERT INTO model_stages (model_id, stage, finished_at, seconds) VALUES (?1, 'render', "
         "?2, ?3)")
      .Bind(1, model_id)
      .Bind(2, UtcNowIso8601())
      .Bind(3, seconds)
      .Run();
  tx.Commit();
}

std::vector<ViewRecord> ReleaseStore::Views(std::int64_t model_id, bool images) {
  std::vector<ViewRecord> out;
  auto st = db_.Prepare(
      std::string("SELECT model_id, view_index, dir_x, dir_y, dir_z, width, height, "
                  "camera_distance_m, fov_rad, depth_min_m, depth_max_m, pixels, ") +
      (images ? "image_png" : "NULL") + " FROM views WHERE model_id = ?1 ORDER BY view_index");
  st.Bind(1, model_id);
  while (st.Step()) {
    ViewRecord v;
    v.model_id = st.Int(0);
    v.view_index = static_cast<int>(st.Int(1));
    v.direction = {st.Double(2), st.Double(3), st.Double(4)};
    v.width = static_cast<int>(st.Int(5));
    v.height = static_cast<int>(st.Int(6));
    v.camera_distance_m = st.Double(7);
    v.fov_rad = st.Double(8);
    v.depth_min_m = st.OptDouble(9);
    v.depth_max_m = st.OptDouble(10);
    v.pixels = static_cast<int>(st.Int(11));
    if (images) v.image_png = st.Blob(12);
    out.push_back(std::move(v));
  }
  return out;
}

std::int64_t ReleaseStore::Count(const std::string& table) {
  static const char* const kTables[] = {"models",
                                        "meshes",
                                        "model_instances",
                                        "viewpoints",
                                        "views",
                                        "rejects",
                                        "model_stages",
                                        "release",
                                        "view_features",
                                        "codebook",
                                        "view_bags",
                                        "grasps",
                                        "neighbours",
                                        "crosstests",
                                        "model_repairs"};
  bool known = false;
  for (const char* t : kTables) known = known || table == t;
  if (!known) ThrowInvalid("unknown table '" + table + "'");
  auto st = db_.Prepare("SELECT COUNT(*) FROM " + table);
  st.Step();
  return st.Int(0);
}

}  // namespace capgrasp::store
