#include "capgrasp/release/shard_files.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "capgrasp/release/inspect.h"
#include "capgrasp/release/neighbours.h"
#include "capgrasp/release/per_model_stage.h"
#include "capgrasp/store/fit_priors_store.h"
#include "capgrasp/store/neighbours_store.h"
#include "capgrasp/store/release_meta.h"
#include "capgrasp/store/release_store.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/parallel.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp::release {
namespace fs = std::filesystem;
namespace {

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("''") : std::string(1, c);
  return q + "'";
}

// An SQLite URI naming the file; immutable: a finished shard file is never written again, so
// readers take no locks (which network filesystems implement badly or not at all).
std::string ImmutableUri(const fs::path& file) {
  std::string uri = "file:";
  for (char c : fs::absolute(file).string()) {
    if (c == '%' || c == '?' || c == '#')
      uri += c == '%' ? "%25" : c == '?' ? "%3f" : "%23";
    else
      uri += c;
  }
  return uri + "?immutable=1";
}

// ATTACHes `file` read-only as `alias` for the scope.
class Attached {
 public:
  Attached(store::Database& db, const fs::path& file, std::string alias)
      : db_(db), alias_(std::move(alias)) {
    if (!fs::is_regular_file(file)) ThrowIo(file.string() + ": no such shard file");
    db_.Exec("ATTACH DATABASE " + Quote(ImmutableUri(file)) + " AS " + alias_);
  }
  ~Attached() {
    try {
      db_.Exec("DETACH DATABASE " + alias_);
    } catch (...) {  // a failed detach leaves the connection as it is; the file is closed anyway
    }
  }
  Attached(const Attached&) = delete;
  Attached& operator=(const Attached&) = delete;

 private:
  store::Database& db_;
  std::string alias_;
};

std::vector<std::string> Columns(store::Database& db, const std::string& table) {
  std::vector<std::string> cols;
  auto st = db.Prepare("PRAGMA main.table_info(" + table + ")");
  while (st.Step()) cols.push_back(st.Text(1));
  if (cols.empty()) ThrowInternal(__FILE__, __LINE__, "no table " + table);
  return cols;
}

struct Copy {
  Copy(std::string t,
       std::string w = "",
       bool map_ids = false,
       bool ignore_duplicates = false,
       std::set<std::string> empty_blobs = {})
      : table(std::move(t)),
        where(std::move(w)),
        remap(map_ids),
        or_ignore(ignore_duplicates),
        blank(std::move(empty_blobs)) {}
  std::string table;
  std::string where;            // over the source row `s`
  bool remap = false;           // plan ids -> release ids (temp.model_map, temp.instance_map)
  bool or_ignore = false;       // rows every shard holds (rejects of discovery)
  std::set<std::string> blank;  // blob columns copied empty (view images nobody reads here)
};

// INSERT INTO main.T SELECT ... FROM from.T: same schema on both sides, columns by name.
void CopyRows(store::Database& db, const std::string& from, const Copy& c) {
  const auto cols = Columns(db, c.table);
  std::string names, values;
  for (const auto& col : cols) {
    names += (names.empty() ? "" : ", ") + col;
    std::string v = "s." + col;
    if (c.blank.count(col)) {
      v = "x''";
    } else if (c.remap && (col == "model_id" || col == "neighbour_id" || col == "scan_model_id")) {
      v = "(SELECT new_id FROM temp.model_map WHERE old_id = s." + col + ")";
    } else if (c.remap && (col == "instance_id" || col == "target_instance_id")) {
      v = "(SELECT new_id FROM temp.instance_map WHERE old_id = s." + col + ")";
    }
    values += (values.empty() ? "" : ", ") + v;
  }
  db.Exec(std::string("INSERT ") + (c.or_ignore ? "OR IGNORE " : "") + "INTO main." + c.table +
          " (" + names + ") SELECT " + values + " FROM " + from + "." + c.table + " AS s" +
          (c.where.empty() ? "" : " WHERE " + c.where));
}

void CopyAll(store::Database& db, const fs::path& file, const std::vector<Copy>& copies) {
  Attached src(db, file, "src");
  store::Transaction tx(db);
  for (const auto& c : copies) CopyRows(db, "src", c);
  tx.Commit();
}

// A new release file: migrated, its release row and viewpoints written.
store::ReleaseStore FreshRelease(const fs::path& local,
                                 const std::string& parameters_json,
                                 const std::string& sources_json) {
  RemoveDatabaseFiles(local);
  auto release = store::ReleaseStore::OpenForWriting(local);
  release.InitRelease(parameters_json, sources_json);
  std::vector<Eigen::Vector3d> dirs(ViewDirections().begin(), ViewDirections().end());
  release.EnsureViewpoints(dirs);
  return release;
}

void Seal(const fs::path& file) {
  store::Database db(file, store::Database::Mode::kReadWrite);
  db.Exec("PRAGMA journal_mode = DELETE");
}

// Builds `local` through a temporary name, so a file at `local` is always whole.
template <typename F>
void BuildThrough(const fs::path& local, F build) {
  const fs::path part = local.string() + ".part";
  build(part);
  Seal(part);
  fs::rename(part, local);
}

using Timings = std::map<std::string, std::pair<double, std::size_t>>;

void AddTimings(Timings& sum, const std::string& json) {
  const auto j = nlohmann::json::parse(json.empty() ? "{}" : json, nullptr, false);
  if (!j.is_object()) return;
  for (const auto& [stage, t] : j.items()) {
    if (!t.is_object()) continue;
    sum[stage].first += t.value("seconds", 0.0);
    sum[stage].second += t.value("models", std::size_t{0});
  }
}

std::string StageTimingsOf(store::Database& db, const std::string& sql) {
  auto st = db.Prepare(sql);
  return st.Step() && !st.IsNull(0) ? st.Text(0) : std::string("{}");
}

}  // namespace

void RemoveDatabaseFiles(const fs::path& file) {
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) fs::remove(file.string() + suffix);
}

void PublishShardFile(const fs::path& local, const fs::path& dest) {
  Seal(local);
  if (!dest.parent_path().empty()) fs::create_directories(dest.parent_path());
  const fs::path part = dest.parent_path() / ("." + dest.filename().string() + ".part");
  std::error_code ec;
  fs::rename(local, part, ec);
  if (ec) {  // another filesystem (the usual case: local disk to shared storage)
    fs::copy_file(local, part, fs::copy_options::overwrite_existing);
    fs::remove(local);
  }
  fs::rename(part, dest);
}

void GatherForCodebook(const std::vector<fs::path>& models_files,
                       const fs::path& local,
                       const std::string& parameters_json,
                       const std::string& sources_json) {
  BuildThrough(local, [&](const fs::path& part) {
    auto release = FreshRelease(part, parameters_json, sources_json);
    for (const auto& f : models_files)
      CopyAll(release.db(),
              f,
              {{"models"},
               {"model_stages"},
               {"rejects", "", false, true},
               {"views", "", false, false, {"image_png"}},
               {"view_features"}});
  });
}

void CopyWithCodebook(const fs::path& models_file,
                      const fs::path& codebook_file,
                      const fs::path& local) {
  BuildThrough(local, [&](const fs::path& part) {
    RemoveDatabaseFiles(part);
    fs::copy_file(models_file, part);
    store::Database db(part, store::Database::Mode::kReadWrite);
    CopyAll(db, codebook_file, {{"codebook"}});
  });
}

void GatherForPairs(const std::vector<fs::path>& bags_files,
                    const ShardSpec& shard,
                    const NeighbourOptions& neighbours,
                    bool with_priors,
                    const fs::path& local,
                    const std::string& parameters_json,
                    const std::string& sources_json) {
  const std::string own =
      "s.instance_id IN (SELECT instance_id FROM src.model_instances WHERE "
      "(model_id - 1) % " +
      std::to_string(shard.count) + " = " + std::to_string(shard.index) + ")";
  BuildThrough(local, [&](const fs::path& part) {
    auto release = FreshRelease(part, parameters_json, sources_json);
    auto& db = release.db();
    for (const auto& f : bags_files)
      CopyAll(db,
              f,
              {{"models"},
               {"model_instances"},
               {"model_stages"},
               {"rejects", "", false, true},
               {"views", "", false, false, {"image_png"}},
               {"view_bags"},
               {"grasps", own}});
    // The codebook (the priors stage's scans take the release's words): every bags file holds
    // the same one.
    if (!bags_files.empty()) CopyAll(db, bags_files.front(), {{"codebook"}});
    // Meshes only of the shard's models and the models they name as neighbours (what the
    // alignments and cross-tests load): the same lists the neighbours stage will compute.
    // The priors stage verifies its scans against every model: with it, every mesh.
    std::set<std::int64_t> needed;
    {
      const CandidateBags all = LoadCandidateBags(db);
      const NeighbourIndex index(all.ids, all.bags, neighbours);
      for (const auto id : all.ids) {
        if (with_priors) {
          needed.insert(id);
          continue;
        }
        if (!shard.Owns(id)) continue;
        needed.insert(id);
        for (const auto& m : index.Nearest(id)) needed.insert(m.model_id);
      }
    }
    db.Exec("CREATE TEMP TABLE needed_meshes (model_id INTEGER PRIMARY KEY)");
    {
      store::Transaction tx(db);
      auto ins = db.Prepare("INSERT INTO temp.needed_meshes VALUES (?1)");
      for (const auto id : needed) ins.Bind(1, id).Run();
      tx.Commit();
    }
    for (const auto& f : bags_files)
      CopyAll(db, f, {{"meshes", "s.model_id IN (SELECT model_id FROM temp.needed_meshes)"}});
    db.Exec("DROP TABLE temp.needed_meshes");
  });
}

void ExtractPairRows(const fs::path& pairs_local, const fs::path& rows) {
  Seal(pairs_local);  // read below without locks (immutable): no write-ahead log left beside it
  RemoveDatabaseFiles(rows);
  store::Database db(rows, store::Database::Mode::kCreate);
  Attached src(db, pairs_local, "src");
  const std::string stages = "('" + std::string(store::kNeighboursStage) + "', '" +
                             std::string(store::kCrossTestsStage) + "', '" +
                             std::string(store::kPriorsStage) + "')";
  store::Transaction tx(db);
  db.Exec("CREATE TABLE neighbours AS SELECT * FROM src.neighbours");
  db.Exec("CREATE TABLE crosstests AS SELECT * FROM src.crosstests");
  db.Exec("CREATE TABLE fit_priors AS SELECT * FROM src.fit_priors");
  db.Exec("CREATE TABLE model_stages AS SELECT * FROM src.model_stages WHERE stage IN " + stages);
  db.Exec("CREATE TABLE rejects AS SELECT * FROM src.rejects WHERE stage IN " + stages);
  db.Exec("CREATE TABLE stage_timings AS SELECT stage_timings_json FROM src.release");
  tx.Commit();
}

BuildReport MergeShardFiles(const std::vector<fs::path>& bags_files,
                            const fs::path& codebook_file,
                            const std::vector<fs::path>& pairs_files,
                            const std::string& parameters_json,
                            const std::string& sources_json,
                            const std::string& inputs_json,
                            int jobs,
                            const fs::path& local) {
  const auto start = std::chrono::steady_clock::now();
  BuildReport report;
  {
    auto release = FreshRelease(local, parameters_json, sources_json);
    store::RecordInputs(release.db(), inputs_json, HardwareJobs(), jobs);
    auto& db = release.db();
    // A single-machine build numbers models 1.. in source order and instances 1.. in model and
    // scale order; the plan's ids are in the same order with gaps where sources were rejected.
    std::vector<std::int64_t> models, instances;
    Timings timings;
    for (const auto& f : bags_files) {
      Attached src(db, f, "src");
      for (auto st = db.Prepare("SELECT model_id FROM src.models"); st.Step();)
        models.push_back(st.Int(0));
      for (auto st = db.Prepare("SELECT instance_id FROM src.model_instances"); st.Step();)
        instances.push_back(st.Int(0));
      AddTimings(timings, StageTimingsOf(db, "SELECT stage_timings_json FROM src.release"));
    }
    auto map_table = [&](const std::string& name, std::vector<std::int64_t>& ids) {
      std::sort(ids.begin(), ids.end());
      if (std::adjacent_find(ids.begin(), ids.end()) != ids.end())
        ThrowDatabase("merge: two shard files hold the same " + name +
                      " id (shards of two plans?)");
      db.Exec("CREATE TEMP TABLE " + name + "_map (old_id INTEGER PRIMARY KEY, new_id INTEGER)");
      store::Transaction tx(db);
      auto ins = db.Prepare("INSERT INTO temp." + name + "_map VALUES (?1, ?2)");
      for (std::size_t i = 0; i < ids.size(); ++i)
        ins.Bind(1, ids[i]).Bind(2, static_cast<std::int64_t>(i + 1)).Run();
      tx.Commit();
    };
    map_table("model", models);
    map_table("instance", instances);
    for (const auto& f : bags_files)
      CopyAll(db,
              f,
              {{"models", "", true},
               {"meshes", "", true},
               {"model_repairs", "", true},
               {"model_instances", "", true},
               {"views", "", true},
               {"view_features", "", true},
               {"view_bags", "", true},
               {"grasps", "", true},
               {"model_stages", "", true},
               {"rejects", "", true, true}});
    CopyAll(db, codebook_file, {{"codebook"}, {"model_stages", "s.stage = 'codebook'", true}});
    {
      Attached src(db, codebook_file, "src");
      Timings cb;
      AddTimings(cb, StageTimingsOf(db, "SELECT stage_timings_json FROM src.release"));
      if (cb.count("codebook")) timings["codebook"] = cb["codebook"];
    }
    for (const auto& f : pairs_files) {
      CopyAll(db,
              f,
              {{"neighbours", "", true},
               {"crosstests", "", true},
               {"fit_priors", "", true},
               {"model_stages", "", true},
               {"rejects", "", true, true}});
      Attached src(db, f, "src");
      AddTimings(timings, StageTimingsOf(db, "SELECT stage_timings_json FROM src.stage_timings"));
    }
    for (const auto& stage : AllStages())
      if (const auto t = timings.find(stage); t != timings.end())
        store::AddStageTiming(db, stage, t->second.first, t->second.second);
    db.Exec("DROP TABLE temp.model_map");
    db.Exec("DROP TABLE temp.instance_map");
    report.models_in_release = static_cast<std::size_t>(release.Count("models"));
    report.models_added = report.models_in_release;
    report.rejects = release.Rejects();
  }
  const auto problems = VerifyRelease(local);
  if (!problems.empty())
    ThrowDatabase("merge: the merged release " + local.string() + " is not valid (" +
                  std::to_string(problems.size()) + " problems; first: " + problems.front() + ")");
  report.timings.push_back({"merge", SecondsSince(start), report.models_in_release});
  report.complete = true;
  return report;
}

}  // namespace capgrasp::release
