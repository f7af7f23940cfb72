// bags: each view's features to their nearest codebook word (exact), one bitset per view; with
// BuildOptions::db_views, the view seen by the simulated sensor through the query-cap function
// instead (sensor) or OR-ed in (both), sensor_views.h.
#include <algorithm>
#include <opencv2/core/utility.hpp>
#include <optional>

#include "capgrasp/features/bag.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/release/per_model_stage.h"
#include "capgrasp/release/sensor_views.h"
#include "capgrasp/store/features_store.h"
#include "capgrasp/views/embree_scene.h"

namespace capgrasp::release {
namespace {

struct BagsInput {
  std::vector<ViewFeatures> features;
  // Only for sensor-like views: the model, its mesh and its stored view directions.
  std::optional<store::ModelRecord> model;
  std::optional<Mesh> mesh;
  std::vector<store::ViewRecord> views;
};

// The sensor-like bag of every view in `features`' order.
std::vector<Bag> SensorBags(const EmbreeDevice& device,
                            const BagsInput& in,
                            const Quantiser& quantiser,
                            const QueryCapOptions& options) {
  // Scanned at the size the scan benchmark scans the model (unitless collections brought to
  // a graspable size).
  Mesh mesh = *in.mesh;
  MeshStats stats = in.model->stats;
  const double radius = SensorScanRadiusM(stats.sphere_radius_m);
  if (radius != stats.sphere_radius_m) {
    mesh.Scale(radius / stats.sphere_radius_m);
    stats = ComputeMeshStats(mesh);
  }
  const EmbreeScene scene(device, mesh);
  std::vector<Bag> bags;
  for (const auto& f : in.features) {
    const auto view = std::find_if(in.views.begin(), in.views.end(), [&](const auto& v) {
      return v.view_index == f.view_index;
    });
    if (view == in.views.end())
      ThrowDatabase("model " + std::to_string(in.model->model_id) + " has features of view " +
                    std::to_string(f.view_index) + " but no such view");
    bags.push_back(SensorViewBag(scene,
                                 stats.sphere_center,
                                 stats.sphere_radius_m,
                                 view->direction,
                                 SensorViewSeed(in.model->model_id, f.view_index),
                                 quantiser,
                                 options));
  }
  return bags;
}

class BagsStage final : public PerModelStage {
 public:
  std::string_view name() const override { return store::kBagsStage; }
  std::vector<std::string_view> depends_on() const override {
    return {store::kFeaturesStage, "codebook"};
  }

  std::size_t Run(StageContext& context) const override {
    auto& release = context.release;
    const auto codebook = store::LoadCodebook(release.db());
    if (!codebook) ThrowInvalid("bags: the release has no codebook; run the codebook stage first");
    const Quantiser quantiser(*codebook);
    const DbViews db_views = context.options.db_views;
    const bool sensor = db_views != DbViews::kClean;
    const QueryCapOptions query_options = ReleaseParametersFor(context.options).QueryOptions();
    std::optional<EmbreeDevice> device;
    if (sensor) {
      device.emplace("threads=" + std::to_string(context.jobs));
      cv::setNumThreads(1);  // models run in parallel (as the features stage)
    }
    // Models run in parallel, each quantised on one thread (the nearest word is exact, so the
    // bags do not depend on the split; the sensor views' noise is seeded per view).
    return RunPerModel<BagsInput, std::vector<store::ViewBag>>(
        context,
        *this,
        [&](std::int64_t id) {
          BagsInput in{store::LoadViewFeatures(release.db(), id), {}, {}, {}};
          if (sensor && !in.features.empty()) {
            in.model = release.Model(id);
            in.mesh = release.LoadMesh(id);
            in.views = release.Views(id, /*images=*/false);
          }
          return in;
        },
        [&](const BagsInput& in) {
          std::vector<store::ViewBag> bags;  // none when the model has no feature rows
          const std::vector<Bag> seen = sensor && !in.features.empty()
                                            ? SensorBags(*device, in, quantiser, query_options)
                                            : std::vector<Bag>{};
          for (std::size_t i = 0; i < in.features.size(); ++i) {
            const ViewFeatures& f = in.features[i];
            Bag bag(quantiser.size());
            if (db_views != DbViews::kSensor)
              bag = Bag::FromCodewords(quantiser.size(), quantiser.Nearest(f.descriptors, 1));
            if (sensor) bag |= seen[i];
            bags.push_back({f.view_index, std::move(bag)});
          }
          return bags;
        },
        [&](std::int64_t id, std::vector<store::ViewBag>& bags, double seconds) {
          store::InsertViewBags(release.db(), id, bags, seconds);
        });
  }
};

}  // namespace

std::unique_ptr<Stage> MakeBagsStage() { return std::make_unique<BagsStage>(); }

}  // namespace capgrasp::release
