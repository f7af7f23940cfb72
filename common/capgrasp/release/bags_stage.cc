// bags: each view's features to their nearest codebook word (exact), one bitset per view.
#include "capgrasp/features/bag.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/release/per_model_stage.h"
#include "capgrasp/store/features_store.h"

namespace capgrasp::release {
namespace {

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
    // Models run in parallel, each quantised on one thread (the nearest word is exact, so the
    // bags do not depend on the split).
    return RunPerModel<std::vector<ViewFeatures>, std::vector<store::ViewBag>>(
        context,
        *this,
        [&](std::int64_t id) { return store::LoadViewFeatures(release.db(), id); },
        [&](const std::vector<ViewFeatures>& features) {
          std::vector<store::ViewBag> bags;  // none when the model has no feature rows
          for (const auto& f : features) {
            const auto words = quantiser.Nearest(f.descriptors, 1);
            bags.push_back({f.view_index, Bag::FromCodewords(quantiser.size(), words)});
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
