// The online pipeline's view of a release file: what it reads, behind one small interface so
// that the store underneath can change without the pipeline noticing. Everything returned is a
// value. ReleaseFile (the implementation over store/) serialises its one read-only SQLite
// connection with a mutex: any number of threads may call it; cold reads wait for each other.
// QueryOptionsForRelease turns the release's recorded build parameters into the query-cap
// options that make a scan's descriptor comparable with the release's (same framing, canonical
// view and SIFT options); a release that records none gets the defaults, said in `note`.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "capgrasp/features/bag.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/geometry/mesh.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/query/scan_cap.h"
#include "capgrasp/store/fit_priors_store.h"
#include "capgrasp/store/grasps_store.h"
#include "capgrasp/store/neighbours_store.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp::plan {

struct InstanceInfo {
  std::int64_t instance_id = 0;
  double scale = 1.0;
  double sphere_radius_m = 0;  // bounding sphere at this scale
};

// One model as the pipeline needs it without its mesh: statistics, instances, the 60 view
// directions (the builder's lattice, turned for a rotated release) and their bags.
struct ModelInfo {
  std::int64_t model_id = 0;
  std::string name;
  std::string class_name;  // empty when the release has no class for it
  MeshStats stats;
  std::vector<InstanceInfo> instances;  // by scale ascending
  std::vector<Eigen::Vector3d> view_directions;
  std::vector<Bag> view_bags;
};

struct ReleaseSummary {
  std::string release_id;  // stable for a file's content: hash of creation time and parameters
  std::string builder_version;
  std::string created_at;
  std::string parameters_json;
  std::string hand = "barrett";
  double mu = 0.5;
  std::int64_t grasps = 0;
  std::int64_t stored_crosstests = 0;  // 0 until the release stores cross-tests
};

class ReleaseReader {
 public:
  virtual ~ReleaseReader() = default;
  virtual ReleaseSummary Summary() = 0;
  // Every model with its views and bags, ids ascending. Throws Error(kInvalidInput) naming the
  // model when one lacks its views or bags (an incomplete release cannot be served).
  virtual std::vector<ModelInfo> Models() = 0;
  virtual std::optional<Codebook> LoadCodebook() = 0;
  virtual Mesh LoadMesh(std::int64_t model_id) = 0;
  virtual std::vector<store::StoredGrasp> LoadModelGrasps(std::int64_t model_id) = 0;
  // Every stored grasp's cross-test summary by (instance, rank); empty when the release stores
  // none (the pipeline then cross-tests live).
  virtual std::vector<store::GraspTransfer> LoadGraspTransfers() { return {}; }
  // The hub correction's fit priors (store/fit_priors_store.h); empty when the release stores
  // none (its priors stage has not run: the pipeline then ranks without the correction).
  virtual std::vector<store::FitPriorRecord> LoadFitPriors() { return {}; }
  // The viewer's cold reads, read from the file on each call (not kept in memory): a model's
  // 8-bit view PNGs by view index (empty when it has none), its stored neighbours (nearest
  // first; empty before the neighbours stage) and its grasps' cross-tests (empty before the
  // crosstests stage).
  virtual std::vector<std::vector<std::uint8_t>> LoadViewImages(std::int64_t /*model_id*/) {
    return {};
  }
  virtual std::vector<store::NeighbourRecord> LoadNeighbours(std::int64_t /*model_id*/) {
    return {};
  }
  virtual std::vector<store::CrossTestRecord> LoadCrossTests(std::int64_t /*model_id*/) {
    return {};
  }
};

// The reader over store/ (release_store.h, features_store.h, grasps_store.h).
std::unique_ptr<ReleaseReader> OpenReleaseFile(const std::filesystem::path& path);

QueryCapOptions QueryOptionsForRelease(const std::string& parameters_json, std::string* note);

}  // namespace capgrasp::plan
