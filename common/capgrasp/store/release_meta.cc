#include "capgrasp/store/release_meta.h"

#include <nlohmann/json.hpp>

#include "capgrasp/util/error.h"
#include "capgrasp/util/sha256.h"

namespace capgrasp::store {

std::string RecordInputs(Database& db, const std::string& given_json, int cores, int jobs) {
  std::string parameters, stored;
  {
    auto st = db.Prepare("SELECT parameters_json, COALESCE(inputs_json, '[]') FROM release");
    if (!st.Step()) ThrowDatabase(db.path().string() + ": no release row");
    parameters = st.Text(0);
    stored = st.Text(1);
  }
  auto merged = nlohmann::json::parse(stored, nullptr, false);
  if (!merged.is_array()) ThrowDatabase(db.path().string() + ": release.inputs_json is not a list");
  const auto given = nlohmann::json::parse(given_json);
  for (const auto& g : given) {
    bool found = false;
    for (auto& m : merged) {
      if (m.value("path", "") != g.value("path", "")) continue;
      found = true;
      if (m.value("sha256", "") == g.value("sha256", "")) continue;
      // A grown collection (new mesh files) resumes and ingests them; a mesh file whose
      // content changed under the same name would silently differ from its stored model.
      const auto old_files = m.value("file_sha256", nlohmann::json::object());
      const auto new_files = g.value("file_sha256", nlohmann::json::object());
      std::string changed;
      for (const auto& [name, hash] : new_files.items())
        if (old_files.contains(name) && old_files[name] != hash)
          changed += (changed.empty() ? "" : ", ") + name;
      if (!changed.empty() || (old_files.empty() && new_files.empty()))
        ThrowInvalid(db.path().string() + ": input " + g.value("path", "") +
                     " changed since this release was built from it (" +
                     (changed.empty() ? "content sha256 " + m.value("sha256", "") + ", now " +
                                            g.value("sha256", "")
                                      : "changed: " + changed) +
                     "); build into a new --out");
      m = g;  // new files only: record the grown input
    }
    if (!found) merged.push_back(g);
  }
  const std::string inputs = merged.dump();
  const std::string id = Sha256Hex(parameters + "\n" + inputs);
  db.Prepare("UPDATE release SET inputs_json = ?1, release_id = ?2, cores = ?3, jobs = ?4")
      .Bind(1, inputs)
      .Bind(2, id)
      .Bind(3, cores)
      .Bind(4, jobs)
      .Run();
  return id;
}

void AddStageTiming(Database& db, const std::string& stage, double seconds, std::size_t models) {
  std::string stored;
  {
    auto st = db.Prepare("SELECT COALESCE(stage_timings_json, '{}') FROM release");
    if (!st.Step()) ThrowDatabase(db.path().string() + ": no release row");
    stored = st.Text(0);
  }
  auto j = nlohmann::ordered_json::parse(stored, nullptr, false);
  if (!j.is_object()) j = nlohmann::ordered_json::object();
  auto& s = j[stage];
  if (!s.is_object()) s = nlohmann::ordered_json::object();
  s["seconds"] = s.value("seconds", 0.0) + seconds;
  s["models"] = s.value("models", std::size_t{0}) + models;
  s["runs"] = s.value("runs", 0) + 1;
  db.Prepare("UPDATE release SET stage_timings_json = ?1").Bind(1, j.dump()).Run();
}

ReleaseMeta LoadReleaseMeta(Database& db) {
  auto st = db.Prepare(
      "SELECT COALESCE(release_id, ''), builder_version, parameters_json, "
      "COALESCE(inputs_json, '[]'), COALESCE(stage_timings_json, '{}'), COALESCE(cores, 0), "
      "COALESCE(jobs, 0) FROM release");
  if (!st.Step()) ThrowDatabase(db.path().string() + ": no release row");
  ReleaseMeta m;
  m.release_id = st.Text(0);
  m.builder_version = st.Text(1);
  m.parameters_json = st.Text(2);
  m.inputs_json = st.Text(3);
  m.stage_timings_json = st.Text(4);
  m.cores = static_cast<int>(st.Int(5));
  m.jobs = static_cast<int>(st.Int(6));
  return m;
}

}  // namespace capgrasp::store
