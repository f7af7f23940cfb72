// Typed reads and writes of the grasps table (schema/003_grasps.sql): the planned grasps of
// each model instance. One model's grasps (all its instances) are written in one transaction
// together with its "grasps" stage mark; a rerun for the same model replaces them.
// Free functions over a Database used by one thread at a time (see sqlite.h); blobs are
// checked against their count columns on load (Error(kDatabase) naming the row).
#pragma once

#include <cstdint>
#include <vector>

#include "capgrasp/grasp/planner.h"
#include "capgrasp/store/sqlite.h"

namespace capgrasp::store {

inline constexpr const char* kGraspsStage = "grasps";

struct StoredGrasp {
  std::int64_t instance_id = 0;
  int rank = 0;
  PlannedGrasp grasp;  // pose, pre-grasp, final DOFs and joints, breakaway, contacts, quality
};

// Replaces the grasps of every instance of `model_id` with `grasps` (each naming one of the
// model's instances; ranks distinct per instance) and marks the model's "grasps" stage.
// Throws Error(kInvalidInput) for an instance of another model or inconsistent sizes.
void InsertGrasps(Database& db,
                  std::int64_t model_id,
                  const std::vector<StoredGrasp>& grasps,
                  double seconds);
// One instance's grasps by rank (empty when none).
std::vector<StoredGrasp> LoadGrasps(Database& db, std::int64_t instance_id);
// Every instance's grasps of one model, by instance id then rank.
std::vector<StoredGrasp> LoadModelGrasps(Database& db, std::int64_t model_id);

}  // namespace capgrasp::store
