// The SQLite release file: schema migrations (schema/NNN_*.sql, PRAGMA user_version) and typed
// reads and writes of models, meshes, instances, views and rejects. Each model's data for a
// stage is written in one transaction, so a killed build leaves a valid file and a rerun
// resumes without duplicates. The file is in WAL mode: readers (the server, users with the
// sqlite3 shell) do not block the builder's single writer.
// A ReleaseStore owns one connection and is used by one thread at a time.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/geometry/repair.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/geometry/units.h"
#include "capgrasp/store/sqlite.h"

namespace capgrasp::store {

// The newest schema version this build writes and reads.
int LatestSchemaVersion();
// Brings the database to LatestSchemaVersion(), one transaction per migration. Throws when
// the file is newer than this build.
void ApplyMigrations(Database& db);

struct ModelRecord {
  std::int64_t model_id = 0;
  std::string name;
  std::optional<std::string> class_name;
  std::string source_path;
  LengthUnit units = LengthUnit::kMetre;
  double metres_per_unit = 1.0;
  std::optional<double> mass_kg;
  MeshStats stats;
  // What ingest's repair did (written to model_repairs by InsertModel when set; Models() and
  // Model() leave it empty, Repair() reads it).
  std::optional<RepairStats> repair;
};

struct ViewRecord {
  std::int64_t model_id = 0;
  int view_index = 0;
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  int width = 0;
  int height = 0;
  double camera_distance_m = 0;
  double fov_rad = 0;
  std::optional<double> depth_min_m;
  std::optional<double> depth_max_m;
  int pixels = 0;
  std::vector<std::uint8_t> image_png;
};

struct RejectRecord {
  std::string source_path;
  std::string name;
  std::string stage;
  std::string reason;
};

struct InstanceRecord {
  std::int64_t instance_id = 0;
  std::int64_t model_id = 0;
  double scale = 1.0;
  double sphere_radius_m = 0;
};

class ReleaseStore {
 public:
  // Opens or creates a release for writing (WAL mode, migrated to the latest schema).
  static ReleaseStore OpenForWriting(const std::filesystem::path& path);
  // Opens an existing release read-only; throws if missing, not a release, or too new.
  static ReleaseStore OpenReadOnly(const std::filesystem::path& path);

  // Records the release row on first use. On a rerun, throws if `parameters_json` differs
  // from the stored one (a resumed build must not mix parameters).
  void InitRelease(const std::string& parameters_json, const std::string& sources_json);
  std::optional<std::string> ParametersJson();

  // Source paths already ingested or rejected.
  std::set<std::string> KnownSources();
  // Writes the model, its mesh, its instances (one per scale) and the ingest stage mark in one
  // transaction; returns the model id. The ids are the next free ones unless fixed by the caller
  // (model.model_id > 0, one instance id per scale): a shard of a work-directory build stores
  // its models under the plan's ids.
  std::int64_t InsertModel(const ModelRecord& model,
                           const Mesh& mesh,
                           const std::vector<double>& scales,
                           double seconds,
                           std::span<const std::int64_t> instance_ids = {});
  void InsertReject(const RejectRecord& reject);
  std::vector<RejectRecord> Rejects();

  // Models (ids ascending) that do not yet have `stage` done.
  std::vector<std::int64_t> ModelsMissingStage(const std::string& stage);
  std::vector<ModelRecord> Models();
  ModelRecord Model(std::int64_t model_id);
  Mesh LoadMesh(std::int64_t model_id);
  // The model's row of model_repairs; empty for a model ingested without one.
  std::optional<RepairStats> Repair(std::int64_t model_id);
  std::vector<InstanceRecord> Instances(std::int64_t model_id);
  // Marks `stage` done for each of `model_ids`, in one transaction (a global stage such as the
  // codebook marks the models it covered).
  void MarkStageDone(const std::vector<std::int64_t>& model_ids,
                     const std::string& stage,
                     double seconds);

  // Writes the 60 viewpoints (idempotent).
  void EnsureViewpoints(const std::vector<Eigen::Vector3d>& directions);
  // Writes one model's views and the render stage mark in one transaction.
  void InsertViews(std::int64_t model_id, const std::vector<ViewRecord>& views, double seconds);
  // With images = false, image_png stays empty (the blobs are not read).
  std::vector<ViewRecord> Views(std::int64_t model_id, bool images = true);

  // Row count of a table of the schema (reports and tests).
  std::int64_t Count(const std::string& table);
  Database& db() { return db_; }

 private:
  explicit ReleaseStore(Database db) : db_(std::move(db)) {}
  Database db_;
};

}  // namespace capgrasp::store
