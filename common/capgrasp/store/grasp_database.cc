#include "capgrasp/store/grasp_database.h"

#include <algorithm>
#include <charconv>

#include "capgrasp/store/features_store.h"
#include "capgrasp/util/error.h"

namespace capgrasp::store {

GraspDatabase::~GraspDatabase() = default;

GraspDatabase GraspDatabase::Load(const std::filesystem::path& path, const Parts& parts) {
  auto release = ReleaseStore::OpenReadOnly(path);
  GraspDatabase db;
  db.path_ = path;
  db.parts_ = parts;
  const std::optional<std::string> parameters = release.ParametersJson();
  if (!parameters) ThrowDatabase(path.string() + ": no release row (not built by capgrasp-build)");
  db.parameters_ = ReleaseParameters::FromJson(*parameters);
  db.query_options_ = db.parameters_.QueryOptions();
  db.meta_ = LoadReleaseMeta(release.db());
  db.transfers_ = LoadGraspTransfers(release.db());
  db.fit_priors_ = LoadFitPriors(release.db());
  // Every cross-test row belongs to one grasp's summary.
  for (const GraspTransfer& t : db.transfers_) db.crosstest_count_ += t.tested;
  db.models_ = release.Models();
  db.rejects_ = release.Rejects();
  std::map<std::int64_t, std::vector<ViewBag>> bags = LoadAllViewBags(release.db());
  int bag_bits = -1;
  for (std::size_t i = 0; i < db.models_.size(); ++i) {
    const ModelRecord& m = db.models_[i];
    db.model_index_[m.model_id] = i;
    ModelData d;
    if (parts.meshes) d.mesh = release.LoadMesh(m.model_id);
    d.instances = release.Instances(m.model_id);
    for (const auto& inst : d.instances) db.instances_[inst.instance_id] = inst;
    d.views = release.Views(m.model_id, parts.view_images);
    if (auto it = bags.find(m.model_id); it != bags.end()) {
      d.bags.resize(kNumViews);
      std::vector<bool> seen(kNumViews, false);
      for (auto& vb : it->second) {
        if (vb.view_index < 0 || vb.view_index >= kNumViews || seen[vb.view_index])
          ThrowDatabase(path.string() + ": model " + std::to_string(m.model_id) +
                        " has a bag for view " + std::to_string(vb.view_index));
        if (bag_bits < 0) bag_bits = vb.bag.num_bits();
        if (vb.bag.num_bits() != bag_bits)
          ThrowDatabase(path.string() + ": model " + std::to_string(m.model_id) + " has bags of " +
                        std::to_string(vb.bag.num_bits()) + " bits, others " +
                        std::to_string(bag_bits));
        seen[vb.view_index] = true;
        d.bags[vb.view_index] = std::move(vb.bag);
      }
      for (int v = 0; v < kNumViews; ++v)
        if (!seen[v])
          ThrowDatabase(path.string() + ": model " + std::to_string(m.model_id) +
                        " lacks the bag of view " + std::to_string(v));
    }
    if (parts.grasps) {
      for (const auto& inst : d.instances) db.grasps_[inst.instance_id];
      for (auto& g : LoadModelGrasps(release.db(), m.model_id))
        db.grasps_[g.instance_id].push_back(std::move(g));
    }
    db.data_.push_back(std::move(d));
  }
  if (std::optional<Codebook> codebook = LoadCodebook(release.db())) {
    db.codebook_ = std::make_unique<const Codebook>(std::move(*codebook));
    db.quantiser_ = std::make_unique<const Quantiser>(*db.codebook_);
    if (bag_bits >= 0 && bag_bits != db.quantiser_->size())
      ThrowDatabase(path.string() + ": bags of " + std::to_string(bag_bits) +
                    " bits, codebook of " + std::to_string(db.quantiser_->size()) + " words");
  }
  return db;
}

const GraspDatabase::ModelData& GraspDatabase::Data(std::int64_t model_id) const {
  const auto it = model_index_.find(model_id);
  if (it == model_index_.end())
    ThrowInvalid(path_.string() + ": no model with id " + std::to_string(model_id));
  return data_[it->second];
}

const ModelRecord& GraspDatabase::model(std::int64_t model_id) const {
  Data(model_id);  // throws naming the id
  return models_[model_index_.at(model_id)];
}

const ModelRecord* GraspDatabase::FindModel(std::string_view name_or_id) const {
  for (const auto& m : models_)
    if (m.name == name_or_id) return &m;
  std::int64_t id = 0;
  const char* end = name_or_id.data() + name_or_id.size();
  if (auto [p, ec] = std::from_chars(name_or_id.data(), end, id);
      ec == std::errc() && p == end && model_index_.count(id))
    return &models_[model_index_.at(id)];
  return nullptr;
}

const Mesh& GraspDatabase::mesh(std::int64_t model_id) const {
  const ModelData& d = Data(model_id);
  if (!d.mesh) ThrowInvalid(path_.string() + ": meshes not loaded (GraspDatabase::Parts::meshes)");
  return *d.mesh;
}

const std::vector<InstanceRecord>& GraspDatabase::instances(std::int64_t model_id) const {
  return Data(model_id).instances;
}

const InstanceRecord& GraspDatabase::instance(std::int64_t instance_id) const {
  const auto it = instances_.find(instance_id);
  if (it == instances_.end())
    ThrowInvalid(path_.string() + ": no instance with id " + std::to_string(instance_id));
  return it->second;
}

const std::vector<ViewRecord>& GraspDatabase::views(std::int64_t model_id) const {
  return Data(model_id).views;
}

const std::vector<Bag>& GraspDatabase::bags(std::int64_t model_id) const {
  return Data(model_id).bags;
}

const std::vector<StoredGrasp>& GraspDatabase::grasps(std::int64_t instance_id) const {
  if (!parts_.grasps)
    ThrowInvalid(path_.string() + ": grasps not loaded (GraspDatabase::Parts::grasps)");
  const auto it = grasps_.find(instance_id);
  if (it == grasps_.end())
    ThrowInvalid(path_.string() + ": no instance with id " + std::to_string(instance_id));
  return it->second;
}

const GraspTransfer* GraspDatabase::transfer(std::int64_t instance_id, int rank) const {
  const auto it = std::lower_bound(transfers_.begin(),
                                   transfers_.end(),
                                   std::pair{instance_id, rank},
                                   [](const GraspTransfer& t, const auto& key) {
                                     return std::pair{t.instance_id, t.rank} < key;
                                   });
  if (it == transfers_.end() || it->instance_id != instance_id || it->rank != rank) return nullptr;
  return &*it;
}

const Codebook& GraspDatabase::codebook() const {
  if (!codebook_) ThrowInvalid(path_.string() + ": the release has no codebook");
  return *codebook_;
}

const Quantiser& GraspDatabase::quantiser() const {
  if (!quantiser_) ThrowInvalid(path_.string() + ": the release has no codebook");
  return *quantiser_;
}

}  // namespace capgrasp::store
