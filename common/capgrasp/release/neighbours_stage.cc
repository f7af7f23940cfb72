// neighbours: each model's nearest other models by the eq. 2 CapSet distance at the release's
// solid angle (neighbours.h), with the whole-model alignment of each onto the model. Needs bags
// for every model of the release (a model still to be bagged would change the lists).
#include <algorithm>
#include <map>
#include <set>

#include "capgrasp/align/aligner.h"
#include "capgrasp/release/neighbours.h"
#include "capgrasp/release/per_model_stage.h"
#include "capgrasp/store/features_store.h"
#include "capgrasp/store/neighbours_store.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp::release {
namespace {

struct Prepared {
  Mesh mesh;
  MeshStats stats;
  std::vector<Eigen::Vector3d> directions;
  std::vector<Bag> bags;
};

class NeighboursStage final : public PerModelStage {
 public:
  std::string_view name() const override { return store::kNeighboursStage; }
  std::vector<std::string_view> depends_on() const override { return {"bags"}; }

  std::size_t Run(StageContext& context) const override {
    const BuildOptions& options = context.options;
    auto& release = context.release;
    options.neighbours.Validate();
    RequireEveryModelBagged(context, *this);
    // Every model with its 60 bags is a candidate.
    CandidateBags all = LoadCandidateBags(release.db());
    const std::vector<std::int64_t>& candidates = all.ids;
    const std::vector<std::vector<Bag>>& candidate_bags = all.bags;
    const NeighbourIndex index(candidates, candidate_bags, options.neighbours);
    std::vector<std::int64_t> ids;  // models with bags and without neighbours
    for (auto id : ModelsToDo(context, *this))
      if (std::binary_search(candidates.begin(), candidates.end(), id)) ids.push_back(id);
    const double omega = options.neighbours.omega_sr;
    EmbreeDevice device("threads=1");
    auto load = [&](std::int64_t id) {
      Prepared p{
          release.LoadMesh(id), release.Model(id).stats, StoredViewDirections(release, id), {}};
      const auto k =
          std::lower_bound(candidates.begin(), candidates.end(), id) - candidates.begin();
      p.bags = candidate_bags[k];
      return p;
    };
    auto prepare = [&](const Prepared& p) {
      return align::PrepareModel(device, p.mesh, p.stats, p.directions, p.bags);
    };
    // The neighbours' side of every alignment: each model named as a neighbour, as a source,
    // prepared once.
    std::map<std::int64_t, std::vector<NeighbourMatch>> nearest;
    std::set<std::int64_t> named;
    for (auto id : ids) {
      nearest[id] = index.Nearest(id);
      for (const auto& m : nearest[id]) named.insert(m.model_id);
    }
    std::map<std::int64_t, align::AlignSource> sources;
    std::map<std::int64_t, std::string> source_errors;  // rejects the models that name them
    {
      const std::vector<std::int64_t> list(named.begin(), named.end());
      Progress progress("neighbour sources", list.size(), options.quiet);
      std::vector<Prepared> loaded;
      const std::size_t batch = static_cast<std::size_t>(std::max(4, 2 * context.jobs));
      for (std::size_t begin = 0; begin < list.size(); begin += batch) {
        const std::size_t end = std::min(list.size(), begin + batch);
        loaded.clear();
        for (std::size_t i = begin; i < end; ++i) loaded.push_back(load(list[i]));
        using Source = std::pair<align::AlignSource, std::string>;
        OrderedBatches<Source>(
            end - begin,
            context.pool,
            [&](std::size_t k) {
              try {
                return Source{NeighbourSource(prepare(loaded[k]), omega), ""};
              } catch (const std::exception& e) {
                return Source{align::AlignSource{}, e.what()};
              }
            },
            [&](std::size_t k, Source& s) {
              if (s.second.empty())
                sources[list[begin + k]] = std::move(s.first);
              else
                source_errors[list[begin + k]] = s.second;
              progress.Advance();
            });
      }
      progress.Finish();
    }
    struct Work {
      std::int64_t id = 0;
      Prepared model;
    };
    return RunPerModel<Work, std::vector<store::NeighbourRecord>>(
        context,
        *this,
        ids,
        [&](std::int64_t id) {
          return Work{id, load(id)};
        },
        [&](const Work& w) {
          const align::AlignModel model = prepare(w.model);
          std::vector<store::NeighbourRecord> rows;
          for (const NeighbourMatch& m : nearest.at(w.id)) {
            if (const auto e = source_errors.find(m.model_id); e != source_errors.end())
              ThrowInvalid("neighbour model " + std::to_string(m.model_id) +
                           " could not be prepared for alignment: " + e->second);
            const NeighbourAlignment a = AlignNeighbour(model, sources.at(m.model_id));
            rows.push_back({w.id,
                            static_cast<int>(rows.size()),
                            m.model_id,
                            m.distance,
                            a.transform,
                            a.residual_m,
                            a.inlier_fraction});
          }
          return rows;
        },
        [&](std::int64_t id, std::vector<store::NeighbourRecord>& rows, double seconds) {
          store::InsertNeighbours(release.db(), id, rows, seconds);
        });
  }
};

}  // namespace

std::unique_ptr<Stage> MakeNeighboursStage() { return std::make_unique<NeighboursStage>(); }

}  // namespace capgrasp::release
