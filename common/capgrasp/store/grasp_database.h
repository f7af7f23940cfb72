// A release loaded once for reading: models, meshes, instances, view records and bags,
// codebook and quantiser, grasps, and the parameters with the query options they imply. It is
// the one read side of a release for the server, the evaluations and the tools.
//
// Thread-safety: immutable after Load. Every member function is const and safe to call from
// any number of threads at once; nothing is loaded lazily and no database connection is kept.
// References returned stay valid for the database's lifetime (it is movable, not copyable).
//
// Errors: Load throws Error(kIo) for a missing file, Error(kDatabase) for a file that is not a
// release or holds inconsistent rows, and Error(kInvalidInput) naming the key of bad
// parameters (ReleaseParameters::FromJson). Accessors throw Error(kInvalidInput) naming the
// id or part asked for when the release does not hold it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "capgrasp/features/bag.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/geometry/mesh.h"
#include "capgrasp/store/fit_priors_store.h"
#include "capgrasp/store/grasps_store.h"
#include "capgrasp/store/neighbours_store.h"
#include "capgrasp/store/release_meta.h"
#include "capgrasp/store/release_parameters.h"
#include "capgrasp/store/release_store.h"

namespace capgrasp::store {

class GraspDatabase {
 public:
  // What to load besides models, instances, view records (without images), bags, codebook
  // and parameters, which are always loaded.
  struct Parts {
    bool meshes = true;        // every model's mesh (metres)
    bool grasps = true;        // every instance's grasps
    bool view_images = false;  // the 8-bit PNG of each view (ViewRecord::image_png)
  };

  static GraspDatabase Load(const std::filesystem::path& path, const Parts& parts);
  static GraspDatabase Load(const std::filesystem::path& path) { return Load(path, Parts{}); }

  GraspDatabase(GraspDatabase&&) noexcept = default;
  GraspDatabase& operator=(GraspDatabase&&) noexcept = default;
  GraspDatabase(const GraspDatabase&) = delete;
  GraspDatabase& operator=(const GraspDatabase&) = delete;
  ~GraspDatabase();

  const std::filesystem::path& path() const { return path_; }
  const ReleaseParameters& parameters() const { return parameters_; }
  // The release row: id (content hash of parameters and inputs), builder version, inputs,
  // per-stage timings.
  const ReleaseMeta& meta() const { return meta_; }
  // Rows of the crosstests table (0 before the crosstests stage).
  std::int64_t crosstest_count() const { return crosstest_count_; }
  // Every stored grasp's cross-test summary, by (instance, rank); empty before the crosstests
  // stage. Transfer: one grasp's, nullptr when it has none.
  const std::vector<GraspTransfer>& transfers() const { return transfers_; }
  const GraspTransfer* transfer(std::int64_t instance_id, int rank) const;
  // The hub correction's fit priors (fit_priors_store.h), by (scan model, omega, model); empty
  // before the priors stage.
  const std::vector<FitPriorRecord>& fit_priors() const { return fit_priors_; }
  // The options a scan's query cap needs to match this release (parameters().QueryOptions()).
  const QueryCapOptions& query_options() const { return query_options_; }

  // Every model, ids ascending.
  const std::vector<ModelRecord>& models() const { return models_; }
  const ModelRecord& model(std::int64_t model_id) const;
  // The model named `name_or_id`, or whose id it is (a decimal number); nullptr when none.
  const ModelRecord* FindModel(std::string_view name_or_id) const;
  const std::vector<RejectRecord>& rejects() const { return rejects_; }

  // Needs Parts::meshes.
  const Mesh& mesh(std::int64_t model_id) const;
  // The model's instances (one per scale), ids ascending.
  const std::vector<InstanceRecord>& instances(std::int64_t model_id) const;
  const InstanceRecord& instance(std::int64_t instance_id) const;
  // The model's view records by view index (empty when not rendered); image_png only with
  // Parts::view_images.
  const std::vector<ViewRecord>& views(std::int64_t model_id) const;
  // The model's 60 view bags by view index (empty when not bagged).
  const std::vector<Bag>& bags(std::int64_t model_id) const;
  // Needs Parts::grasps: one instance's grasps by rank (empty when none were found).
  const std::vector<StoredGrasp>& grasps(std::int64_t instance_id) const;

  bool has_codebook() const { return codebook_ != nullptr; }
  // Throw when the release has no codebook.
  const Codebook& codebook() const;
  const Quantiser& quantiser() const;

 private:
  struct ModelData {
    std::optional<Mesh> mesh;
    std::vector<InstanceRecord> instances;
    std::vector<ViewRecord> views;
    std::vector<Bag> bags;
  };
  GraspDatabase() = default;
  const ModelData& Data(std::int64_t model_id) const;

  std::filesystem::path path_;
  Parts parts_;
  ReleaseParameters parameters_;
  ReleaseMeta meta_;
  std::int64_t crosstest_count_ = 0;
  std::vector<GraspTransfer> transfers_;  // by (instance, rank)
  std::vector<FitPriorRecord> fit_priors_;
  QueryCapOptions query_options_;
  std::vector<ModelRecord> models_;
  std::vector<RejectRecord> rejects_;
  std::map<std::int64_t, std::size_t> model_index_;
  std::vector<ModelData> data_;  // parallel to models_
  std::map<std::int64_t, InstanceRecord> instances_;
  std::map<std::int64_t, std::vector<StoredGrasp>> grasps_;
  std::unique_ptr<const Codebook> codebook_;
  std::unique_ptr<const Quantiser> quantiser_;  // over *codebook_
};

}  // namespace capgrasp::store
