// What the online pipeline keeps of a release while it serves: GraspRelease, loaded once and
// never changed (models without meshes, the codebook's quantiser, the query options that match
// the release, one eq. 1 search index per standard solid angle, the hub correction's fit priors
// per solid angle when the release stores them, the hand), and ModelCache, the
// models prepared for alignment and grasp tests (mesh, surface samples, k-d tree, Embree scene,
// stored grasps), prepared on demand within a memory budget and evicted least recently used.
// An aligner model is a few MB, so a release of 10,000 models does not fit in memory at once.
// Thread-safety: a GraspRelease is immutable, concurrent const calls are safe. ModelCache::Get
// may be called from any number of threads: a model is prepared once (callers asking for a
// model being prepared wait for it), and a PreparedModel stays valid for as long as a caller
// holds it, even after eviction.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "capgrasp/align/aligner.h"
#include "capgrasp/align/fit_priors.h"
#include "capgrasp/features/bag.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/grasp/autograsp.h"
#include "capgrasp/hand/hand_model.h"
#include "capgrasp/plan/release_reader.h"
#include "capgrasp/query/scan_cap.h"
#include "capgrasp/views/embree_scene.h"

namespace capgrasp::plan {

class GraspRelease {
 public:
  // Reads the summary, models, codebook and bags; builds the search indexes. Throws
  // Error(kInvalidInput) for a release without a codebook, bags or models.
  explicit GraspRelease(std::unique_ptr<ReleaseReader> reader);

  const ReleaseSummary& summary() const { return summary_; }
  const std::vector<ModelInfo>& models() const { return models_; }
  // nullptr when the release has no such model.
  const ModelInfo* FindModel(std::int64_t model_id) const;
  // Index into models() of the i-th entry of every CapIndex.
  const CapIndex& Index(SolidAngle omega) const { return indexes_.at(static_cast<int>(omega)); }
  const Quantiser& quantiser() const { return *quantiser_; }
  // The stored fit priors of scans at `omega`, over indices into models() (the scan model's too);
  // nullptr when the release stores none there (align/fit_priors.h).
  const align::FitPriors* Priors(SolidAngle omega) const;
  const QueryCapOptions& query_options() const { return query_options_; }
  const std::string& query_options_note() const { return query_options_note_; }
  const HandModel& hand() const { return *hand_; }
  // The stored cross-test summary of grasp (instance, rank); nullptr when it has none.
  const store::GraspTransfer* Transfer(std::int64_t instance_id, int rank) const;
  // Whether the release stores cross-tests (its crosstests stage ran).
  bool has_stored_crosstests() const { return !transfers_.empty(); }
  // Cold reads (meshes, grasps): serialised by the reader.
  ReleaseReader& reader() const { return *reader_; }

 private:
  std::unique_ptr<ReleaseReader> reader_;
  ReleaseSummary summary_;
  std::vector<ModelInfo> models_;
  std::map<std::int64_t, std::size_t> by_id_;
  std::optional<Quantiser> quantiser_;
  QueryCapOptions query_options_;
  std::string query_options_note_;
  std::vector<CapIndex> indexes_;         // by SolidAngle
  std::vector<align::FitPriors> priors_;  // by SolidAngle (empty: none stored)
  std::optional<HandModel> hand_;
  std::map<std::pair<std::int64_t, int>, store::GraspTransfer> transfers_;
};

// One model instance's grasps and, built on first use, its object for the static analysis.
struct PreparedInstance {
  InstanceInfo info;
  std::vector<store::StoredGrasp> grasps;  // by rank
};

struct PreparedModel {
  const ModelInfo* info = nullptr;
  align::AlignModel align;  // at scale 1.0
  std::vector<PreparedInstance> instances;
  std::size_t resident_bytes = 0;  // estimate: meshes, samples, index, Embree scene, grasps
  double prepare_seconds = 0;
  // The static analysis's object of instances[i] (collision BVH), built on first use.
  const GraspObject& Object(std::size_t i) const;

 private:
  mutable std::vector<std::unique_ptr<std::once_flag>> object_once_;
  mutable std::vector<std::unique_ptr<GraspObject>> objects_;
  friend class ModelCache;
};

struct ModelCacheStats {
  std::int64_t hits = 0, misses = 0, evictions = 0;
  std::size_t resident_models = 0;
  std::size_t resident_bytes = 0;
  std::size_t budget_bytes = 0;
  double cold_seconds_total = 0;  // preparation time over all misses
  double cold_seconds_max = 0;
};

class ModelCache {
 public:
  // budget_bytes: the prepared models kept at most (at least one is always kept).
  ModelCache(const GraspRelease& release, std::size_t budget_bytes);
  ~ModelCache();
  ModelCache(const ModelCache&) = delete;
  ModelCache& operator=(const ModelCache&) = delete;

  // The prepared model; prepares it (reads mesh and grasps, builds the aligner model) on a
  // miss. Throws Error(kInvalidInput) for an id not in the release.
  std::shared_ptr<const PreparedModel> Get(std::int64_t model_id);
  // Prepares models in release order until the budget is full or *cancel is set; returns how
  // many.
  std::size_t Prewarm(const std::atomic<bool>* cancel = nullptr);
  ModelCacheStats Stats() const;
  // The process's Embree device (the models' scenes): thread-safe.
  const EmbreeDevice& device() const { return *device_; }

 private:
  std::shared_ptr<const PreparedModel> Prepare(const ModelInfo& info) const;
  void EvictOverBudget();  // mutex_ held

  const GraspRelease& release_;
  std::size_t budget_bytes_;
  std::unique_ptr<EmbreeDevice> device_;
  mutable std::mutex mutex_;
  std::condition_variable prepared_;
  struct Slot {
    std::shared_ptr<const PreparedModel> model;  // null while being prepared
    std::list<std::int64_t>::iterator lru;
  };
  std::map<std::int64_t, Slot> slots_;
  std::list<std::int64_t> lru_;  // most recently used first
  ModelCacheStats stats_;
};

}  // namespace capgrasp::plan
