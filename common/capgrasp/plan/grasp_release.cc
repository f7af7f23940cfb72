#include "capgrasp/plan/grasp_release.h"

#include <algorithm>

#include "capgrasp/util/error.h"

namespace capgrasp::plan {
namespace {

using Clock = std::chrono::steady_clock;

std::size_t MeshBytes(const Mesh& m) {
  return m.vertices.size() * sizeof(Eigen::Vector3f) + m.triangles.size() * sizeof(Eigen::Vector3i);
}

// Resident size of a prepared model, from its containers: the mesh (held by the surface and
// by the aligner's copy), samples and normals, the k-d tree (about two indices and a box per
// sample), the Embree scene (BVH and vertex copy: about 2 x the mesh), the grasps.
std::size_t EstimateBytes(const PreparedModel& m, const Mesh& mesh) {
  std::size_t bytes = 4 * MeshBytes(mesh);
  bytes += m.align.samples.size() * (2 * sizeof(Eigen::Vector3d) + 48);
  bytes += (m.align.view_bags.size() + 1) * 64 * sizeof(std::uint64_t);
  for (const PreparedInstance& i : m.instances)
    for (const store::StoredGrasp& g : i.grasps)
      bytes += sizeof(g) + g.grasp.result.contacts.size() * sizeof(HandContact) + 512;
  return bytes;
}

}  // namespace

GraspRelease::GraspRelease(std::unique_ptr<ReleaseReader> reader) : reader_(std::move(reader)) {
  summary_ = reader_->Summary();
  models_ = reader_->Models();
  if (models_.empty()) ThrowInvalid("the release holds no models");
  for (std::size_t i = 0; i < models_.size(); ++i) by_id_[models_[i].model_id] = i;
  const std::optional<Codebook> codebook = reader_->LoadCodebook();
  if (!codebook) ThrowInvalid("the release has no codebook (capgrasp-build --stages all)");
  quantiser_.emplace(*codebook);
  query_options_ = QueryOptionsForRelease(summary_.parameters_json, &query_options_note_);
  const int bits = models_.front().view_bags.front().num_bits();
  for (SolidAngle omega : kStandardSolidAngles) {
    CapIndex index(bits);
    for (const ModelInfo& m : models_) index.Add(MakeCapSet(m.view_bags, omega));
    indexes_.push_back(std::move(index));
  }
  priors_.resize(kStandardSolidAngles.size());
  for (const store::FitPriorRecord& r : reader_->LoadFitPriors()) {
    const auto scan = by_id_.find(r.scan_model_id), model = by_id_.find(r.model_id);
    if (scan == by_id_.end() || model == by_id_.end())
      ThrowDatabase("fit_priors: a row names model " +
                    std::to_string(scan == by_id_.end() ? r.scan_model_id : r.model_id) +
                    ", which the release does not hold");
    priors_[static_cast<std::size_t>(r.omega)].AddSums(
        static_cast<int>(scan->second),
        static_cast<int>(model->second),
        {.sum = r.score_sum, .sum2 = r.score_sum2, .count = r.scans});
  }
  hand_.emplace(LoadHand(summary_.hand));
  for (const store::GraspTransfer& t : reader_->LoadGraspTransfers())
    transfers_[{t.instance_id, t.rank}] = t;
}

const store::GraspTransfer* GraspRelease::Transfer(std::int64_t instance_id, int rank) const {
  auto it = transfers_.find({instance_id, rank});
  return it == transfers_.end() ? nullptr : &it->second;
}

const align::FitPriors* GraspRelease::Priors(SolidAngle omega) const {
  const align::FitPriors& p = priors_.at(static_cast<std::size_t>(omega));
  return p.empty() ? nullptr : &p;
}

const ModelInfo* GraspRelease::FindModel(std::int64_t model_id) const {
  auto it = by_id_.find(model_id);
  return it == by_id_.end() ? nullptr : &models_[it->second];
}

const GraspObject& PreparedModel::Object(std::size_t i) const {
  CAPGRASP_CHECK(i < instances.size(), "instance index out of range");
  std::call_once(*object_once_[i], [&] {
    Mesh scaled = align.surface->mesh();
    scaled.Scale(instances[i].info.scale);
    objects_[i] = std::make_unique<GraspObject>(scaled);
  });
  return *objects_[i];
}

ModelCache::ModelCache(const GraspRelease& release, std::size_t budget_bytes)
    : release_(release),
      budget_bytes_(budget_bytes),
      device_(std::make_unique<EmbreeDevice>("threads=1")) {
  stats_.budget_bytes = budget_bytes;
}

ModelCache::~ModelCache() = default;

std::shared_ptr<const PreparedModel> ModelCache::Prepare(const ModelInfo& info) const {
  const auto t0 = Clock::now();
  auto m = std::make_shared<PreparedModel>();
  m->info = &info;
  const Mesh mesh = release_.reader().LoadMesh(info.model_id);
  m->align = align::PrepareModel(*device_, mesh, info.stats, info.view_directions, info.view_bags);
  std::vector<store::StoredGrasp> grasps = release_.reader().LoadModelGrasps(info.model_id);
  for (const InstanceInfo& inst : info.instances) {
    PreparedInstance p{inst, {}};
    for (store::StoredGrasp& g : grasps)
      if (g.instance_id == inst.instance_id) p.grasps.push_back(std::move(g));
    std::sort(p.grasps.begin(), p.grasps.end(), [](const auto& a, const auto& b) {
      return a.rank < b.rank;
    });
    m->instances.push_back(std::move(p));
  }
  for (std::size_t i = 0; i < m->instances.size(); ++i) {
    m->object_once_.push_back(std::make_unique<std::once_flag>());
    m->objects_.push_back(nullptr);
  }
  m->resident_bytes = EstimateBytes(*m, mesh);
  m->prepare_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return m;
}

std::shared_ptr<const PreparedModel> ModelCache::Get(std::int64_t model_id) {
  const ModelInfo* info = release_.FindModel(model_id);
  if (!info) ThrowInvalid("model " + std::to_string(model_id) + " is not in the release");
  std::unique_lock lock(mutex_);
  for (;;) {
    auto it = slots_.find(model_id);
    if (it == slots_.end()) break;
    if (it->second.model) {
      ++stats_.hits;
      lru_.splice(lru_.begin(), lru_, it->second.lru);
      return it->second.model;
    }
    prepared_.wait(lock);  // another thread prepares it
  }
  ++stats_.misses;
  lru_.push_front(model_id);
  slots_[model_id] = Slot{nullptr, lru_.begin()};
  lock.unlock();
  std::shared_ptr<const PreparedModel> model;
  try {
    model = Prepare(*info);
  } catch (...) {
    lock.lock();
    lru_.erase(slots_[model_id].lru);
    slots_.erase(model_id);
    prepared_.notify_all();
    throw;
  }
  lock.lock();
  slots_[model_id].model = model;
  stats_.resident_bytes += model->resident_bytes;
  ++stats_.resident_models;
  stats_.cold_seconds_total += model->prepare_seconds;
  stats_.cold_seconds_max = std::max(stats_.cold_seconds_max, model->prepare_seconds);
  EvictOverBudget();
  prepared_.notify_all();
  return model;
}

void ModelCache::EvictOverBudget() {
  // From the least recently used end, never the most recent one, never one being prepared.
  auto it = lru_.end();
  while (stats_.resident_bytes > budget_bytes_ && stats_.resident_models > 1 &&
         it != lru_.begin()) {
    --it;
    if (it == lru_.begin()) break;
    Slot& slot = slots_.at(*it);
    if (!slot.model) continue;
    stats_.resident_bytes -= slot.model->resident_bytes;
    --stats_.resident_models;
    ++stats_.evictions;
    const std::int64_t id = *it;
    it = lru_.erase(it);
    slots_.erase(id);
  }
}

std::size_t ModelCache::Prewarm(const std::atomic<bool>* cancel) {
  std::size_t n = 0;
  for (const ModelInfo& m : release_.models()) {
    if (cancel && *cancel) break;
    {
      std::lock_guard lock(mutex_);
      if (stats_.resident_bytes >= budget_bytes_ && n > 0) break;
    }
    Get(m.model_id);
    ++n;
  }
  return n;
}

ModelCacheStats ModelCache::Stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

}  // namespace capgrasp::plan
