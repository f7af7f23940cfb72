#include "capgrasp/plan/release_reader.h"

#include <algorithm>

#include "capgrasp/store/grasp_database.h"
#include "capgrasp/store/neighbours_store.h"
#include "capgrasp/store/release_parameters.h"
#include "capgrasp/util/error.h"

namespace capgrasp::plan {
namespace {

// The reader over the one read side of a release (store::GraspDatabase): everything is loaded
// once and immutable, so those calls do not lock. The viewer's cold reads (view images,
// neighbours, cross-tests) go through one read-only connection opened on first use, behind a
// mutex.
class ReleaseFile final : public ReleaseReader {
 public:
  explicit ReleaseFile(const std::filesystem::path& path)
      : path_(path), db_(store::GraspDatabase::Load(path)) {}

  ReleaseSummary Summary() override {
    ReleaseSummary s;
    const store::ReleaseMeta& meta = db_.meta();
    s.release_id = meta.release_id;
    s.builder_version = meta.builder_version;
    s.created_at = meta.created_at;
    s.parameters_json = meta.parameters_json;
    s.hand = db_.parameters().grasps.hand;
    s.mu = db_.parameters().grasps.mu;
    for (const auto& m : db_.models())
      for (const auto& i : db_.instances(m.model_id))
        s.grasps += static_cast<std::int64_t>(db_.grasps(i.instance_id).size());
    s.stored_crosstests = db_.crosstest_count();
    return s;
  }

  std::vector<ModelInfo> Models() override {
    std::vector<ModelInfo> out;
    for (const store::ModelRecord& r : db_.models()) {
      ModelInfo m;
      m.model_id = r.model_id;
      m.name = r.name;
      m.class_name = r.class_name.value_or("");
      m.stats = r.stats;
      for (const store::InstanceRecord& i : db_.instances(r.model_id))
        m.instances.push_back({i.instance_id, i.scale, i.sphere_radius_m});
      std::sort(m.instances.begin(),
                m.instances.end(),
                [](const InstanceInfo& a, const InstanceInfo& b) { return a.scale < b.scale; });
      const std::string who = "release " + path_.string() + ": model " +
                              std::to_string(r.model_id) + " '" + r.name + "'";
      const auto& views = db_.views(r.model_id);
      if (views.size() != static_cast<std::size_t>(kNumViews))
        ThrowInvalid(who + " has " + std::to_string(views.size()) +
                     " views, not 60 (capgrasp-build --stages render)");
      m.view_directions.assign(kNumViews, Eigen::Vector3d::Zero());
      for (const auto& v : views) m.view_directions.at(v.view_index) = v.direction;
      const auto& bags = db_.bags(r.model_id);
      if (bags.empty()) ThrowInvalid(who + " has no view bags (capgrasp-build --stages bags)");
      m.view_bags = bags;
      out.push_back(std::move(m));
    }
    return out;
  }

  std::optional<Codebook> LoadCodebook() override {
    if (!db_.has_codebook()) return std::nullopt;
    return db_.codebook();
  }
  Mesh LoadMesh(std::int64_t model_id) override { return db_.mesh(model_id); }
  std::vector<store::StoredGrasp> LoadModelGrasps(std::int64_t model_id) override {
    std::vector<store::StoredGrasp> out;
    for (const auto& i : db_.instances(model_id))
      for (const auto& g : db_.grasps(i.instance_id)) out.push_back(g);
    return out;
  }
  std::vector<store::GraspTransfer> LoadGraspTransfers() override { return db_.transfers(); }
  std::vector<store::FitPriorRecord> LoadFitPriors() override { return db_.fit_priors(); }

  std::vector<std::vector<std::uint8_t>> LoadViewImages(std::int64_t model_id) override {
    std::lock_guard lock(mutex_);
    std::vector<std::vector<std::uint8_t>> out;
    for (store::ViewRecord& v : Store().Views(model_id, true)) {
      if (v.view_index < 0 || v.view_index >= kNumViews) continue;  // not one of the 60
      if (v.view_index >= static_cast<int>(out.size())) out.resize(v.view_index + 1);
      out[v.view_index] = std::move(v.image_png);
    }
    return out;
  }
  std::vector<store::NeighbourRecord> LoadNeighbours(std::int64_t model_id) override {
    std::lock_guard lock(mutex_);
    if (!HasTable("neighbours")) return {};
    return store::LoadNeighbours(Store().db(), model_id);
  }
  std::vector<store::CrossTestRecord> LoadCrossTests(std::int64_t model_id) override {
    std::lock_guard lock(mutex_);
    if (!HasTable("crosstests")) return {};
    return store::LoadCrossTests(Store().db(), model_id);
  }

 private:
  store::ReleaseStore& Store() {  // mutex_ held
    if (!store_) store_.emplace(store::ReleaseStore::OpenReadOnly(path_));
    return *store_;
  }
  bool HasTable(const std::string& name) {  // mutex_ held; a release before schema 005 has none
    auto st = Store().db().Prepare(
        "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = ?");
    st.Bind(1, name);
    return st.Step() && st.Int(0) > 0;
  }

  std::filesystem::path path_;
  const store::GraspDatabase db_;
  std::mutex mutex_;
  std::optional<store::ReleaseStore> store_;
};

}  // namespace

std::unique_ptr<ReleaseReader> OpenReleaseFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    ThrowIo("release " + path.string() + ": no such file");
  return std::make_unique<ReleaseFile>(path);
}

QueryCapOptions QueryOptionsForRelease(const std::string& parameters_json, std::string* note) {
  QueryCapOptions o = store::ReleaseParameters::FromJson(parameters_json).QueryOptions();
  if (note) *note = "framing " + std::string(FramingName(o.framing));
  o.Validate();
  return o;
}

}  // namespace capgrasp::plan
