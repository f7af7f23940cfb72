// ingest: each source mesh loaded, validated, measured and scaled into a model, its mesh and
// its instances (one per planning scale). Sources already ingested or rejected are skipped.
#include <chrono>
#include <cmath>

#include "capgrasp/geometry/load.h"
#include "capgrasp/geometry/repair.h"
#include "capgrasp/geometry/scales.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/release/per_model_stage.h"
#include "capgrasp/release/sources.h"

namespace capgrasp::release {
namespace {

struct IngestResult {
  bool ok = false;
  std::string reason;
  store::ModelRecord model;
  Mesh mesh;
  double seconds = 0;
};

IngestResult Ingest(const SourceItem& item) {
  const auto start = std::chrono::steady_clock::now();
  IngestResult r;
  try {
    MeshLoadOptions load;
    load.units = item.units;
    // Unitless or catalog-sized meshes are rescaled after loading; only bound them loosely.
    if (!IsMetric(item.units) || item.size_m) {
      load.max_extent_m = 1e12;
      load.min_extent_m = 1e-12;
    }
    load.drop_degenerate_triangles = false;  // the repair drops and counts them
    // The stored mesh is the repaired one (geometry/repair.h): welded, consistently wound,
    // closed parts outward, so no later stage depends on the file's winding.
    RepairStats repair;
    r.mesh = RepairMesh(LoadMesh(item.path, load), RepairOptions{}, &repair);
    ValidateMesh(r.mesh, load, item.path.string());
    double factor = MetresPerUnit(item.units);
    MeshStats stats = ComputeMeshStats(r.mesh);
    double rescale = 1.0;
    if (item.size_m) {
      rescale = *item.size_m / stats.aabb_size().maxCoeff();
    } else if (!IsMetric(item.units)) {
      rescale = kToyReferenceRadiusM / stats.sphere_radius_m;
    }
    if (rescale != 1.0) {
      // The bounding sphere is a heuristic on float vertices, not exactly scale-equivariant
      // (2e-5 off on a psb jet): a second step brings the measured size onto the target.
      const bool by_box = item.size_m.has_value();
      const double target = by_box ? *item.size_m : kToyReferenceRadiusM;
      for (int pass = 0; pass < 3 && rescale != 1.0; ++pass) {
        r.mesh.Scale(rescale);
        factor *= rescale;
        repair.weld_tolerance_m *= rescale;
        ValidateMesh(r.mesh, MeshLoadOptions{}, item.path.string());
        stats = ComputeMeshStats(r.mesh);
        const double size = by_box ? stats.aabb_size().maxCoeff() : stats.sphere_radius_m;
        rescale = std::abs(size - target) > 1e-7 * target ? target / size : 1.0;
      }
    }
    r.model.name = item.name;
    r.model.class_name = item.class_name;
    r.model.source_path = item.path.string();
    r.model.units = item.units;
    r.model.metres_per_unit = factor;
    r.model.mass_kg = item.mass_kg;
    r.model.stats = stats;
    r.model.repair = repair;
    r.ok = true;
  } catch (const std::exception& e) {
    // Any failure on one file (bad data, out of memory on an absurd file) rejects that file
    // only; the build goes on with the others.
    r.reason = e.what();
    r.mesh = Mesh{};
  }
  r.seconds = SecondsSince(start);
  return r;
}

class IngestStage final : public Stage {
 public:
  std::string_view name() const override { return "ingest"; }
  std::vector<std::string_view> depends_on() const override { return {}; }
  StageScope scope() const override { return StageScope::kPerModel; }

  std::size_t Run(StageContext& context) const override {
    const BuildOptions& options = context.options;
    auto& release = context.release;
    SourceOptions so;
    so.directory_units = options.directory_units;
    so.classes = options.classes;
    Sources found = DiscoverSources(options.inputs, so);
    context.report.ignored_files = found.ignored_files;
    const auto known = release.KnownSources();
    const std::string stage(name());
    for (const auto& r : found.rejects)
      if (!known.count(r.path)) release.InsertReject({r.path, r.name, stage, r.reason});
    // A shard takes its own sources under their plan ids (position in the sorted list + 1).
    std::vector<SourceItem> todo;
    std::vector<std::int64_t> plan_ids;
    const auto& shard = options.shard;
    for (std::size_t i = 0; i < found.items.size(); ++i) {
      const auto plan_id = static_cast<std::int64_t>(i) + 1;
      if (shard && !shard->Owns(plan_id)) continue;
      if (known.count(found.items[i].path.string())) continue;
      todo.push_back(std::move(found.items[i]));
      plan_ids.push_back(plan_id);
    }
    Progress progress(stage, todo.size(), options.quiet);
    std::size_t done = 0;
    OrderedBatches<IngestResult>(
        todo.size(),
        context.pool,
        [&](std::size_t i) { return Ingest(todo[i]); },
        [&](std::size_t i, IngestResult& r) {
          if (r.ok && shard) {
            r.model.model_id = plan_ids[i];
            const auto n = static_cast<std::int64_t>(options.scales.size());
            std::vector<std::int64_t> instances;
            for (std::int64_t j = 0; j < n; ++j) instances.push_back((plan_ids[i] - 1) * n + j + 1);
            release.InsertModel(r.model, r.mesh, options.scales, r.seconds, instances);
            ++done;
          } else if (r.ok) {
            release.InsertModel(r.model, r.mesh, options.scales, r.seconds);
            ++done;
          } else {
            release.InsertReject({todo[i].path.string(), todo[i].name, stage, r.reason});
          }
          r = IngestResult{};  // free the mesh
          progress.Advance();
        });
    progress.Finish();
    context.report.models_added = done;
    return done;
  }

  // A source that failed is a reject; nothing else can be missing.
  std::vector<std::string> Verify(StageContext&) const override { return {}; }
};

}  // namespace

std::unique_ptr<Stage> MakeIngestStage() { return std::make_unique<IngestStage>(); }

}  // namespace capgrasp::release
