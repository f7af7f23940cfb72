// features: SIFT (OpenCV) on each stored view's 8-bit image, keypoints and uint8 descriptors
// stored per view.
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "capgrasp/features/sift.h"
#include "capgrasp/release/per_model_stage.h"
#include "capgrasp/store/features_store.h"

namespace capgrasp::release {
namespace {

class FeaturesStage final : public PerModelStage {
 public:
  std::string_view name() const override { return store::kFeaturesStage; }
  std::vector<std::string_view> depends_on() const override { return {"render"}; }

  std::size_t Run(StageContext& context) const override {
    const SiftOptions& sift = context.options.sift;
    sift.Validate();
    // The builder parallelises over models; OpenCV's own pool on top of that oversubscribes
    // the cores (SIFT on one 256 x 256 view: 58 ms with it, 22 ms without, on 2 loaded cores).
    cv::setNumThreads(1);
    auto& release = context.release;
    return RunPerModel<std::vector<store::ViewRecord>, std::vector<ViewFeatures>>(
        context,
        *this,
        [&](std::int64_t id) { return release.Views(id); },
        [&](const std::vector<store::ViewRecord>& views) {
          std::vector<ViewFeatures> features;
          for (const auto& v : views) {
            const cv::Mat img = cv::imdecode(v.image_png, cv::IMREAD_UNCHANGED);
            if (img.empty() || img.type() != CV_8UC1)
              ThrowDatabase("view " + std::to_string(v.view_index) + " of model " +
                            std::to_string(v.model_id) + " is not an 8-bit PNG");
            ViewFeatures f = ExtractSift(img, sift);
            f.view_index = v.view_index;
            features.push_back(std::move(f));
          }
          return features;
        },
        [&](std::int64_t id, std::vector<ViewFeatures>& features, double seconds) {
          store::InsertViewFeatures(release.db(), id, features, seconds);
        });
  }
};

}  // namespace

std::unique_ptr<Stage> MakeFeaturesStage() { return std::make_unique<FeaturesStage>(); }

}  // namespace capgrasp::release
