#include "capgrasp/plan/release_reader.h"

#include <nlohmann/json.hpp>

#include "capgrasp/store/features_store.h"
#include "capgrasp/store/release_store.h"
#include "capgrasp/util/error.h"

namespace capgrasp::plan {
namespace {

// FNV-1a, 64 bits: a short stable id for a release's content.
std::uint64_t Fnv1a(const std::string& text) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

const nlohmann::json* FindKey(const nlohmann::json& j, const std::string& key) {
  if (!j.is_object()) return nullptr;
  if (auto it = j.find(key); it != j.end()) return &*it;
  for (const auto& [k, v] : j.items()) {
    if (const nlohmann::json* hit = FindKey(v, key)) return hit;
  }
  return nullptr;
}

class ReleaseFile final : public ReleaseReader {
 public:
  explicit ReleaseFile(const std::filesystem::path& path)
      : path_(path), store_(store::ReleaseStore::OpenReadOnly(path)) {}

  ReleaseSummary Summary() override {
    std::lock_guard lock(mutex_);
    ReleaseSummary s;
    auto st = store_.db().Prepare(
        "SELECT builder_version, created_at, parameters_json FROM release WHERE id = 1");
    if (!st.Step()) ThrowInvalid(path_.string() + ": no release row (not a built release)");
    s.builder_version = st.Text(0);
    s.created_at = st.Text(1);
    s.parameters_json = st.Text(2);
    char id[32];
    std::snprintf(id,
                  sizeof id,
                  "%016llx",
                  static_cast<unsigned long long>(Fnv1a(s.created_at + s.parameters_json)));
    s.release_id = id;
    const nlohmann::json params = nlohmann::json::parse(s.parameters_json, nullptr, false);
    if (const nlohmann::json* g = FindKey(params, "grasps"); g && g->is_object()) {
      if (g->contains("hand") && g->at("hand").is_string()) s.hand = g->at("hand");
      if (g->contains("mu") && g->at("mu").is_number()) s.mu = g->at("mu");
    }
    auto count = [&](const char* sql) {
      auto c = store_.db().Prepare(sql);
      return c.Step() ? c.Int(0) : std::int64_t{0};
    };
    s.grasps = count("SELECT COUNT(*) FROM grasps");
    auto tables = store_.db().Prepare(
        "SELECT name FROM sqlite_master WHERE type = 'table' AND name = 'crosstests'");
    if (tables.Step()) s.stored_crosstests = count("SELECT COUNT(*) FROM crosstests");
    return s;
  }

  std::vector<ModelInfo> Models() override {
    std::lock_guard lock(mutex_);
    const auto bags = store::LoadAllViewBags(store_.db());
    std::map<std::int64_t, std::vector<Eigen::Vector3d>> directions;
    {
      auto st = store_.db().Prepare(
          "SELECT model_id, view_index, dir_x, dir_y, dir_z FROM views ORDER BY model_id, "
          "view_index");
      while (st.Step()) {
        auto& dirs = directions[st.Int(0)];
        dirs.resize(kNumViews, Eigen::Vector3d::Zero());
        const std::int64_t v = st.Int(1);
        if (v >= 0 && v < kNumViews) dirs[v] = {st.Double(2), st.Double(3), st.Double(4)};
      }
    }
    std::vector<ModelInfo> out;
    for (const store::ModelRecord& r : store_.Models()) {
      ModelInfo m;
      m.model_id = r.model_id;
      m.name = r.name;
      m.class_name = r.class_name.value_or("");
      m.stats = r.stats;
      for (const store::InstanceRecord& i : store_.Instances(r.model_id))
        m.instances.push_back({i.instance_id, i.scale, i.sphere_radius_m});
      std::sort(m.instances.begin(),
                m.instances.end(),
                [](const InstanceInfo& a, const InstanceInfo& b) { return a.scale < b.scale; });
      const std::string who = "release " + path_.string() + ": model " +
                              std::to_string(r.model_id) + " '" + r.name + "'";
      auto d = directions.find(r.model_id);
      if (d == directions.end())
        ThrowInvalid(who + " has no views (capgrasp-build --stages render)");
      for (int v = 0; v < kNumViews; ++v)
        if (d->second[v].isZero()) ThrowInvalid(who + " lacks view " + std::to_string(v));
      m.view_directions = d->second;
      auto b = bags.find(r.model_id);
      if (b == bags.end()) ThrowInvalid(who + " has no view bags (capgrasp-build --stages bags)");
      m.view_bags.resize(kNumViews);
      for (const store::ViewBag& vb : b->second) m.view_bags.at(vb.view_index) = vb.bag;
      for (int v = 0; v < kNumViews; ++v)
        if (m.view_bags[v].num_bits() == 0)
          ThrowInvalid(who + " lacks the bag of view " + std::to_string(v));
      out.push_back(std::move(m));
    }
    return out;
  }

  std::optional<Codebook> LoadCodebook() override {
    std::lock_guard lock(mutex_);
    return store::LoadCodebook(store_.db());
  }
  Mesh LoadMesh(std::int64_t model_id) override {
    std::lock_guard lock(mutex_);
    return store_.LoadMesh(model_id);
  }
  std::vector<store::StoredGrasp> LoadModelGrasps(std::int64_t model_id) override {
    std::lock_guard lock(mutex_);
    return store::LoadModelGrasps(store_.db(), model_id);
  }

 private:
  std::filesystem::path path_;
  std::mutex mutex_;
  store::ReleaseStore store_;
};

}  // namespace

std::unique_ptr<ReleaseReader> OpenReleaseFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    ThrowIo("release " + path.string() + ": no such file");
  return std::make_unique<ReleaseFile>(path);
}

QueryCapOptions QueryOptionsForRelease(const std::string& parameters_json, std::string* note) {
  QueryCapOptions o;
  const nlohmann::json params = nlohmann::json::parse(parameters_json, nullptr, false);
  std::vector<std::string> found;
  if (const nlohmann::json* f = FindKey(params, "framing"); f && f->is_string()) {
    o.framing = ParseFraming(f->get<std::string>());
    found.push_back("framing");
  }
  if (const nlohmann::json* c = FindKey(params, "canonical"); c && c->is_object()) {
    o.canonical.size = c->value("size", o.canonical.size);
    o.canonical.fill = c->value("fill", o.canonical.fill);
    o.canonical.depth_levels_per_pixel =
        c->value("depth_levels_per_pixel", o.canonical.depth_levels_per_pixel);
    o.canonical.min_pixels = c->value("min_pixels", o.canonical.min_pixels);
    found.push_back("canonical");
  } else if (const nlohmann::json* r = FindKey(params, "view_resolution");
             r && r->is_number_integer()) {
    o.canonical.size = r->get<int>();  // the builder's canonical views are its view size
    found.push_back("view_resolution");
  }
  if (const nlohmann::json* d = FindKey(params, "distance_factor"); d && d->is_number()) {
    o.sphere_distance_factor = d->get<double>();
    found.push_back("distance_factor");
  }
  if (const nlohmann::json* s = FindKey(params, "sift"); s && s->is_object()) {
    if (s->contains("sampling"))
      o.sift.sampling =
          s->at("sampling") == "dense" ? SiftSampling::kDense : SiftSampling::kDetector;
    o.sift.max_features = s->value("max_features", o.sift.max_features);
    o.sift.octave_layers = s->value("octave_layers", o.sift.octave_layers);
    o.sift.contrast_threshold = s->value("contrast_threshold", o.sift.contrast_threshold);
    o.sift.edge_threshold = s->value("edge_threshold", o.sift.edge_threshold);
    o.sift.sigma = s->value("sigma", o.sift.sigma);
    o.sift.dense_step_px = s->value("dense_step_px", o.sift.dense_step_px);
    o.sift.dense_size_px = s->value("dense_size_px", o.sift.dense_size_px);
    found.push_back("sift");
  }
  if (note) {
    *note = "framing " + std::string(FramingName(o.framing));
    if (found.empty()) *note += " (the release records no query parameters: defaults)";
  }
  o.Validate();
  return o;
}

}  // namespace capgrasp::plan
