// codebook: affinity propagation (or k-means, for comparison) over the training features of
// every model with features, once per release. Its marks in model_stages record which models
// it saw: a model that gets features later would be bagged against words that never saw it,
// so that is refused (a clean build would differ).
#include <algorithm>
#include <cstdio>

#include "capgrasp/features/codebook.h"
#include "capgrasp/release/per_model_stage.h"
#include "capgrasp/store/features_store.h"

namespace capgrasp::release {
namespace {

class CodebookStage final : public Stage {
 public:
  std::string_view name() const override { return "codebook"; }
  std::vector<std::string_view> depends_on() const override { return {store::kFeaturesStage}; }
  StageScope scope() const override { return StageScope::kGlobal; }

  std::size_t Run(StageContext& context) const override {
    const BuildOptions& options = context.options;
    auto& release = context.release;
    const std::string stage(name());
    const auto featureless = release.ModelsMissingStage(store::kFeaturesStage);  // ascending
    auto has_features = [&](std::int64_t id) {
      return !std::binary_search(featureless.begin(), featureless.end(), id);
    };
    if (store::LoadCodebook(release.db()).has_value()) {
      std::size_t stale = 0;
      for (auto id : release.ModelsMissingStage(stage))
        if (has_features(id)) ++stale;
      if (stale > 0)
        ThrowInvalid("codebook: " + std::to_string(stale) +
                     " models got their features after this release's codebook was built; "
                     "build the grown collection into a new release (BuildOptions::out)");
      return 0;
    }
    // Training features: per model, the views chosen by the codebook options.
    std::vector<std::uint8_t> training;
    std::vector<std::int64_t> trained;
    for (const auto& model : release.Models()) {
      if (has_features(model.model_id)) trained.push_back(model.model_id);
      const auto features = store::LoadViewFeatures(release.db(), model.model_id);
      if (features.empty()) continue;
      std::vector<int> chosen;
      if (options.codebook.training == TrainingSelection::kObbFaceViews)
        chosen = TrainingViews(model.stats.obb.axes);
      for (const auto& f : features) {
        if (!chosen.empty() &&
            std::find(chosen.begin(), chosen.end(), f.view_index) == chosen.end())
          continue;
        training.insert(training.end(), f.descriptors.begin(), f.descriptors.end());
      }
    }
    const std::size_t n = training.size() / 128;
    if (n < static_cast<std::size_t>(options.codebook.target_words))
      ThrowInvalid("codebook: " + std::to_string(n) + " training features, fewer than the " +
                   std::to_string(options.codebook.target_words) +
                   " words asked for (codebook.target_words); add models or ask for fewer words");
    CodebookOptions co = options.codebook;
    co.jobs = context.jobs;
    co.pool = &context.pool;
    if (!options.quiet)
      std::fprintf(stderr,
                   "codebook: %s over %zu training features%s, %d words wanted\n",
                   std::string(CodebookMethodName(co.method)).c_str(),
                   co.max_training_features > 0 ? std::min(n, co.max_training_features) : n,
                   co.max_training_features > 0 && n > co.max_training_features
                       ? (" (a seeded draw of the " + std::to_string(n) + " offered)").c_str()
                       : "",
                   co.target_words);
    const Codebook codebook = BuildCodebook(training, co, nullptr);
    // Marks first, codebook second: a build killed between the two has no codebook and simply
    // trains it again.
    release.MarkStageDone(trained, stage, 0);
    store::SaveCodebook(release.db(), codebook);
    if (!options.quiet)
      std::fprintf(stderr,
                   "codebook: %d words (%s)\n",
                   codebook.size(),
                   codebook.stats.converged ? "converged" : "not converged");
    return 1;
  }

  std::vector<std::string> Verify(StageContext& context) const override {
    if (store::LoadCodebook(context.release.db())) return {};
    return {"stage codebook: no codebook stored (its features stage is missing or failed)"};
  }
};

}  // namespace

std::unique_ptr<Stage> MakeCodebookStage() { return std::make_unique<CodebookStage>(); }

}  // namespace capgrasp::release
