// grasps: the grasp planner on every model instance (model x scale), the force-closure grasps
// found stored per instance.
#include <algorithm>

#include "capgrasp/grasp/planner.h"
#include "capgrasp/hand/hand_model.h"
#include "capgrasp/release/per_model_stage.h"
#include "capgrasp/store/grasps_store.h"

namespace capgrasp::release {
namespace {

struct MeshAndInstances {
  Mesh mesh;
  std::vector<store::InstanceRecord> instances;
};

class GraspsStage final : public PerModelStage {
 public:
  std::string_view name() const override { return store::kGraspsStage; }
  std::vector<std::string_view> depends_on() const override { return {"ingest"}; }

  std::size_t Run(StageContext& context) const override {
    const BuildOptions& options = context.options;
    auto& release = context.release;
    const HandModel hand = LoadHand(options.hand);
    PlannerOptions planner;
    planner.max_grasps = options.grasps_per_instance;
    planner.max_evaluations = std::max(planner.max_evaluations, 4 * options.grasps_per_instance);
    planner.max_trials = options.grasp_trials;
    planner.enough_candidates = options.grasp_enough_candidates;
    planner.seed = options.grasp_seed;
    planner.autograsp.quality.mu = options.mu;
    planner.Validate();
    return RunPerModel<MeshAndInstances, std::vector<store::StoredGrasp>>(
        context,
        *this,
        [&](std::int64_t id) {
          return MeshAndInstances{release.LoadMesh(id), release.Instances(id)};
        },
        [&](const MeshAndInstances& model) {
          std::vector<store::StoredGrasp> grasps;
          for (const auto& instance : model.instances) {
            Mesh scaled = model.mesh;
            scaled.Scale(instance.scale);
            const PlanResult plan = PlanGrasps(hand, GraspObject(scaled), planner);
            for (std::size_t g = 0; g < plan.grasps.size(); ++g)
              grasps.push_back({instance.instance_id, static_cast<int>(g), plan.grasps[g]});
          }
          return grasps;
        },
        [&](std::int64_t id, std::vector<store::StoredGrasp>& grasps, double seconds) {
          store::InsertGrasps(release.db(), id, grasps, seconds);
        });
  }
};

}  // namespace

std::unique_ptr<Stage> MakeGraspsStage() { return std::make_unique<GraspsStage>(); }

}  // namespace capgrasp::release
