// render: each model's 60 depth views (Embree), stored as 8-bit PNGs in the framing of the
// release (canonical.h), with their cameras and depth ranges.
#include <cmath>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "capgrasp/release/per_model_stage.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/model_views.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp::release {
namespace {

// A uniformly random rotation (Shoemake's quaternion) drawn from the seed and the model's name,
// so every rebuild turns each model the same way.
Eigen::Matrix3d RandomRotation(std::uint64_t seed, const std::string& name) {
  std::uint64_t h = seed ^ 0x9E3779B97F4A7C15ull;
  for (unsigned char c : name) h = (h ^ c) * 0x100000001B3ull;  // FNV-1a
  std::mt19937_64 rng(h);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double u1 = u(rng), u2 = u(rng), u3 = u(rng);
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  const Eigen::Quaterniond q(a * std::sin(2 * std::numbers::pi * u2),
                             a * std::cos(2 * std::numbers::pi * u2),
                             b * std::sin(2 * std::numbers::pi * u3),
                             b * std::cos(2 * std::numbers::pi * u3));
  return q.normalized().toRotationMatrix();
}

std::vector<std::uint8_t> EncodePng(const cv::Mat& image, const std::string& what) {
  std::vector<std::uint8_t> png;
  if (!cv::imencode(".png", image, png))
    ThrowInternal(__FILE__, __LINE__, "PNG encoding failed: " + what);
  return png;
}

struct ModelAndMesh {
  store::ModelRecord model;
  Mesh mesh;
};

std::vector<store::ViewRecord> Render(const EmbreeDevice& device,
                                      const ModelAndMesh& input,
                                      const BuildOptions& options) {
  const store::ModelRecord& model = input.model;
  EmbreeScene scene(device, input.mesh);
  ModelViewOptions view_options;
  view_options.resolution = options.view_resolution;
  view_options.jobs = 1;  // models already run in parallel
  std::vector<ModelView> views;
  if (options.view_rotation_seed) {
    // The model turned by a random rotation = its view lattice turned by the inverse: view i
    // looks from R d_i. Cap membership is unchanged (angles between views are kept).
    const Eigen::Matrix3d rotation = RandomRotation(*options.view_rotation_seed, model.name);
    for (int i = 0; i < kNumViews; ++i)
      views.push_back(RenderModelView(scene,
                                      model.stats.sphere_center,
                                      model.stats.sphere_radius_m,
                                      rotation * ViewDirections()[i],
                                      view_options,
                                      i));
  } else {
    views = RenderModelViews(
        scene, model.stats.sphere_center, model.stats.sphere_radius_m, view_options);
  }
  std::vector<store::ViewRecord> records;
  for (const auto& v : views) {
    store::ViewRecord rec;
    rec.model_id = model.model_id;
    rec.view_index = v.index;
    rec.direction = v.direction;
    rec.width = v.image8.cols;
    rec.height = v.image8.rows;
    rec.camera_distance_m = v.frame.distance_m;
    rec.fov_rad = 2 * std::atan(v.frame.intrinsics.width / (2 * v.frame.intrinsics.fx));
    if (v.pixels > 0) {
      rec.depth_min_m = v.depth_min_m;
      rec.depth_max_m = v.depth_max_m;
    }
    rec.pixels = v.pixels;
    const cv::Mat image8 =
        options.framing == Framing::kSphere
            ? v.image8
            : MakeSilhouetteView(v.depth,
                                 v.frame.intrinsics,
                                 CanonicalViewOptions{.size = options.view_resolution})
                  .image8;
    rec.image_png = EncodePng(image8, model.name);
    records.push_back(std::move(rec));
  }
  return records;
}

class RenderStage final : public PerModelStage {
 public:
  std::string_view name() const override { return "render"; }
  std::vector<std::string_view> depends_on() const override { return {"ingest"}; }

  std::size_t Run(StageContext& context) const override {
    auto& release = context.release;
    const EmbreeDevice device("threads=" + std::to_string(context.jobs));
    return RunPerModel<ModelAndMesh, std::vector<store::ViewRecord>>(
        context,
        *this,
        [&](std::int64_t id) {
          return ModelAndMesh{release.Model(id), release.LoadMesh(id)};
        },
        [&](const ModelAndMesh& input) { return Render(device, input, context.options); },
        [&](std::int64_t id, std::vector<store::ViewRecord>& views, double seconds) {
          release.InsertViews(id, views, seconds);
        });
  }
};

}  // namespace

std::unique_ptr<Stage> MakeRenderStage() { return std::make_unique<RenderStage>(); }

}  // namespace capgrasp::release
