// Typed reads and writes of the complete release's tables (schema/005_complete_release.sql):
// each model's neighbours with their alignments ("neighbours" stage) and the cross-tests of its
// grasps on them ("crosstests" stage). One model's rows of a stage are written in one
// transaction together with its stage mark; a rerun for the same model replaces them.
// Free functions over a Database used by one thread at a time (see sqlite.h); blobs are checked
// against their sizes on load (Error(kDatabase) naming the row).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "capgrasp/store/sqlite.h"

namespace capgrasp::store {

inline constexpr const char* kNeighboursStage = "neighbours";
inline constexpr const char* kCrossTestsStage = "crosstests";

// Crosstest state beyond ClosureState's 0..3: the hand collides where the test starts.
inline constexpr int kStartCollides = 4;

// A pose as the 7 float64 of the schema (translation, quaternion w x y z) and back; the load
// throws Error(kDatabase) naming `what` for a blob of another size or a non-unit quaternion.
std::vector<std::uint8_t> PoseBlob(const Eigen::Isometry3d& pose);
Eigen::Isometry3d PoseFromBlob(const std::vector<std::uint8_t>& bytes, const std::string& what);

struct NeighbourRecord {
  std::int64_t model_id = 0;
  int rank = 0;  // 0 = nearest
  std::int64_t neighbour_id = 0;
  double distance = 1;
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();  // neighbour frame -> model frame
  double residual_m = 0;
  double inlier_fraction = 0;
};

struct CrossTestRecord {
  std::int64_t instance_id = 0;  // the grasp's instance
  int rank = 0;                  // the grasp's rank
  std::int64_t target_instance_id = 0;
  int neighbour_rank = 0;
  int state = 0;  // ClosureState value or kStartCollides
  double epsilon = 0;
  int num_contacts = 0;
  double approach_m = 0;
  int direct_state = 0;
  double direct_epsilon = 0;
  bool operator==(const CrossTestRecord&) const = default;
};

// Replaces the neighbours of `model_id` and marks its "neighbours" stage. Throws
// Error(kInvalidInput) for a row of another model, the model itself as a neighbour, or ranks
// that are not 0..n-1.
void InsertNeighbours(Database& db,
                      std::int64_t model_id,
                      const std::vector<NeighbourRecord>& neighbours,
                      double seconds);
// Nearest first (empty when none).
std::vector<NeighbourRecord> LoadNeighbours(Database& db, std::int64_t model_id);

// Replaces the cross-tests of every grasp of `model_id` and marks its "crosstests" stage.
// Throws Error(kInvalidInput) for a grasp instance of another model.
void InsertCrossTests(Database& db,
                      std::int64_t model_id,
                      const std::vector<CrossTestRecord>& tests,
                      double seconds);
// Every cross-test of one model's grasps, by (instance, rank, target instance).
std::vector<CrossTestRecord> LoadCrossTests(Database& db, std::int64_t model_id);

// What one stored grasp's cross-tests say (the grasp_transfer view): target instances tested,
// how many it closed on, and the mean epsilon where it closed (0 when it closed on none).
struct GraspTransfer {
  std::int64_t instance_id = 0;
  int rank = 0;
  int tested = 0;
  int closed_on = 0;
  double mean_epsilon = 0;
};
// Every grasp that has cross-tests, by (instance, rank); empty for a release before schema 005
// or before its crosstests stage ran.
std::vector<GraspTransfer> LoadGraspTransfers(Database& db);

// Marks `stage` done for `model_id` (in the caller's transaction, if any).
void MarkStage(Database& db, std::int64_t model_id, const char* stage, double seconds);

}  // namespace capgrasp::store
