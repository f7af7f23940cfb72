// The release row's identity and reproduction columns (schema/005_complete_release.sql):
// inputs by canonical path and content hash, the release id, per-stage timings summed over the
// runs that built the release, and the machine's cores. Free functions over a Database used by
// one thread at a time (see sqlite.h).
#pragma once

#include <cstdint>
#include <string>

#include "capgrasp/store/sqlite.h"

namespace capgrasp::store {

// Merges `given` (a JSON array of {"path", "sha256", "file_sha256": {name: hex}, ...} objects)
// into the stored inputs: an input already recorded under the same canonical path either has
// the same content hash, or only new files (a grown collection: the entry is replaced), else
// Error(kInvalidInput) naming the input and its changed files; new inputs are appended. Then sets
// release_id = SHA-256 of parameters_json and the merged inputs_json, and cores and jobs.
// Returns the release id.
std::string RecordInputs(Database& db, const std::string& given_json, int cores, int jobs);

// Adds one run of `stage` (wall seconds, models done) to release.stage_timings_json.
void AddStageTiming(Database& db, const std::string& stage, double seconds, std::size_t models);

struct ReleaseMeta {
  std::string release_id, builder_version, parameters_json, inputs_json, stage_timings_json;
  int cores = 0, jobs = 0;
};
// Throws Error(kDatabase) when the release row is missing.
ReleaseMeta LoadReleaseMeta(Database& db);

}  // namespace capgrasp::store
