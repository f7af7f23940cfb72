// crosstests: each stored grasp of a model carried onto its nearest neighbours by their
// alignment and tested there by approach-to-contact (crosstests.h). Needs grasps and neighbours.
#include "capgrasp/hand/hand_model.h"
#include "capgrasp/release/crosstests.h"
#include "capgrasp/release/per_model_stage.h"
#include "capgrasp/store/grasps_store.h"
#include "capgrasp/store/neighbours_store.h"

namespace capgrasp::release {
namespace {

class CrossTestsStage final : public PerModelStage {
 public:
  std::string_view name() const override { return store::kCrossTestsStage; }
  std::vector<std::string_view> depends_on() const override { return {"grasps", "neighbours"}; }

  std::size_t Run(StageContext& context) const override {
    const BuildOptions& options = context.options;
    auto& release = context.release;
    const HandModel hand = LoadHand(options.hand);
    CrossTestOptions co;
    co.neighbours = options.crosstest_neighbours;
    co.transfer = options.transfer;
    co.autograsp.quality.mu = options.mu;
    co.analysis = options.crosstest_analysis;
    co.Validate();
    return RunPerModel<CrossTestInput, std::vector<store::CrossTestRecord>>(
        context,
        *this,
        [&](std::int64_t id) {
          CrossTestInput in;
          in.model_id = id;
          in.instances = release.Instances(id);
          in.grasps = store::LoadModelGrasps(release.db(), id);
          for (const auto& n : store::LoadNeighbours(release.db(), id)) {
            if (static_cast<int>(in.targets.size()) >= co.neighbours) break;
            in.targets.push_back({n.rank,
                                  n.transform,
                                  std::make_shared<const Mesh>(release.LoadMesh(n.neighbour_id)),
                                  release.Instances(n.neighbour_id)});
          }
          return in;
        },
        [&](const CrossTestInput& in) { return CrossTestModel(hand, in, co); },
        [&](std::int64_t id, std::vector<store::CrossTestRecord>& rows, double seconds) {
          store::InsertCrossTests(release.db(), id, rows, seconds);
        });
  }
};

}  // namespace

std::unique_ptr<Stage> MakeCrossTestsStage() { return std::make_unique<CrossTestsStage>(); }

}  // namespace capgrasp::release
