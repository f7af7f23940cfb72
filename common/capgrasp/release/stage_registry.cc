#include "capgrasp/release/stage.h"
#include "capgrasp/util/error.h"

namespace capgrasp::release {

// The stages in pipeline order: X(Name) for the stage made by MakeNameStage() in
// name_stage.cc. A new stage is one line here.
#define CAPGRASP_STAGE_LIST(X) \
  X(Ingest)                    \
  X(Render)                    \
  X(Features)                  \
  X(Codebook)                  \
  X(Bags)                      \
  X(Priors)                    \
  X(Grasps)                    \
  X(Neighbours)                \
  X(CrossTests)

#define CAPGRASP_DECLARE_STAGE(Name) std::unique_ptr<Stage> Make##Name##Stage();
CAPGRASP_STAGE_LIST(CAPGRASP_DECLARE_STAGE)
#undef CAPGRASP_DECLARE_STAGE

const std::vector<std::unique_ptr<Stage>>& Stages() {
  static const std::vector<std::unique_ptr<Stage>> kStages = [] {
    std::vector<std::unique_ptr<Stage>> stages;
#define CAPGRASP_MAKE_STAGE(Name) stages.push_back(Make##Name##Stage());
    CAPGRASP_STAGE_LIST(CAPGRASP_MAKE_STAGE)
#undef CAPGRASP_MAKE_STAGE
    // Dependencies come earlier in the list (checked once, at first use).
    for (std::size_t i = 0; i < stages.size(); ++i)
      for (const auto dep : stages[i]->depends_on()) {
        bool earlier = false;
        for (std::size_t j = 0; j < i; ++j) earlier = earlier || stages[j]->name() == dep;
        CAPGRASP_CHECK(earlier, "a stage depends on a later one");
      }
    return stages;
  }();
  return kStages;
}

const Stage& FindStage(std::string_view name) {
  for (const auto& stage : Stages())
    if (stage->name() == name) return *stage;
  std::string known;
  for (const auto& stage : Stages())
    known += (known.empty() ? "" : ", ") + std::string(stage->name());
  ThrowInvalid("stages: unknown stage '" + std::string(name) + "' (known: " + known + ", all)");
}

}  // namespace capgrasp::release
