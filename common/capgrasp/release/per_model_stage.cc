#include "capgrasp/release/per_model_stage.h"

#include <algorithm>
#include <map>
#include <set>

#include "capgrasp/store/features_store.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp::release {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::vector<Eigen::Vector3d> StoredViewDirections(store::ReleaseStore& release, std::int64_t id) {
  std::vector<Eigen::Vector3d> dirs(kNumViews, Eigen::Vector3d::Zero());
  auto st = release.db().Prepare(
      "SELECT view_index, dir_x, dir_y, dir_z FROM views WHERE model_id = ?1 ORDER BY 1");
  st.Bind(1, id);
  int n = 0;
  while (st.Step()) {
    const auto v = st.Int(0);
    if (v < 0 || v >= kNumViews)
      ThrowDatabase("view index " + std::to_string(v) + " of model " + std::to_string(id));
    dirs[v] = Eigen::Vector3d(st.Double(1), st.Double(2), st.Double(3));
    ++n;
  }
  if (n != kNumViews)
    ThrowDatabase("model " + std::to_string(id) + " has " + std::to_string(n) + " views, not 60");
  return dirs;
}

void RequireEveryModelBagged(StageContext& context, const Stage& stage) {
  auto& release = context.release;
  std::set<std::string> failed;
  for (const auto& r : release.Rejects()) failed.insert(r.source_path);
  for (auto id : release.ModelsMissingStage(store::kBagsStage))
    if (!failed.count(release.Model(id).source_path))
      ThrowInvalid(std::string(stage.name()) + ": model " + std::to_string(id) +
                   " has no bags yet; run the bags stage first");
}

std::vector<std::int64_t> ModelsToDo(StageContext& context, const Stage& stage) {
  auto& release = context.release;
  const std::string name(stage.name());
  std::set<std::string> failed;
  for (const auto& r : release.Rejects())
    if (r.stage == name) failed.insert(r.source_path);
  std::map<std::int64_t, std::string> sources;
  if (!failed.empty())
    for (const auto& m : release.Models()) sources[m.model_id] = m.source_path;
  // Models still missing a per-model dependency wait for it (ascending id lists).
  std::vector<std::vector<std::int64_t>> waiting;
  for (const auto dep : stage.depends_on())
    if (FindStage(dep).scope() == StageScope::kPerModel)
      waiting.push_back(release.ModelsMissingStage(std::string(dep)));
  std::vector<std::int64_t> ids;
  const auto& shard = context.options.shard;
  for (auto id : release.ModelsMissingStage(name)) {
    if (shard && !shard->Owns(id)) continue;
    if (!failed.empty() && failed.count(sources[id])) continue;
    bool ready = true;
    for (const auto& w : waiting) ready = ready && !std::binary_search(w.begin(), w.end(), id);
    if (ready) ids.push_back(id);
  }
  return ids;
}

std::vector<std::string> VerifyPerModel(StageContext& context, const Stage& stage) {
  auto& release = context.release;
  std::set<std::string> failed;
  for (const auto& r : release.Rejects()) failed.insert(r.source_path);
  std::map<std::int64_t, std::string> sources;
  for (const auto& m : release.Models()) sources[m.model_id] = m.source_path;
  std::vector<std::string> missing;
  const auto& shard = context.options.shard;
  for (auto id : release.ModelsMissingStage(std::string(stage.name())))
    if (!failed.count(sources[id]) && (!shard || shard->Owns(id))) missing.push_back(sources[id]);
  if (missing.empty()) return {};
  return {"stage " + std::string(stage.name()) + ": " + std::to_string(missing.size()) +
          (missing.size() == 1 ? " model" : " models") + " not done and not rejected (first: " +
          missing.front() + "); run the build again to resume"};
}

}  // namespace capgrasp::release
